"""Hostile input (issue 13): malformed BABEL JSON, odd motion arrays and label strings thrown at the reader,
the motion loader, ``data check`` and the DataModule. Every case ends in a result that satisfies the
data contract or in the project's own error naming the culprit, never another exception."""

from __future__ import annotations

import json
import math
import tempfile
import warnings
from pathlib import Path

import numpy as np
import pytest
from data_fixtures import frame_label, ramp_joints, record, write_motion, write_split
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from sasi_zoo.data import BabelDataError, BabelDataModule, MotionError, ProblemLog, check_dataset, read_babel
from sasi_zoo.data.babel import MAX_DURATION_S, feat_p_problem
from sasi_zoo.data.motion import MAX_ABS_COORD, load_motion, subsample_to_30fps_indices

FUZZ = settings(max_examples=40, deadline=None, suppress_health_check=list(HealthCheck), database=None)

json_leaf = (
    st.none()
    | st.booleans()
    | st.integers(min_value=-(2**70), max_value=2**70)
    | st.floats(allow_nan=True, allow_infinity=True)
    | st.text(max_size=12)
)
json_value = st.recursive(
    json_leaf,
    lambda c: st.lists(c, max_size=3) | st.dictionaries(st.text(max_size=6), c, max_size=3),
    max_leaves=6,
)
label_text = st.one_of(
    st.sampled_from(["walk", "Walk ", "transition", "none", "", "  ", "sit\x00down", "ß" * 3, "a" * 300]),
    st.text(max_size=20),
)
TOP_FIELDS = ["babel_sid", "feat_p", "dur", "seq_ann", "frame_ann", "seq_anns", "frame_anns"]
LABEL_FIELDS = ["raw_label", "proc_label", "act_cat", "start_t", "end_t", "seg_id"]


@st.composite
def hostile_record(draw, sid: int = 7) -> tuple[str, dict]:
    """A valid record (with frame labels) with a few fields replaced by arbitrary JSON or odd label text."""
    frames = [frame_label("walk", 0.0, 1.0), frame_label("turn", 1.0, 2.0)]
    rec = record(sid, 2.0, "walk turn", frames)
    for _ in range(draw(st.integers(0, 2))):
        target = draw(st.sampled_from([rec["seq_ann"]["labels"][0], *rec["frame_ann"]["labels"]]))
        field = draw(st.sampled_from(LABEL_FIELDS))
        target[field] = draw(label_text if field.endswith("label") else json_value)
    for field in draw(st.lists(st.sampled_from(TOP_FIELDS), max_size=2)):
        rec[field] = draw(json_value)
    key = draw(st.sampled_from([str(sid), "0007", "²", "-7", str(2**63), "x"]))
    return key, rec


def _check_sequences(seqs) -> None:
    """The reader's contract for what it returns (a silent wrong answer would break one of these)."""
    for s in seqs:
        assert 0 <= s.sid < 2**63 and feat_p_problem(s.feat_p) is None
        assert 1 / 30 <= s.duration <= MAX_DURATION_S
        assert all(0.0 <= lab.start_t < lab.end_t <= s.duration for lab in s.frame_labels)
        assert list(s.frame_labels) == sorted(s.frame_labels, key=lambda lab: (lab.start_t, lab.end_t))


@FUZZ
@given(records=st.lists(hostile_record(), min_size=1, max_size=3), cut=st.none() | st.integers(0, 400))
def test_reader_on_hostile_json(records, cut):
    with tempfile.TemporaryDirectory() as tmp:
        text = "{" + ", ".join(f"{json.dumps(k)}: {json.dumps(r)}" for k, r in records) + "}"
        path = Path(tmp) / "train.json"
        path.write_text(text if cut is None else text[:cut])
        try:
            _check_sequences(read_babel(path))
        except BabelDataError as e:
            assert str(path) in str(e)
        log = ProblemLog(skip_bad=True)
        _check_sequences(read_babel(path, log=log))  # skip_bad never raises
        assert all(p.file == str(path) for p in log.problems)


@FUZZ
@given(data=st.binary(max_size=200))
def test_reader_on_arbitrary_bytes(data):
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "val.json"
        path.write_bytes(data)
        log = ProblemLog(skip_bad=True)
        _check_sequences(read_babel(path, log=log))


dtypes = st.sampled_from(["<f2", "<f4", ">f8", "<i8", "|u1", "|b1", "<c8", "<U3", "O"])
shapes = st.one_of(
    st.tuples(st.integers(0, 6), st.sampled_from([24, 25]), st.sampled_from([2, 3])),
    hnp.array_shapes(min_dims=0, max_dims=4, max_side=4),
)
odd_floats = st.sampled_from([0.0, -0.0, 1.0, 1e-7, 0.5, 29.97, 100.0, 7e4, 1e39, -1e300, math.nan, math.inf])


