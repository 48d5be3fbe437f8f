"""Networks of the zoo: plain ``nn.Module`` s registered by name (see ``registry``)."""

from sasi_zoo.models._autoimport import import_submodules
from sasi_zoo.models.registry import create_model, is_model, list_models, register_model, tiny_config

import_submodules(__name__, __path__)

__all__ = ["create_model", "is_model", "list_models", "register_model", "tiny_config"]
