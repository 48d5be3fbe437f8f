"""sasi_zoo: a PyTorch Lightning model zoo for skeleton-based early action recognition."""

__version__ = "0.1.0"

from sasi_zoo.hub.pretrained import from_pretrained, save_pretrained  # noqa: E402
from sasi_zoo.models.registry import create_model, list_models, register_model  # noqa: E402

__all__ = [
    "__version__",
    "create_model",
    "from_pretrained",
    "list_models",
    "register_model",
    "save_pretrained",
]
