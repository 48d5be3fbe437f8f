"""sasi_zoo: a PyTorch Lightning model zoo for skeleton-based early action recognition."""

from sasi_zoo.models.registry import create_model, list_models, register_model

__version__ = "0.1.0"
__all__ = ["create_model", "list_models", "register_model", "__version__"]
