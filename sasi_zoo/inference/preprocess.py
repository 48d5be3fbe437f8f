"""A raw recording -> the model input an artifact was trained on, from its ``preprocessing`` dict.

Every step reuses the data layer (``docs/data.md``), so a user's file goes through exactly what a training
sample went through:

1. joints ``(n, 25, 3)`` in NTU-25 order at any frame rate, sub-sampled to 30 fps by BABEL's rule
   (:func:`sasi_zoo.data.motion.subsample_to_30fps_indices`; files through
   :func:`sasi_zoo.data.motion.load_motion`, which also reads raw AMASS SMPL-H files);
2. centred on the first frame's ``centering["joint"]`` (``sasi_zoo.data.prepare``) and rounded to float16,
   as the preprocessing cache stores every training sample;
3. cut at an observation ratio with the artifact's ``or_policy`` and interpolated to ``num_frames``
   (:func:`sasi_zoo.data.samples.cut_sample`), with the timestamp channel when ``use_timestamp``
   (:func:`sasi_zoo.data.transforms.to_model_layout`).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch

from sasi_zoo.core.skeleton import NUM_JOINTS
from sasi_zoo.data.motion import MAX_ABS_COORD, TARGET_FPS, load_motion, subsample_to_30fps_indices
from sasi_zoo.data.samples import cut_sample
from sasi_zoo.data.transforms import to_model_layout

SUPPORTED_LAYOUT = "ntu25"


class InputError(ValueError):
    """A recording or a preprocessing dict that cannot be used; the message says which and what to do."""


@dataclass(frozen=True)
class Preprocessing:
    """The fields of an artifact's ``preprocessing`` dict that turn a recording into a model input."""

    num_frames: int
    use_timestamp: bool
    or_policy: str
    center_joint: int | None

    @classmethod
    def from_dict(cls, pre: dict[str, Any] | None, source: str = "the model") -> Preprocessing:
        """Checks the dict (layout, fps, centring) and says what to do when it cannot be used."""
        if not pre:
            raise InputError(
                f"{source} records no preprocessing (an untrained or raw model): give a trained artifact, or "
                "pass preprocessing={'num_frames': ..., 'use_timestamp': ..., 'or_policy': ..., ...}"
            )
        layout = pre.get("layout", SUPPORTED_LAYOUT)
        if layout != SUPPORTED_LAYOUT:
            raise InputError(
                f"{source}: joint layout {layout!r} is not supported (only {SUPPORTED_LAYOUT!r})"
            )
        fps = pre.get("fps", TARGET_FPS)
        if fps != TARGET_FPS:
            raise InputError(f"{source}: trained at {fps} fps; the data layer resamples to {TARGET_FPS} only")
        centering = pre.get("centering") or {}
        if centering and centering.get("frame", "first") != "first":
            raise InputError(f"{source}: centring on frame {centering.get('frame')!r} is not supported")
        return cls(
            num_frames=int(pre["num_frames"]),
            use_timestamp=bool(pre["use_timestamp"]),
            or_policy=str(pre.get("or_policy", "pad")),
            center_joint=centering.get("joint") if centering else None,
        )

    @property
    def in_channels(self) -> int:
        return 4 if self.use_timestamp else 3


def check_joints(joints: np.ndarray, what: str = "joints") -> np.ndarray:
    """``(n, 25, 3)`` finite float32 joints, or a one-line error naming ``what``."""
    joints = np.asarray(joints)
    if joints.ndim != 3 or joints.shape[1:] != (NUM_JOINTS, 3):
        raise InputError(f"{what}: joints must be (T, 25, 3) in NTU-25 order, got {joints.shape}")
    if len(joints) == 0:
        raise InputError(f"{what}: the recording has no frames")
    if not np.isfinite(joints).all():
        raise InputError(f"{what}: joints contain NaN or inf")
    if np.abs(joints).max() > MAX_ABS_COORD:  # centred float16 would overflow to inf (data.motion)
        raise InputError(f"{what}: joints must be metres within +-{MAX_ABS_COORD:g}")
    return joints.astype(np.float32, copy=False)


def to_30fps(joints: np.ndarray, fps: float, what: str = "joints") -> np.ndarray:
    """BABEL's 30-fps sub-sampling of ``(n, 25, 3)`` joints recorded at ``fps``."""
    if not (fps > 0 and math.isfinite(fps)):
        raise InputError(f"{what}: frame rate must be positive, got {fps}")
    joints = check_joints(joints, what)
    return joints[subsample_to_30fps_indices(len(joints), float(fps))]


def center(joints30: np.ndarray, pre: Preprocessing, origin: np.ndarray | None = None) -> np.ndarray:
    """Centre on the first frame's centring joint (or ``origin``) and round to float16 like the cache."""
    if pre.center_joint is not None:
        joints30 = joints30 - (joints30[0, pre.center_joint] if origin is None else origin)
    return joints30.astype(np.float16)


def load_recording(path: str | os.PathLike, smplh_model: str | None = None) -> np.ndarray:
    """A motion ``.npz`` (``joints`` + ``fps``, or AMASS ``poses`` + ``mocap_framerate``) at 30 fps."""
    return load_motion(Path(path), smplh_model)[0]


def model_input(
    centred: np.ndarray, pre: Preprocessing, ratio: float
) -> tuple[torch.Tensor, int, np.ndarray]:
    """``x (C, T, V, 1)``, ``valid_len`` and the 30-fps source frame of every observed model frame."""
    n = len(centred)
    cut = cut_sample(
        centred, np.zeros(n, np.int16), np.zeros(0, np.int64), np.zeros(0, np.int32),
        pre.num_frames, ratio, pre.or_policy,
    )  # fmt: skip
    x = to_model_layout(cut["joints"], cut["t"] if pre.use_timestamp else None)
    valid = int(cut["valid_len"])
    source = np.rint(cut["t"][:valid] * TARGET_FPS).astype(np.int64)
    return torch.from_numpy(x), valid, source
