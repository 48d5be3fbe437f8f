"""``EarlyRecognizer``: streaming early recognition, frames pushed as they arrive, only the past used.

What "observation ratio" means online. Training and Table I define the ratio against the *whole*
sequence, whose length a live stream does not know. Online, everything pushed since :meth:`reset` is the
observed part, and ``ratio`` is the fraction of the whole action that part is *assumed* to be:

* ``or_policy="resample"``: the observed frames are resampled to ``num_frames`` (all valid), exactly the
  training input at any ratio (``ratio`` plays no part);
* ``or_policy="pad"``: the whole action is assumed to last ``ceil(n / ratio)`` 30-fps frames for ``n``
  observed ones; the input is that virtual sequence resampled to ``num_frames`` with the first
  ``ceil(ratio * num_frames)`` frames kept (their source index clamped to the last observed frame) and the
  rest zero. ``ratio=1`` (the default) treats the observed part as the whole sequence.

With ``ratio=1`` the prediction after the last frame of a recording equals ``Recognizer.predict(...,
ratio=1.0)`` on it, for both policies (a test checks this).

Work reused between updates: the 30-fps resampling, centring and float16 rounding run once per incoming
frame (only the new frames are converted; the raw frames already consumed are dropped), the label-text
table of SASI is computed once at construction (``LabelEmbedder.table``), and the model is warmed. The
backbone and the segmenter run again at every update: nearest-frame interpolation to a fixed
``num_frames`` moves every frame's source index as the prefix grows (and the segmenter's FACT attention
spans the whole prefix), so no activation stays valid between updates. ``rate`` (Hz of stream time) bounds
how often that happens.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Any

import numpy as np
import torch

from sasi_zoo.core.batch import IGNORE_INDEX, NONE_INDEX
from sasi_zoo.data.motion import TARGET_FPS, subsample_to_30fps_indices
from sasi_zoo.data.samples import nearest_indices, observed_length
from sasi_zoo.data.transforms import to_model_layout
from sasi_zoo.inference.preprocess import Preprocessing, check_joints, model_input
from sasi_zoo.inference.recognizer import Recognizer


def online_view(n: int, pre: Preprocessing, ratio: float) -> tuple[np.ndarray, int]:
    """Source frame of each observed model frame and the observed count (module docstring)."""
    if pre.or_policy == "resample" or ratio >= 1.0:
        return nearest_indices(n, pre.num_frames), pre.num_frames
    total = max(n, math.ceil(n / ratio - 1e-9))
    valid = observed_length(ratio, pre.num_frames)
    return np.minimum(nearest_indices(total, pre.num_frames)[:valid], n - 1), valid


def online_input(
    centred: np.ndarray, pre: Preprocessing, ratio: float
) -> tuple[torch.Tensor, int, np.ndarray]:
    """``x (C, T, V, 1)``, ``valid_len`` and the observed source frames for the observed ``centred``."""
    if pre.or_policy == "resample" or ratio >= 1.0:
        return model_input(centred, pre, 1.0)  # the training cut itself
    src, valid = online_view(len(centred), pre, ratio)
    joints = np.zeros((pre.num_frames, *centred.shape[1:]), np.float32)
    joints[:valid] = centred[src]
    t = np.zeros(pre.num_frames, np.float32)
    t[:valid] = src / TARGET_FPS
    x = to_model_layout(joints, t if pre.use_timestamp else None)
    return torch.from_numpy(x), valid, src


def segments(
    frame_labels: np.ndarray, source: np.ndarray, name: Callable[[int], str]
) -> list[dict[str, Any]]:
    """Runs of the observed model-frame labels as ``{sub_action, start_s, end_s}`` ("none" runs left out);
    ``source`` is the 30-fps source frame of each observed model frame."""
    out: list[dict[str, Any]] = []
    labels = frame_labels[: len(source)]
    start = 0
    for i in range(1, len(labels) + 1):
        if i == len(labels) or labels[i] != labels[start]:
            k = int(labels[start])
            if k not in (NONE_INDEX, IGNORE_INDEX):
                end = (int(source[i - 1]) + 1) / TARGET_FPS
                out.append({"sub_action": name(k), "start_s": int(source[start]) / TARGET_FPS, "end_s": end})
            start = i
    return out


class EarlyRecognizer:
    """Streaming early recognition on top of a :class:`Recognizer` (module docstring).

    Args:
        recognizer: the loaded artifact with its preprocessing.
        fps: frame rate of the pushed frames (resampled to 30 fps like training).
        rate: most predictions per second of stream time (``prediction()`` reports the latest one).
        ratio: assumed fraction of the whole action seen so far (``or_policy="pad"`` only).
        top_k: classes listed in each prediction.
    """

    def __init__(
        self,
        recognizer: Recognizer,
        fps: float = 30.0,
        rate: float = 30.0,
        ratio: float = 1.0,
        top_k: int = 5,
    ) -> None:
        if not (fps > 0 and rate > 0 and 0 < ratio <= 1):
            raise ValueError(f"need fps > 0, rate > 0 and 0 < ratio <= 1, got {fps}, {rate}, {ratio}")
        self.recognizer, self.fps, self.rate, self.ratio, self.top_k = recognizer, fps, rate, ratio, top_k
        self._warm_up()
        self.reset()

    @classmethod
    def from_pretrained(cls, source: str, device: str | None = None, **kwargs: Any) -> EarlyRecognizer:
        return cls(Recognizer.from_pretrained(source, device=device), **kwargs)

    def _warm_up(self) -> None:
        """One run on a still pose: builds SASI's text table and warms the kernels."""
        pre = self.recognizer.pre
        still = np.zeros((2, 25, 3), np.float16)
        x, valid, _ = online_input(still, pre, self.ratio)
        device = self.recognizer.device
        self.recognizer.run(x[None].to(device), torch.tensor([valid], device=device))

    def reset(self) -> None:
        """Forget the stream (a new action begins)."""
        self._raw = np.zeros((0, 25, 3), np.float32)  # raw frames not yet consumed by the resampling
        self._raw_start = 0  # raw index of self._raw[0]
        self._num_raw = 0
        self._centred = np.zeros((256, 25, 3), np.float16)
        self._num = 0  # 30-fps frames so far
        self._origin: np.ndarray | None = None
        self._last_update = 0
        self._prediction: dict[str, Any] | None = None
        self.timeline: list[dict[str, Any]] = []

    @property
    def num_frames_30fps(self) -> int:
        return self._num

    def push(self, frames: np.ndarray) -> dict[str, Any] | None:
        """Append ``(k, 25, 3)`` frames (or one ``(25, 3)`` frame); returns the new prediction when an update
        was due (every ``30 / rate`` frames at 30 fps), else None."""
        frames = np.asarray(frames, np.float32)
        frames = check_joints(frames[None] if frames.ndim == 2 else frames, "pushed frames")
        self._raw = np.concatenate([self._raw, frames])
        self._num_raw += len(frames)
        keep = subsample_to_30fps_indices(self._num_raw, self.fps)[self._num :]
        if len(keep):
            self._append(self._raw[keep - self._raw_start])
            drop = int(keep[-1]) + 1 - self._raw_start
            self._raw, self._raw_start = self._raw[drop:], self._raw_start + drop
        if self._num and self._num - self._last_update >= TARGET_FPS / self.rate - 1e-9:
            return self.update()
        return None

    def _append(self, joints30: np.ndarray) -> None:
        pre = self.recognizer.pre
        if self._origin is None:
            self._origin = joints30[0, pre.center_joint] if pre.center_joint is not None else 0.0
        need = self._num + len(joints30)
        if need > len(self._centred):
            grown = np.zeros((max(need, 2 * len(self._centred)), 25, 3), np.float16)
            grown[: self._num] = self._centred[: self._num]
            self._centred = grown
        self._centred[self._num : need] = (joints30 - self._origin).astype(np.float16)
        self._num = need

    def update(self) -> dict[str, Any] | None:
        """Predict now on everything observed so far (None before the first frame)."""
        if not self._num:
            return None
        rec = self.recognizer
        x, valid, source = online_input(self._centred[: self._num], rec.pre, self.ratio)
        out = rec.run(x[None].to(rec.device), torch.tensor([valid], device=rec.device))
        result: dict[str, Any] = {"time_s": self._num / TARGET_FPS, "frames": self._num}
        result.update(rec.describe(out, 0, self.top_k))
        if out["logits"] is not None:
            result["probs"] = out["logits"][0].float().softmax(-1).cpu().numpy()
        if out["frame_labels"] is not None:
            labels = out["frame_labels"][0].cpu().numpy()
            result["segments"] = segments(labels, source, rec.sub_action_name)
        self._last_update = self._num
        self._prediction = result
        self.timeline.append(result)
        return result

    def prediction(self) -> dict[str, Any] | None:
        """The latest prediction (made at the last update, at most ``1 / rate`` s of stream ago): ``time_s,
        frames, label, prob, top_k, probs`` and, for SASI, ``sub_actions`` and ``segments`` seen so far."""
        return self._prediction if self._prediction is not None else self.update()

    def benchmark(self, joints: np.ndarray | None = None, seconds: float = 10.0) -> dict[str, float]:
        """:func:`benchmark_stream` on this recognizer."""
        return benchmark_stream(self, joints, seconds)


