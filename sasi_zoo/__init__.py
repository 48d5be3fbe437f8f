"""sasi_zoo: a PyTorch Lightning model zoo for skeleton-based early action recognition."""

__version__ = "0.1.0"

from sasi_zoo.hub import from_pretrained, push_to_hub, save_pretrained  # noqa: E402
from sasi_zoo.inference import EarlyRecognizer, Recognizer  # noqa: E402
from sasi_zoo.models.registry import create_model, list_models, register_model  # noqa: E402

__all__ = [
    "__version__",
    "EarlyRecognizer",
    "Recognizer",
    "create_model",
    "from_pretrained",
    "list_models",
    "push_to_hub",
    "register_model",
    "save_pretrained",
]
