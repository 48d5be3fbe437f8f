"""Small composable transforms on a sample's joints ``(T, V, 3)`` (applied before the channel layout).

:class:`RandomRotation` is CTR-GCN's ``random_rot`` (``feeders/tools.py`` of github.com/Uason-Chen/CTR-GCN,
re-implemented): three angles drawn from U(-theta, theta), theta = 0.3 rad, one rotation ``Rz Ry Rx`` for
the whole sequence, applied to every joint; zero (unobserved) frames stay zero. Angles come from torch's
global generator so that Lightning's ``seed_everything(workers=True)`` makes them reproducible.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
import torch

Transform = Callable[[np.ndarray], np.ndarray]


def rotation_matrix(angles: Sequence[float]) -> np.ndarray:
    """CTR-GCN's ``Rz @ Ry @ Rx`` for angles ``(ax, ay, az)`` in radians (its sign conventions)."""
    ax, ay, az = (float(a) for a in angles)
    cx, sx, cy, sy, cz, sz = np.cos(ax), np.sin(ax), np.cos(ay), np.sin(ay), np.cos(az), np.sin(az)
    rx = np.array([[1, 0, 0], [0, cx, sx], [0, -sx, cx]])
    ry = np.array([[cy, 0, -sy], [0, 1, 0], [sy, 0, cy]])
    rz = np.array([[cz, sz, 0], [-sz, cz, 0], [0, 0, 1]])
    return rz @ ry @ rx


class RandomRotation:
    """Rotate a ``(T, V, 3)`` sequence by one random ``rotation_matrix`` with angles in U(-theta, theta)."""

    def __init__(self, theta: float = 0.3) -> None:
        self.theta = theta

    def __call__(self, joints: np.ndarray) -> np.ndarray:
        angles = (torch.rand(3, dtype=torch.float64) * 2.0 - 1.0) * self.theta
        return (joints @ rotation_matrix(angles.tolist()).T).astype(joints.dtype)


class Compose:
    """Apply transforms in order."""

    def __init__(self, transforms: Sequence[Transform]) -> None:
        self.transforms = list(transforms)

    def __call__(self, joints: np.ndarray) -> np.ndarray:
        for transform in self.transforms:
            joints = transform(joints)
        return joints


def to_model_layout(joints: np.ndarray, t: np.ndarray | None) -> np.ndarray:
    """``(T, V, 3)`` joints (and optional ``(T,)`` timestamps as a 4th channel) to ``(C, T, V, M=1)``."""
    x = joints.transpose(2, 0, 1)
    if t is not None:
        x = np.concatenate([x, np.broadcast_to(t[None, :, None], (1, *x.shape[1:]))], axis=0)
    return np.ascontiguousarray(x[..., None], dtype=np.float32)
