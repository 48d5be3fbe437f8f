"""Motion loading: BABEL's 30-fps sub-sampling pattern (hand-worked), joints files, SMPL-H path."""

from __future__ import annotations

import sys
import types

import numpy as np
import pytest
from data_fixtures import ramp_joints

from sasi_zoo.data import motion
from sasi_zoo.data.motion import (
    SMPLH_MODEL_ENV,
    SMPLH_TO_NTU25,
    MotionError,
    load_motion,
    subsample_to_30fps_indices,
)

# floor(10/3 * k), k = 0..29, written out by hand: the 100 Hz pattern inside one second
PATTERN_100 = [
    0,
    3,
    6,
    10,
    13,
    16,
    20,
    23,
    26,
    30,
    33,
    36,
    40,
    43,
    46,
    50,
    53,
    56,
    60,
    63,
    66,
    70,
    73,
    76,
    80,
    83,
    86,
    90,
    93,
    96,
]
# floor(25/3 * k): 250 Hz
PATTERN_250 = [
    0,
    8,
    16,
    25,
    33,
    41,
    50,
    58,
    66,
    75,
    83,
    91,
    100,
    108,
    116,
    125,
    133,
    141,
    150,
    158,
    166,
    175,
    183,
    191,
    200,
    208,
    216,
    225,
    233,
    241,
]


def test_subsample_100hz_full_and_partial_seconds():
    idx = subsample_to_30fps_indices(250, 100.0).tolist()
    partial = [0, 3, 6, 10, 13, 16, 20, 23, 26, 30, 33, 36, 40, 43, 46]  # pattern entries < 50
    assert idx == PATTERN_100 + [100 + i for i in PATTERN_100] + [200 + i for i in partial]


def test_subsample_250hz():
    idx = subsample_to_30fps_indices(260, 250.0).tolist()
    assert idx == PATTERN_250 + [250, 258]


def test_subsample_multiples_of_30():
    assert subsample_to_30fps_indices(10, 120.0).tolist() == [0, 4, 8]
    assert subsample_to_30fps_indices(7, 60.0).tolist() == [0, 2, 4, 6]
    assert subsample_to_30fps_indices(4, 30.0).tolist() == [0, 1, 2, 3]
    assert subsample_to_30fps_indices(11, 150.0).tolist() == [0, 5, 10]


def test_subsample_jittered_rate_uses_per_second_pattern():
    # int(59.94) = 59 is not a multiple of 30: pattern floor(1.998 k) within blocks of 59 frames
    idx = subsample_to_30fps_indices(62, 59.94).tolist()
    first = [int(np.floor(1.998 * k)) for k in range(30)]
    assert first[:4] == [0, 1, 3, 5] and idx == first + [59, 60]


def test_load_joints_resamples_to_30fps(tmp_path):
    joints = ramp_joints(20)
    np.savez(tmp_path / "m.npz", joints=joints, fps=60.0)
    out, fps = load_motion(tmp_path / "m.npz")
    assert fps == 60.0 and out.dtype == np.float32 and out.shape == (10, 25, 3)
    np.testing.assert_array_equal(out, joints[::2])


@pytest.mark.parametrize(
    ("arrays", "kind", "needle"),
    [
        ({"joints": np.zeros((5, 24, 3)), "fps": 30.0}, "wrong_joints", "(5, 24, 3)"),
        ({"joints": np.zeros((0, 25, 3)), "fps": 30.0}, "zero_length", "no frames"),
        ({"joints": np.full((3, 25, 3), np.nan), "fps": 30.0}, "non_finite", "NaN or inf in 3 frame"),
        ({"joints": np.zeros((3, 25, 3))}, "bad_motion", "'fps'"),
        ({"poses": np.zeros((3, 165)), "mocap_framerate": 120.0}, "wrong_joints", "(T, 156)"),
        ({"something": np.zeros(3)}, "bad_motion", "expected 'joints'"),
    ],
)
def test_bad_motion_files(tmp_path, arrays, kind, needle):
    path = tmp_path / "bad.npz"
    np.savez(path, **arrays)
    with pytest.raises(MotionError) as err:
        load_motion(path)
    assert err.value.kind == kind and needle in str(err.value) and str(path) in str(err.value)


def test_missing_motion_file(tmp_path):
    with pytest.raises(MotionError, match="not found") as err:
        load_motion(tmp_path / "CMU" / "x_poses.npz")
    assert err.value.kind == "missing_motion"


def _amass(tmp_path, frames=8, fps=120.0):
    path = tmp_path / "a_poses.npz"
    np.savez(
        path,
        poses=np.random.default_rng(0).normal(size=(frames, 156)) * 0.1,
        trans=np.zeros((frames, 3)),
        betas=np.zeros(16),
        mocap_framerate=fps,
    )
    return path


