"""Read PyTorch checkpoints without running code: ``torch.load(weights_only=True)`` and nothing else.

A Lightning ``.ckpt`` is a pickle; unpickling an arbitrary object can run any code its ``__reduce__``
names. ``weights_only=True`` only rebuilds tensors and plain containers (dict, list, str, numbers), so a
crafted file is refused before anything in it runs; published weights are safetensors, which hold no
code at all.
"""

from __future__ import annotations

import pickle
from pathlib import Path
from typing import Any

import torch

from sasi_zoo.hub.errors import ArtifactError, reason


class UnsafeCheckpointError(ArtifactError):
    """A checkpoint holds Python objects other than tensors and plain containers: refused, nothing ran."""


def load_checkpoint(path: str | Path, map_location: str | torch.device = "cpu") -> dict[str, Any]:
    """The dict stored in the checkpoint ``path``, loaded with ``weights_only=True``."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"checkpoint {path} not found")
    try:
        ckpt = torch.load(path, map_location=map_location, weights_only=True)
    except pickle.UnpicklingError as err:
        raise UnsafeCheckpointError(
            f"{path}: refused to load: the file is not a plain-tensor checkpoint (torch.load with "
            f"weights_only=True rejected it: {reason(err)}); unpickling it could run code, so nothing in it "
            "was run. Use a checkpoint written by `python -m sasi_zoo fit` or a model folder (safetensors)."
        ) from err
    except Exception as err:  # a cut zip, another format: RuntimeError, EOFError, SafetensorError, ...
        raise ArtifactError(
            f"{path}: not a PyTorch checkpoint, or a damaged one ({reason(err)}); pass a `.ckpt` written by "
            "`python -m sasi_zoo fit` or a model folder"
        ) from err
    if not isinstance(ckpt, dict):
        raise ArtifactError(f"{path}: a checkpoint must hold a dict, found {type(ckpt).__name__}")
    return ckpt
