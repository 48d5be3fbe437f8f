"""Motion files: ``<motion_root>/<feat_p>`` as 25 NTU-order joints at 30 fps.

Two ``.npz`` layouts are accepted:

* pre-extracted joints: ``joints`` of shape ``(T, 25, 3)`` in NTU-25 order (see
  :data:`sasi_zoo.models.graph.NTU25_JOINT_NAMES`) and ``fps`` (what ``data synth`` writes);
* raw AMASS "SMPL+H G" parameters: ``poses`` ``(T, 156)``, ``trans`` and ``mocap_framerate``.

Raw AMASS goes through the SMPL-H body model exactly as BABEL's action-recognition recipe
(``action_recognition/data_gen/dutils.py::store_ntu_jpos`` and ``create_dataset.py`` of
github.com/abhinanda-punnakkal/BABEL; ``shared/research/fact_babel.md`` C.3): ``smplx.SMPLH`` with the male
model, ``use_pca=False``, no betas and no translation, ``global_orient = poses[:, :3]``, ``body_pose =
poses[:, 3:66]``, hands ``poses[:, 66:111]`` / ``poses[:, 111:156]``; then the 25 joints
:data:`SMPLH_TO_NTU25` of the 73 SMPL-H output joints. Deviation: BABEL runs one frame per forward pass;
we batch frames, which gives the same joints. The optional dependency is ``smplx`` (``pip install
'sasi_zoo[smpl]'``) and the licensed model file ``SMPLH_male.pkl`` (MANO-merged SMPL-H from
https://mano.is.tue.mpg.de) given by argument or by the ``SASI_ZOO_SMPLH_MODEL`` environment variable.

Every sequence is then sub-sampled to 30 fps as BABEL's ``_subsample_to_30fps`` does
(:func:`subsample_to_30fps_indices`).

Limits (each broken one is a :class:`MotionError` naming the file): the file is a zip ``.npz`` of at most
:data:`MAX_MOTION_BYTES`, and so is each array once decompressed (checked from its header before it is
read, so a zip bomb or a header claiming a huge ``T`` costs nothing); arrays hold real numbers (no objects,
strings, booleans or complex numbers); the frame rate is in ``[MIN_FPS, MAX_FPS]`` Hz; the motion lasts at
most ``MAX_DURATION_S`` seconds; coordinates are finite and within ``MAX_ABS_COORD`` metres, so that the
float16 cache (:mod:`sasi_zoo.data.prepare`) never overflows to ``inf`` (float16 tops out at 65504).
"""

from __future__ import annotations

import functools
import math
import os
import zipfile
import zlib
from pathlib import Path

import numpy as np

from sasi_zoo.core.skeleton import NUM_JOINTS
from sasi_zoo.data.babel import MAX_DURATION_S
from sasi_zoo.data.problems import BabelDataError

SMPLH_MODEL_ENV = "SASI_ZOO_SMPLH_MODEL"
TARGET_FPS = 30
# SMPL-H output joints taken by BABEL for the NTU-25 layout (63, 64, 68, 69 are smplx vertex joints).
SMPLH_TO_NTU25: tuple[int, ...] = (
    0, 3, 12, 15, 16, 18, 20, 22, 17, 19, 21, 37, 1, 4, 7, 10, 2, 5, 8, 11, 9, 63, 64, 68, 69,
)  # fmt: skip
_SMPLH_POSE_DIM = 156
_SMPLH_CHUNK = 512  # frames per body-model forward pass
MIN_FPS, MAX_FPS = 1.0, 1000.0  # accepted source frame rates (AMASS: 60 to 250 Hz)
MAX_MOTION_BYTES = 2**30  # per motion file and per decompressed array
MAX_ABS_COORD = 1000.0  # metres; joints beyond it are an error, not a float16 inf in the cache
# what a damaged archive raises: a bad CRC or deflate stream, encryption, an unknown compression method, ...
_READ_ERRORS = (
    ValueError, OSError, EOFError, KeyError, RuntimeError, NotImplementedError, zipfile.BadZipFile,
    zlib.error,
)  # fmt: skip


class MotionError(BabelDataError):
    """A motion file that cannot be used; ``kind`` is the problem category used by ``data check``."""

    def __init__(self, kind: str, message: str) -> None:
        super().__init__(message)
        self.kind = kind