def test_smplh_without_model_says_what_to_do(tmp_path, monkeypatch):
    monkeypatch.delenv(SMPLH_MODEL_ENV, raising=False)
    with pytest.raises(MotionError, match=rf"SMPLH_male\.pkl.*{SMPLH_MODEL_ENV}") as err:
        load_motion(_amass(tmp_path))
    assert err.value.kind == "smplh_missing"
    monkeypatch.setenv(SMPLH_MODEL_ENV, str(tmp_path / "nowhere.pkl"))
    with pytest.raises(MotionError, match="nowhere.pkl does not exist"):
        load_motion(_amass(tmp_path))


def test_smplh_without_smplx_says_what_to_install(tmp_path, monkeypatch):
    model = tmp_path / "SMPLH_male.pkl"
    model.write_bytes(b"x")
    monkeypatch.setitem(sys.modules, "smplx", None)  # import smplx -> ImportError
    motion._body_model.cache_clear()
    with pytest.raises(MotionError, match=r"pip install 'sasi_zoo\[smpl\]'"):
        load_motion(_amass(tmp_path), smplh_model=model)


def test_smplh_recipe_arguments_and_joint_selection(tmp_path, monkeypatch):
    """A stand-in for smplx.SMPLH records BABEL's arguments; joint j of frame f has value 10 f + j / 100."""
    import torch

    calls = {}

    class FakeSMPLH:
        num_betas = 10

        def __init__(self, model_path, **kw):
            calls["init"] = (model_path, kw)

        def __call__(self, betas, global_orient, body_pose, left_hand_pose, right_hand_pose):
            calls["shapes"] = [
                tuple(t.shape) for t in (betas, global_orient, body_pose, left_hand_pose, right_hand_pose)
            ]
            calls["body0"] = body_pose[:, 0].clone()
            frame = global_orient[:, :1] * 0 + torch.arange(len(global_orient))[:, None] * 10.0
            joints = (frame + torch.arange(73.0) / 100).unsqueeze(-1).expand(-1, -1, 3)
            return types.SimpleNamespace(joints=joints)

    monkeypatch.setitem(sys.modules, "smplx", types.SimpleNamespace(SMPLH=FakeSMPLH))
    motion._body_model.cache_clear()
    model = tmp_path / "SMPLH_male.pkl"
    model.write_bytes(b"x")
    monkeypatch.setenv(SMPLH_MODEL_ENV, str(model))
    path = _amass(tmp_path, frames=8, fps=120.0)  # 120 Hz -> frames 0 and 4
    out, fps = load_motion(path)
    assert fps == 120.0 and out.shape == (2, 25, 3)
    assert calls["init"] == (
        str(model),
        {"create_transl": False, "ext": "pkl", "gender": "male", "use_pca": False, "batch_size": 1},
    )
    assert calls["shapes"] == [(2, 10), (2, 3), (2, 63), (2, 45), (2, 45)]
    poses = np.load(path)["poses"]
    np.testing.assert_allclose(calls["body0"].numpy(), poses[[0, 4], 3], rtol=1e-6)
    ntu = [0, 3, 12, 15, 16, 18, 20, 22, 17, 19, 21, 37, 1, 4, 7, 10, 2, 5, 8, 11, 9, 63, 64, 68, 69]
    assert list(SMPLH_TO_NTU25) == ntu
    np.testing.assert_allclose(out[1, :, 0], 10.0 + np.array(ntu) / 100, rtol=1e-6)


def _npz_with_header(path, shape, data: bytes, dtype="<f4"):
    """An ``.npz`` whose ``joints.npy`` header claims ``shape`` but holds only ``data`` (not deflated)."""
    import io
    import zipfile

    header = io.BytesIO()
    np.lib.format.write_array_header_1_0(header, {"descr": dtype, "fortran_order": False, "shape": shape})
    fps = io.BytesIO()
    np.save(fps, np.float64(30.0))
    with zipfile.ZipFile(path, "w") as z:
        z.writestr("joints.npy", header.getvalue() + data)  # the header includes the magic string
        z.writestr("fps.npy", fps.getvalue())
    return path


