"""``EarlyRecognizer`` (streaming early recognition) and ``python -m sasi_zoo stream``."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from data_fixtures import ramp_joints, write_motion
from test_inference import make_dm, tiny_ctrgcn, tiny_sasi

import sasi_zoo
from sasi_zoo.inference.early import EarlyRecognizer, benchmark_stream, online_input
from sasi_zoo.inference.preprocess import Preprocessing
from sasi_zoo.inference.recognizer import Recognizer


@pytest.fixture(scope="module")
def dm(tiny_babel_root, tmp_path_factory):
    return make_dm(tiny_babel_root, tmp_path_factory.mktemp("stream_cache"))


def motion(n: int, seed: int = 3) -> np.ndarray:
    return ramp_joints(n, seed=seed) * 0.01


@pytest.mark.parametrize("policy", ["pad", "resample"])
def test_end_of_stream_equals_the_offline_prediction(tiny_babel_root, tmp_path, policy):
    dm = make_dm(tiny_babel_root, tmp_path, or_policy=policy)
    rec = Recognizer(tiny_ctrgcn(dm))
    joints, fps = motion(250), 100.0  # 2.5 s at 100 Hz, pushed in uneven chunks
    early = EarlyRecognizer(rec, fps=fps, rate=5.0, top_k=3)
    for chunk in np.array_split(joints, 17):
        early.push(chunk)
    online = early.update()
    offline = rec.predict(joints, fps, ratio=1.0, top_k=3)
    assert online["top_k"] == offline["top_k"] and online["frames"] == 75


def test_pad_ratio_half_equals_the_offline_cut_at_half(dm):
    rec = Recognizer(tiny_ctrgcn(dm))
    joints = motion(60)  # 30 fps, 60 frames: the first 30 are half of the sequence
    early = EarlyRecognizer(rec, fps=30.0, rate=1.0, ratio=0.5)
    early.push(joints[:30])
    x, valid, source = online_input(early._centred[:30], rec.pre, 0.5)
    assert valid == int(np.ceil(0.5 * rec.pre.num_frames)) and source.max() <= 29
    assert early.prediction()["top_k"] == rec.predict(joints, 30.0, ratio=0.5)["top_k"]


def test_only_the_past_is_used_and_the_rate_is_honoured(dm):
    rec = Recognizer(tiny_ctrgcn(dm))
    a, b = motion(90, seed=1), motion(90, seed=2)
    b[:45] = a[:45]  # same past, different future
    timelines = []
    for joints in (a, b):
        early = EarlyRecognizer(rec, fps=30.0, rate=10.0)
        for frame in joints:
            early.push(frame)
        timelines.append(early.timeline)
    assert len(timelines[0]) == 30 and [r["frames"] for r in timelines[0][:3]] == [3, 6, 9]
    for ra, rb in zip(timelines[0][:15], timelines[1][:15]):  # updates up to frame 45
        np.testing.assert_array_equal(ra["probs"], rb["probs"])
    assert not np.array_equal(timelines[0][-1]["probs"], timelines[1][-1]["probs"])


def test_sasi_stream_reports_sub_actions_and_segments(dm):
    early = EarlyRecognizer(Recognizer(tiny_sasi(dm)), fps=60.0, rate=2.0)
    assert early.recognizer.model.sasi.labels._table is not None  # text table built once, up front
    for chunk in np.array_split(motion(120), 4):
        early.push(chunk)
    last = early.prediction()
    assert last["time_s"] == pytest.approx(2.0) and len(early.timeline) == 4
    vocab = set(dm.label_maps["sub_actions"])
    assert set(last["sub_actions"]) <= vocab
    for s in last["segments"]:
        assert s["sub_action"] in vocab and 0 <= s["start_s"] < s["end_s"] <= last["time_s"] + 1e-9


def test_benchmark_stream_counts_updates(dm):
    early = EarlyRecognizer(Recognizer(tiny_ctrgcn(dm)), fps=30.0, rate=15.0)
    stats = benchmark_stream(early, seconds=1.0)
    assert stats["updates"] == 15 and stats["stream_s"] == pytest.approx(1.0)
    assert stats["updates_per_s"] > 0 and stats["realtime_factor"] > 0


def test_stream_cli_prints_the_timeline_and_plots(dm, tmp_path, monkeypatch, capsys):
    from sasi_zoo.cli import stream

    net = tiny_sasi(dm)
    monkeypatch.setattr(sasi_zoo, "from_pretrained", lambda source, **kw: net)
    path = write_motion(tmp_path, "rec.npz", motion(100), fps=50.0)
    plot = tmp_path / "timeline.png"
    assert stream.main(["--checkpoint", "x", "--input", str(path), "--rate", "5", "--plot", str(plot)]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert len(lines) == 10 and lines[-1].strip().startswith("2.00 s") and "sub-actions:" in lines[-1]
    assert plot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_device_is_taken_from_the_module(dm):
    rec = Recognizer(tiny_ctrgcn(dm), device="cpu")
    assert rec.device == torch.device("cpu")
    assert Preprocessing.from_dict(dm.preprocessing).num_frames == rec.pre.num_frames