def subsample_to_30fps_indices(num_frames: int, fps: float) -> np.ndarray:
    """Frame indices BABEL keeps when sub-sampling a ``fps`` sequence of ``num_frames`` to 30 fps.

    BABEL's rule: when ``int(fps)`` is a multiple of 30, every ``fps/30``-th frame (computed like
    ``np.arange(0, T, fps/30, dtype=int)``, i.e. a step of ``int(fps/30)``); otherwise (100, 250 Hz, and
    jittered rates such as 119.88) the pattern ``floor(fps/30 * k)``, ``k = 0..29``, inside every full
    second of ``int(fps)`` frames, plus the same pattern for the partial last second.
    """
    if not MIN_FPS <= fps <= MAX_FPS:  # also NaN; below 1 Hz the rule would repeat frame 0 forever
        raise ValueError(f"frame rate must be in [{MIN_FPS:g}, {MAX_FPS:g}] Hz, got {fps}")
    if num_frames <= 0:
        return np.zeros(0, dtype=np.int64)
    per_sec = int(fps)
    if per_sec % TARGET_FPS == 0:
        step = fps / TARGET_FPS
        count = math.ceil(num_frames / step)
        return np.arange(count, dtype=np.int64) * int(step)
    pattern = np.floor(fps / TARGET_FPS * np.arange(TARGET_FPS)).astype(np.int64)
    full_seconds = num_frames // per_sec
    idx = (np.arange(full_seconds, dtype=np.int64)[:, None] * per_sec + pattern[None, :]).reshape(-1)
    if num_frames % per_sec:
        last = full_seconds * per_sec + pattern
        idx = np.concatenate([idx, last[last < num_frames]])
    return idx


def resolve_smplh_model(smplh_model: str | os.PathLike | None = None) -> Path:
    """The SMPL-H model file: the argument, else ``$SASI_ZOO_SMPLH_MODEL``; a clear error when missing."""
    given = smplh_model or os.environ.get(SMPLH_MODEL_ENV)
    how = (
        f"Download the MANO-merged SMPL-H model (SMPLH_male.pkl, https://mano.is.tue.mpg.de, licence "
        f"required) and set {SMPLH_MODEL_ENV}=/path/to/SMPLH_male.pkl (or pass smplh_model=...)."
    )
    if not given:
        raise MotionError("smplh_missing", f"raw AMASS SMPL-H parameters need the SMPL-H body model. {how}")
    path = Path(given)
    if path.is_dir():
        path = path / "SMPLH_male.pkl"
    if not path.is_file():
        raise MotionError("smplh_missing", f"SMPL-H model file {path} does not exist. {how}")
    return path


def _import_smplx():
    try:
        import smplx
    except ImportError as e:
        raise MotionError(
            "smplh_missing",
            "raw AMASS SMPL-H parameters need the optional package smplx: "
            "pip install 'sasi_zoo[smpl]' (or pip install smplx)",
        ) from e
    return smplx


@functools.lru_cache(maxsize=2)
def _body_model(model_path: str):
    """The SMPL-H body model, loaded once per file (loading the pickle dominates short sequences)."""
    smplx = _import_smplx()
    return smplx.SMPLH(model_path, create_transl=False, ext="pkl", gender="male", use_pca=False, batch_size=1)


def smplh_to_ntu25(poses: np.ndarray, smplh_model: str | os.PathLike | None = None) -> np.ndarray:
    """``(T, 156)`` AMASS SMPL-H poses to ``(T, 25, 3)`` NTU-order joints, BABEL's recipe (module doc)."""
    import torch

    body = _body_model(str(resolve_smplh_model(smplh_model)))
    num_betas = int(getattr(body, "num_betas", 10))
    index = torch.tensor(SMPLH_TO_NTU25)
    out = []
    with torch.no_grad():
        for start in range(0, len(poses), _SMPLH_CHUNK):
            p = torch.as_tensor(np.asarray(poses[start : start + _SMPLH_CHUNK], dtype=np.float32))
            res = body(
                betas=torch.zeros(len(p), num_betas),
                global_orient=p[:, 0:3],
                body_pose=p[:, 3:66],
                left_hand_pose=p[:, 66:111],
                right_hand_pose=p[:, 111:156],
            )
            out.append(res.joints[:, index].cpu().numpy())
    return np.concatenate(out, axis=0).astype(np.float32)


def _array(archive, key: str, path: Path) -> np.ndarray:
    """Entry ``key`` of an open ``.npz``, its header checked first: real numbers, at most the byte limit."""
    member = f"{key}.npy" if f"{key}.npy" in archive.zip.namelist() else key
    try:
        info = archive.zip.getinfo(member)
        with archive.zip.open(info) as f:
            version = np.lib.format.read_magic(f)
            header = (
                np.lib.format.read_array_header_1_0
                if version == (1, 0)
                else np.lib.format.read_array_header_2_0
            )
            shape, _, dtype = header(f)
    except _READ_ERRORS as e:
        raise MotionError("bad_motion", f"{path}: entry {key!r} is not a readable array ({e})") from e
    if dtype.kind not in "iuf":
        raise MotionError("bad_motion", f"{path}: {key!r} must hold real numbers, got dtype {dtype}")
    nbytes = math.prod(shape) * dtype.itemsize
    if max(nbytes, info.file_size) > MAX_MOTION_BYTES:
        raise MotionError(
            "too_large", f"{path}: {key!r} {shape} holds more than the limit of {MAX_MOTION_BYTES} bytes"
        )
    if nbytes > info.file_size:
        raise MotionError("bad_motion", f"{path}: {key!r} is truncated (header says {shape} {dtype})")
    try:
        return np.asarray(archive[key])
    except _READ_ERRORS as e:
        raise MotionError("bad_motion", f"{path}: entry {key!r} is unreadable ({e})") from e


