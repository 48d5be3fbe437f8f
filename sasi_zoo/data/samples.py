"""From BABEL sequences to SASI samples, and the observation-ratio (OR) cut.

A sample (the SASI protocol, ``shared/research/fact_babel.md`` C.3 and G) is one whole sequence:

* holistic action = the (merged) text of the **first** sequence label ``seq_ann.labels[0]``;
* sub-actions = the frame labels in temporal order (``start_t``, then ``end_t``); with ``frame_ann: null``
  the sequence label itself (spanning the sequence); ``"transition"`` and label-less segments removed;
* per-frame sub-action labels on BABEL's 30-fps grid: a label covers frames
  ``floor(30 start_t) .. floor(30 end_t) - 1`` (BABEL's ``int(30 t)`` frame bounds); where labels overlap
  the **most recently begun** label wins (ties: the shorter one), which is also the only causal choice;
  frames no label covers are ``NONE_INDEX`` ("none").

Fixed length ``T`` (the paper's "interpolated to a fixed sample length using the nearest-neighbor
strategy"): output frame ``j`` takes source frame ``min(n - 1, floor((j + 0.5) n / T))``; the timestamp
channel is the source frame's time in seconds, so (x, y, z, t) are interpolated together.

OR cut (``or_policy``), both with no future information:

* ``"pad"`` (InfoGCN++ style, the default): the full sequence is resampled to ``T``, the first
  ``ceil(r T)`` frames are kept, later frames are zero and their ``frame_labels`` ``IGNORE_INDEX``;
* ``"resample"``: the first ``ceil(r n)`` source frames are cropped and resampled to ``T``.

Only sub-actions that have begun by the last observed source frame appear in ``sub_labels``.
"""

from __future__ import annotations

import math

import numpy as np

from sasi_zoo.core.batch import IGNORE_INDEX, NONE_INDEX
from sasi_zoo.data.babel import SOURCE_FPS

OR_POLICIES = ("pad", "resample")
_EPS = 1e-6


def time_to_frame(t: float) -> int:
    """BABEL's 30-fps frame index of a time in seconds (``int(30 t)``, robust to float round-off)."""
    return int(math.floor(SOURCE_FPS * t + _EPS))


def observed_length(ratio: float, n: int) -> int:
    """Frames observed at OR ``ratio`` out of ``n``: ``ceil(ratio * n)``, at least 1."""
    if not 0.0 < ratio <= 1.0:
        raise ValueError(f"observation ratio must be in (0, 1], got {ratio}")
    return max(1, min(n, math.ceil(ratio * n - 1e-9)))


def nearest_indices(n: int, length: int) -> np.ndarray:
    """Nearest-neighbour source index of each of ``length`` output frames for ``n`` source frames."""
    j = np.arange(length, dtype=np.float64)
    return np.minimum(np.floor((j + 0.5) * n / length).astype(np.int64), n - 1)


def paint_frame_labels(num_frames: int, spans: list[tuple[int, int, int]]) -> np.ndarray:
    """Per-frame labels from ``(start_frame, end_frame, index)`` spans (end exclusive), latest start wins."""
    out = np.full(num_frames, NONE_INDEX, dtype=np.int16)
    for start, end, index in sorted(spans, key=lambda s: (s[0], -(s[1] - s[0]))):
        out[max(start, 0) : min(end, num_frames)] = index
    return out


def or_view(num_src: int, num_frames: int, ratio: float, policy: str) -> tuple[np.ndarray, int]:
    """Source index of each of the ``num_frames`` output frames and the number observed at ``ratio``.

    Entries after the observed length are placeholders (the caller zeroes them).
    """
    if policy == "pad":
        return nearest_indices(num_src, num_frames), observed_length(ratio, num_frames)
    if policy == "resample":
        return nearest_indices(observed_length(ratio, num_src), num_frames), num_frames
    raise ValueError(f"or_policy must be one of {OR_POLICIES}, got {policy!r}")


def cut_sample(
    joints: np.ndarray,
    frame_labels: np.ndarray,
    sub_ids: np.ndarray,
    sub_start: np.ndarray,
    num_frames: int,
    ratio: float,
    policy: str,
) -> dict[str, np.ndarray | int]:
    """One sample at OR ``ratio``: ``joints`` ``(T, V, 3)``, ``t`` ``(T,)`` in seconds, ``frame_labels``
    ``(T,)``, ``sub_ids`` (observed sub-actions in order) and ``valid_len``; nothing after the cut is kept.

    ``joints`` ``(n, V, 3)`` and ``frame_labels`` ``(n,)`` are on the 30-fps grid; ``sub_start`` holds the
    start frame of each sub-action in ``sub_ids``.
    """
    src, valid = or_view(len(joints), num_frames, ratio, policy)
    x = joints[src].astype(np.float32)
    t = (src / SOURCE_FPS).astype(np.float32)
    frames = frame_labels[src].astype(np.int64)
    x[valid:] = 0.0
    t[valid:] = 0.0
    frames[valid:] = IGNORE_INDEX
    last_seen = int(src[valid - 1])
    return {
        "joints": x,
        "t": t,
        "frame_labels": frames,
        "sub_ids": sub_ids[sub_start <= last_seen],
        "valid_len": valid,
    }
