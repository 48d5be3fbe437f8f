"""The recordings ``predict`` reads: one motion ``.npz``, a folder of them, or a BABEL annotation file."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from sasi_zoo.data.babel import read_babel
from sasi_zoo.data.labels import label_text
from sasi_zoo.inference.preprocess import InputError, load_recording


@dataclass(frozen=True)
class RecordingSource:
    """One input: its motion file, and for a BABEL entry its sid and (unmerged) holistic label."""

    path: Path
    sid: int | None = None
    label: str | None = None

    def load(self, smplh_model: str | None = None) -> np.ndarray:
        """``(n, 25, 3)`` joints at 30 fps (``sasi_zoo.data.motion.load_motion``)."""
        return load_recording(self.path, smplh_model)


def default_motion_root(babel_json: Path) -> Path:
    """``<root>/motion`` for ``<root>/babel_v1.0_release/<split>.json`` (the data layout of docs/data.md)."""
    return babel_json.resolve().parent.parent / "motion"


def find_inputs(
    path: str | Path, motion_root: str | Path | None = None, label_level: str = "proc_label"
) -> list[RecordingSource]:
    """The recordings of ``path``: a ``.npz`` file, every ``.npz`` under a folder (sorted), or a BABEL
    ``.json`` whose ``feat_p`` are read under ``motion_root`` (default :func:`default_motion_root`)."""
    path = Path(path)
    if path.is_dir():
        files = sorted(path.rglob("*.npz"))
        if not files:
            raise FileNotFoundError(f"{path}: no .npz motion file in this folder")
        return [RecordingSource(f) for f in files]
    if not path.is_file():
        raise FileNotFoundError(f"{path}: file not found (give a motion .npz, a folder or a BABEL .json)")
    if path.suffix == ".npz":
        return [RecordingSource(path)]
    if path.suffix == ".json":
        root = Path(motion_root) if motion_root else default_motion_root(path)
        out = []
        for seq in read_babel(path):
            label = label_text(seq.seq_labels[0], label_level) if seq.seq_labels else None
            out.append(RecordingSource(root / seq.feat_p, seq.sid, label))
        return out
    raise InputError(f"{path}: unsupported input (give a motion .npz, a folder of them or a BABEL .json)")