@st.composite
def motion_arrays(draw) -> dict:
    """Mostly the right layout (so that the values and dtypes are reached), sometimes any set of entries."""

    def array(shape):
        dtype = draw(dtypes)
        if dtype in ("O", "<U3"):
            return np.full(shape, "1.5", dtype=object if dtype == "O" else dtype)
        values = draw(hnp.arrays(np.float64, shape, elements=odd_floats | st.floats(-5, 5)))
        with np.errstate(all="ignore"):
            return values.astype(dtype)

    rate = st.one_of(odd_floats, st.sampled_from([30, 60, 120, 250]), st.just("30"), st.booleans())
    frames = st.integers(0, 6)
    layout = draw(st.sampled_from(["joints", "joints", "joints", "poses", "any"]))
    if layout == "joints":
        shape = draw(st.one_of(st.tuples(frames, st.just(25), st.just(3)), shapes))
        return {"joints": array(shape), "fps": draw(rate)}
    if layout == "poses":
        return {"poses": array((draw(frames), 156)), "mocap_framerate": draw(rate)}
    keys = draw(st.sets(st.sampled_from(["joints", "fps", "poses", "mocap_framerate", "trans"]), min_size=1))
    return {k: draw(rate) if k in ("fps", "mocap_framerate") else array(draw(shapes)) for k in keys}


@FUZZ
@given(arrays=motion_arrays())
def test_motion_loader_on_odd_arrays(arrays, monkeypatch):
    monkeypatch.delenv("SASI_ZOO_SMPLH_MODEL", raising=False)  # raw poses stop at the missing body model
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "m.npz"
        np.savez(path, **arrays)
        try:
            joints, fps = load_motion(path)
        except MotionError as e:
            assert str(path) in str(e) and e.kind
            return
        source = arrays["joints"]
        assert joints.dtype == np.float32 and joints.shape[1:] == (25, 3)
        assert len(joints) == len(subsample_to_30fps_indices(len(source), fps)) > 0
        assert np.isfinite(joints).all() and np.abs(joints).max(initial=0) <= MAX_ABS_COORD


@st.composite
def hostile_dataset(draw) -> dict:
    """Three clean training records and one clean test record, plus one hostile record and odd motion."""
    return {
        "hostile": draw(hostile_record(sid=9)),
        "split": draw(st.sampled_from(["train.json", "val.json", "test.json"])),
        "holistic": draw(label_text),
        "motion": draw(motion_arrays()),
        "motion_of": draw(st.sampled_from([1, 9])),
        "skip_bad": draw(st.booleans()),
    }


def _write(root: Path, case: dict) -> None:
    frames = [frame_label("walk", 0.0, 1.0), frame_label("turn", 1.0, 2.0)]
    train = {sid: record(sid, 2.0, "walk turn", frames) for sid in (1, 2, 3)}
    train[3]["seq_ann"]["labels"][0].update(raw_label=case["holistic"], proc_label=case["holistic"])
    splits = {"train.json": train, "val.json": {5: record(5, 2.0, "walk turn", frames)}, "test.json": {}}
    key, rec = case["hostile"]
    text = {name: {str(k): v for k, v in recs.items()} for name, recs in splits.items()}
    text[case["split"]][key] = rec
    for name, recs in text.items():
        write_split(root, name, json.dumps(recs))
    for sid in (1, 2, 3, 5, 9):
        write_motion(root / "motion", f"SYN/SYN/{sid}_poses.npz", ramp_joints(60, seed=sid))
    feat = rec.get("feat_p") if case["motion_of"] == 9 else "SYN/SYN/1_poses.npz"
    if isinstance(feat, str) and feat and feat_p_problem(feat) is None:  # odd motion where feat_p points
        target = root / "motion" / feat
        target.parent.mkdir(parents=True, exist_ok=True)
        with open(target, "wb") as f:  # np.savez(path) would append ".npz" to the name
            np.savez(f, **case["motion"])


@settings(max_examples=25, deadline=None, suppress_health_check=list(HealthCheck), database=None)
@given(case=hostile_dataset())
def test_datamodule_and_check_on_hostile_datasets(case):
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        try:
            _write(root, case)
        except (OSError, ValueError):  # a feat_p the file system itself refuses (too long, ...)
            return
        kw = {"merge_threshold": None, "num_frames": 8, "cache_dir": str(root / "cache"), "random_rot": False}
        dm = BabelDataModule(root=str(root), skip_bad=case["skip_bad"], **kw)
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                prepared = dm.prepared
        except BabelDataError as e:
            assert str(root) in str(e)
        else:
            a = prepared.arrays
            assert np.isfinite(a["joints"]).all() and a["joints"].dtype == np.float16
            assert ((a["y"] >= 0) & (a["y"] < dm.num_classes)).all() and dm.num_classes >= 1
            assert set(a["sid"].tolist()) <= {1, 2, 3, 5, 9} and len(set(a["sid"].tolist())) == len(a["sid"])
            assert (a["sub_ids"] < dm.num_sub_actions).all() and (
                a["frame_labels"] < dm.num_sub_actions
            ).all()
            if not case["skip_bad"]:
                assert not prepared.problems
            batch = next(iter(dm.test_dataloader()[0]))
            assert batch["x"].isfinite().all()
        report = check_dataset(root, merge_threshold=None, cache_dir=root / "cache")
        assert isinstance(report.format(), str)
        if report.ok:
            assert sum(report.summary["samples"].values()) > 0
        else:
            assert all(isinstance(p, str) and p for p in report.problems)


