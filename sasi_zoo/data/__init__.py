"""Data: BABEL reader, motion loading, label cleansing and the shared ``BabelDataModule``.

Names are imported lazily (PEP 562), so that importing the package does not pull in Lightning; the
synthetic benchmark (``sasi_zoo.data.synthetic``) is only imported where it is used.
"""

from __future__ import annotations

import importlib
from typing import Any

from sasi_zoo.core.batch import BATCH_KEYS, IGNORE_INDEX, NONE_INDEX, NONE_TEXT, Batch

_LAZY = {
    "BabelLabel": "babel",
    "BabelSequence": "babel",
    "read_babel": "babel",
    "CheckReport": "check",
    "check_dataset": "check",
    "BabelDataModule": "datamodule",
    "BabelDataset": "dataset",
    "MotionError": "motion",
    "load_motion": "motion",
    "subsample_to_30fps_indices": "motion",
    "PrepareConfig": "prepare",
    "Prepared": "prepare",
    "BabelDataError": "problems",
    "Problem": "problems",
    "ProblemLog": "problems",
    "ResumableLoader": "resumable",
}

__all__ = ["BATCH_KEYS", "IGNORE_INDEX", "NONE_INDEX", "NONE_TEXT", "Batch", *_LAZY]


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        return getattr(importlib.import_module(f"sasi_zoo.data.{_LAZY[name]}"), name)
    raise AttributeError(f"module 'sasi_zoo.data' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(__all__)