@pytest.mark.parametrize(
    ("arrays", "kind", "needle"),
    [  # issue 13: each crashed with a traceback naming no file, or was read into a wrong result
        ({"joints": np.empty((2, 25, 3), dtype=object), "fps": 30.0}, "bad_motion", "must hold real numbers"),
        ({"joints": np.full((2, 25, 3), "1.0"), "fps": 30.0}, "bad_motion", "must hold real numbers"),
        ({"joints": np.zeros((2, 25, 3), complex), "fps": 30.0}, "bad_motion", "must hold real numbers"),
        ({"joints": np.zeros((2, 25, 3)), "fps": "30"}, "bad_motion", "'fps' must hold real numbers"),
        ({"joints": np.zeros((2, 25, 3)), "fps": True}, "bad_motion", "'fps' must hold real numbers"),
        ({"joints": np.zeros((2, 25, 3)), "fps": [30.0, 60.0]}, "bad_motion", "one number"),
        ({"joints": np.zeros((4, 25, 3)), "fps": 0.5}, "bad_fps", "[1, 1000] Hz, got 0.5"),
        ({"joints": np.zeros((4, 25, 3)), "fps": 1e-7}, "bad_fps", "got 1e-07"),
        ({"joints": np.zeros((4, 25, 3)), "fps": 5000.0}, "bad_fps", "got 5000"),
        ({"joints": np.zeros((3601, 25, 3), np.float32), "fps": 1.0}, "too_long", "limit of 3600 s"),
        ({"joints": np.full((3, 25, 3), 7e4), "fps": 30.0}, "out_of_range", "within +-1000"),
        ({"joints": np.full((3, 25, 3), 1e39), "fps": 30.0}, "out_of_range", "1e+39"),
        ({"poses": np.zeros((3, 156), object), "mocap_framerate": 120.0}, "bad_motion", "real numbers"),
    ],
)
def test_hostile_motion_files(tmp_path, arrays, kind, needle):
    path = tmp_path / "bad.npz"
    np.savez(path, **arrays)
    with pytest.raises(MotionError) as err:
        load_motion(path)
    assert err.value.kind == kind and needle in str(err.value) and str(path) in str(err.value), str(err.value)


def test_fps_below_one_is_refused_not_frame_zero_repeated():
    # the old rule took int(0.5) = 0 as "a multiple of 30" and returned 60 T copies of frame 0
    with pytest.raises(ValueError, match=r"\[1, 1000\] Hz"):
        subsample_to_30fps_indices(10, 0.5)
    assert subsample_to_30fps_indices(2, 1.0).tolist() == [0] * 30 + [1] * 30  # 1 Hz: each frame 1 s


def test_archive_bombs_are_refused_before_they_are_read(tmp_path, monkeypatch):
    # a header claiming 10^12 frames: the old loader asked numpy for 300 TB (MemoryError, no file named)
    claim = _npz_with_header(tmp_path / "claim.npz", (10**12, 25, 3), b"\0" * 300)
    with pytest.raises(MotionError, match="more than the limit") as err:
        load_motion(claim)
    assert err.value.kind == "too_large" and str(claim) in str(err.value)
    short = _npz_with_header(tmp_path / "short.npz", (100, 25, 3), b"\0" * 300)  # 1 of 100 frames
    with pytest.raises(MotionError, match="truncated"):
        load_motion(short)
    # a deflated entry that inflates past the limit (limit lowered: the real one is 1 GiB)
    np.savez_compressed(tmp_path / "zip.npz", joints=np.zeros((1000, 25, 3)), fps=30.0)
    monkeypatch.setattr(motion, "MAX_MOTION_BYTES", 100_000)
    with pytest.raises(MotionError, match="more than the limit") as err:
        load_motion(tmp_path / "zip.npz")
    assert (tmp_path / "zip.npz").stat().st_size < 100_000 and err.value.kind == "too_large"


def test_damaged_and_odd_files_name_the_file(tmp_path):
    (tmp_path / "text.npz").write_bytes(b"hello")
    np.save(tmp_path / "plain.npy", np.zeros((2, 25, 3)))
    (tmp_path / "plain.npy").rename(tmp_path / "plain.npz")
    np.savez(tmp_path / "crc.npz", joints=ramp_joints(4), fps=30.0)
    raw = bytearray((tmp_path / "crc.npz").read_bytes())
    at = raw.index(b"\x93NUMPY") + 200  # inside the joints data: the CRC no longer matches
    raw[at] ^= 0xFF
    (tmp_path / "crc.npz").write_bytes(bytes(raw))
    for name, needle in [("text.npz", "not a readable .npz"), ("plain.npz", "not a readable .npz"),
                         ("crc.npz", "Bad CRC")]:  # fmt: skip
        with pytest.raises(MotionError, match=needle) as err:
            load_motion(tmp_path / name)
        assert str(tmp_path / name) in str(err.value)
    with pytest.raises(MotionError, match="not found|cannot be opened") as err:
        load_motion(tmp_path / "a\x00b.npz")
    assert err.value.kind == "missing_motion"


def test_large_but_sane_coordinates_load(tmp_path):
    np.savez(tmp_path / "m.npz", joints=np.full((2, 25, 3), 999.0), fps=30.0)
    assert load_motion(tmp_path / "m.npz")[0].max() == 999.0