@pytest.mark.parametrize("fps", [0.5, 1e-7, -30.0, math.nan, math.inf, 1e9])
def test_subsample_refuses_absurd_rates(fps):
    with pytest.raises(ValueError, match="frame rate must be in"):
        subsample_to_30fps_indices(100, fps)


# -- from_pretrained and the streaming recognizer (the hub and inference engineers' code) -------------------

PRE = {
    "layout": "ntu25",
    "fps": 30,
    "num_frames": 8,
    "use_timestamp": False,
    "centering": {"joint": 1, "frame": "first"},
    "or_policy": "pad",
    "label_cleansing": {},
    "dataset": {"name": "fuzz", "fingerprint": None, "num_sequences": 1},
}


@pytest.fixture(scope="module")
def artifact(tmp_path_factory) -> Path:
    import sasi_zoo
    from sasi_zoo.models.registry import create_model, tiny_config

    net = create_model("ctrgcn", num_classes=3, in_channels=3, **tiny_config("ctrgcn"))
    folder = tmp_path_factory.mktemp("fuzz_artifact") / "m"
    maps = {"actions": ["a", "b", "c"], "sub_actions": ["none"]}
    return sasi_zoo.save_pretrained(net, folder, preprocessing=PRE, label_maps=maps)


def _corrupt(folder: Path, data, what: str) -> None:
    cfg_path, weights = folder / "config.json", folder / "model.safetensors"
    if what == "config_bytes":
        raw = cfg_path.read_bytes()
        cfg_path.write_bytes(raw[: data.draw(st.integers(0, len(raw)))] + data.draw(st.binary(max_size=8)))
    elif what == "model_args":
        cfg = json.loads(cfg_path.read_text())
        field = data.draw(st.sampled_from(["architecture", *sorted(cfg["model_args"])]))
        (cfg if field == "architecture" else cfg["model_args"])[field] = data.draw(json_value)
        cfg_path.write_text(json.dumps(cfg))
    else:
        raw = bytearray(weights.read_bytes())
        at = data.draw(st.integers(0, len(raw) - 1))
        raw = raw[:at] if data.draw(st.booleans()) else raw[:at] + bytes([raw[at] ^ 0xFF]) + raw[at + 1 :]
        weights.write_bytes(bytes(raw))


@settings(max_examples=12, deadline=None, suppress_health_check=list(HealthCheck), database=None)
@given(data=st.data())
def test_from_pretrained_on_corrupted_folders(artifact, data):
    import shutil

    import sasi_zoo

    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp) / "m"
        shutil.copytree(artifact, folder)
        _corrupt(folder, data, data.draw(st.sampled_from(["config_bytes", "model_args", "weights"])))
        try:
            model = sasi_zoo.from_pretrained(str(folder))
        except (ValueError, FileNotFoundError, KeyError, RuntimeError) as e:
            assert str(folder) in str(e), f"{type(e).__name__}: {e}"
            return
        import torch

        assert model(torch.zeros(1, 3, 8, 25, 1)).shape[-1] >= 1  # flipped weight bytes are other numbers


frame_shapes = st.sampled_from([(1, 25, 3), (25, 3), (0, 25, 3), (2, 24, 3), (3,), (2, 25, 3, 1)])
frame_values = st.sampled_from([0.0, 1.0, -3.0, 999.0, 7e4, 1e39, math.nan, math.inf])


@settings(max_examples=30, deadline=None, suppress_health_check=list(HealthCheck), database=None)
@given(
    pushes=st.lists(st.tuples(frame_shapes, frame_values, st.sampled_from(["<f4", ">f8", "<i8"])), max_size=4)
)
def test_early_recognizer_on_odd_frames(artifact, pushes):
    # 7e4 after a first frame at 0 became inf in the float16 stream buffer and NaN probabilities
    from sasi_zoo.inference.early import EarlyRecognizer

    stream = EarlyRecognizer.from_pretrained(str(artifact))
    stream.push(np.zeros((1, 25, 3)))  # a first, valid frame sets the centring origin
    for shape, value, dtype in pushes:
        with np.errstate(all="ignore"):
            frames = np.full(shape, value).astype(dtype)
        try:
            out = stream.push(frames)
        except ValueError as e:
            assert "pushed frames" in str(e), str(e)
            continue
        if out is not None:
            assert np.isfinite(out["probs"]).all() and abs(out["probs"].sum() - 1) < 1e-4