def still_motion(num_frames: int, seed: int = 0) -> np.ndarray:
    """A smooth random ``(n, 25, 3)`` motion for benchmarks (a random walk of the whole skeleton)."""
    rng = np.random.default_rng(seed)
    pose = rng.normal(size=(1, 25, 3)).astype(np.float32)
    walk = np.cumsum(0.01 * rng.normal(size=(num_frames, 1, 3)), axis=0).astype(np.float32)
    return pose + walk


def benchmark_stream(
    early: EarlyRecognizer, joints: np.ndarray | None = None, seconds: float = 10.0
) -> dict[str, float]:
    """Replay ``joints`` at ``early.fps`` (default: ``seconds`` of :func:`still_motion`) as fast as possible,
    one push per ``1 / rate`` s of stream; the sustained update rate and how it compares with real time."""
    if joints is None:
        joints = still_motion(max(1, int(round(seconds * early.fps))))
    early.reset()
    step = max(1, int(round(early.fps / early.rate)))
    start = time.perf_counter()
    for i in range(0, len(joints), step):
        early.push(joints[i : i + step])
    wall = time.perf_counter() - start
    updates = len(early.timeline)
    stream = len(joints) / early.fps
    return {
        "updates": updates,
        "wall_s": wall,
        "updates_per_s": updates / wall,
        "stream_s": stream,
        "realtime_factor": stream / wall,
        "rate": early.rate,
    }
