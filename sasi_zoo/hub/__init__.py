"""Publishing and loading checkpoints (local folders, Lightning checkpoints, the Hugging Face Hub)."""

from sasi_zoo.hub.pretrained import from_pretrained, save_pretrained

__all__ = ["from_pretrained", "save_pretrained"]