def _scalar(archive, key: str, path: Path) -> float:
    value = _array(archive, key, path)
    if value.size != 1:
        raise MotionError("bad_motion", f"{path}: {key!r} must be one number, got shape {value.shape}")
    return float(value.reshape(()))


def _open(path: Path):
    """The ``.npz`` archive at ``path`` (a clear :class:`MotionError` when it is missing or not one)."""
    try:
        size = path.stat().st_size if path.is_file() else None
    except (OSError, ValueError) as e:  # a name too long, a NUL byte, a symlink loop
        raise MotionError("missing_motion", f"motion file {path} cannot be opened ({e})") from e
    if size is None:
        raise MotionError("missing_motion", f"motion file {path} not found (expected <motion_root>/<feat_p>)")
    if size > MAX_MOTION_BYTES:
        raise MotionError("too_large", f"{path}: {size} bytes, more than the limit of {MAX_MOTION_BYTES}")
    try:
        if not zipfile.is_zipfile(path):
            raise ValueError("not a zip archive")
        return np.load(path, allow_pickle=False)
    except _READ_ERRORS as e:
        raise MotionError("bad_motion", f"{path}: not a readable .npz archive ({e})") from e


def _check_values(values: np.ndarray, what: str, path: Path) -> None:
    flat = values.reshape(len(values), -1)
    if not np.isfinite(flat).all():
        bad = int((~np.isfinite(flat)).any(axis=1).sum())
        raise MotionError("non_finite", f"{path}: {what} contain NaN or inf in {bad} frame(s)")
    if what == "joints" and flat.size and np.abs(flat).max() > MAX_ABS_COORD:
        raise MotionError(
            "out_of_range",
            f"{path}: joints reach {float(np.abs(flat).max()):.4g}; coordinates must be metres within "
            f"+-{MAX_ABS_COORD:g}",
        )


def load_motion(
    path: str | os.PathLike, smplh_model: str | os.PathLike | None = None
) -> tuple[np.ndarray, float]:
    """Load one motion file as ``(T, 25, 3)`` float32 joints at 30 fps; also returns the source fps.

    Raises :class:`MotionError` (kinds ``missing_motion``, ``bad_motion``, ``too_large``, ``wrong_joints``,
    ``zero_length``, ``bad_fps``, ``too_long``, ``non_finite``, ``out_of_range``, ``smplh_missing``) with the
    file in the message; the limits are in the module docstring.
    """
    path = Path(path)
    with _open(path) as data:
        keys = set(data.files)
        if "joints" in keys:
            if "fps" not in keys:
                raise MotionError("bad_motion", f"{path}: 'joints' needs an 'fps' entry")
            source, fps, what = _array(data, "joints", path), _scalar(data, "fps", path), "joints"
            if source.ndim != 3 or source.shape[1:] != (NUM_JOINTS, 3):
                raise MotionError(
                    "wrong_joints", f"{path}: joints must be (T, 25, 3) in NTU-25 order, got {source.shape}"
                )
        elif "poses" in keys:
            if "mocap_framerate" not in keys:
                raise MotionError(
                    "bad_motion", f"{path}: AMASS 'poses' need 'mocap_framerate' (SMPL+H G release)"
                )
            source, fps, what = _array(data, "poses", path), _scalar(data, "mocap_framerate", path), "poses"
            if source.ndim != 2 or source.shape[1] != _SMPLH_POSE_DIM:
                raise MotionError(
                    "wrong_joints",
                    f"{path}: SMPL-H poses must be (T, 156), got {source.shape} "
                    "(SMPL-X files are not supported; use the SMPL+H G release)",
                )
        else:
            raise MotionError(
                "bad_motion",
                f"{path}: expected 'joints'+'fps' or AMASS 'poses'+'mocap_framerate', found {sorted(keys)}",
            )
    n = len(source)
    if n == 0:
        raise MotionError("zero_length", f"{path}: the motion has no frames")
    if not MIN_FPS <= fps <= MAX_FPS:
        raise MotionError(
            "bad_fps", f"{path}: frame rate must be in [{MIN_FPS:g}, {MAX_FPS:g}] Hz, got {fps}"
        )
    if n / fps > MAX_DURATION_S:
        raise MotionError(
            "too_long", f"{path}: {n} frames at {fps:g} Hz last more than the limit of {MAX_DURATION_S:.0f} s"
        )
    _check_values(source, what, path)
    keep = subsample_to_30fps_indices(n, fps)
    if what == "poses":
        try:
            out = smplh_to_ntu25(source[keep], smplh_model)
        except MotionError as e:  # the body model is missing: name the motion file that needs it
            raise MotionError(e.kind, f"{path}: {e}") from e
        if not np.isfinite(out).all():
            raise MotionError("non_finite", f"{path}: the SMPL-H body model returned NaN or inf joints")
        _check_values(out, "joints", path)
    else:
        out = source[keep]
    return np.asarray(out, dtype=np.float32), fps
