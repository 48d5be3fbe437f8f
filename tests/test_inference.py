"""Preprocessing of raw recordings and ``Recognizer`` against the DataModule on the tiny BABEL fixture."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from sasi_zoo.data import BabelDataModule
from sasi_zoo.inference.inputs import find_inputs
from sasi_zoo.inference.preprocess import Preprocessing, center, check_joints, model_input, to_30fps
from sasi_zoo.inference.recognizer import Recognizer
from sasi_zoo.models.registry import create_model, tiny_config
from sasi_zoo.models.sasi_pipeline import SASIPipeline

T = 16


def make_dm(root, cache, **kw) -> BabelDataModule:
    kw = {"num_frames": T, "merge_threshold": None, "random_rot": False, "cache_dir": str(cache), **kw}
    return BabelDataModule(root=str(root), **kw)


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    return tmp_path_factory.mktemp("inference_cache")


def raw_recording(path) -> tuple[np.ndarray, float]:
    with np.load(path) as z:
        return z["joints"], float(z["fps"])


@pytest.mark.parametrize("policy", ["pad", "resample"])
def test_raw_recording_gives_exactly_the_datamodule_tensor(tiny_babel_root, cache, policy):
    dm = make_dm(tiny_babel_root, cache, or_policy=policy)
    pre = Preprocessing.from_dict(dm.preprocessing)
    sources = {s.sid: s for s in find_inputs(tiny_babel_root / "babel_v1.0_release" / "val.json")}
    fps_seen = set()
    for ratio in (0.3, 0.75, 1.0):
        ds = dm.dataset("test", ratio)
        assert len(ds) == 6
        for item in ds:
            joints, fps = raw_recording(sources[int(item["sid"])].path)
            fps_seen.add(fps)
            x, valid, source = model_input(center(to_30fps(joints, fps), pre), pre, ratio)
            assert torch.equal(x, item["x"]) and valid == int(item["valid_len"])
            assert len(source) == valid and np.all(np.diff(source) >= 0)
    assert len(fps_seen) >= 3  # 30, 60, 100/120 Hz recordings all go through the same resampling


def test_bad_recordings_get_one_line_errors(cache, tiny_babel_root):
    with pytest.raises(ValueError, match=r"\(T, 25, 3\)"):
        check_joints(np.zeros((4, 24, 3)), "mine.npz")
    with pytest.raises(ValueError, match="NaN"):
        check_joints(np.full((4, 25, 3), np.nan), "mine.npz")
    with pytest.raises(ValueError, match="frame rate"):
        to_30fps(np.zeros((4, 25, 3)), 0.0)
    with pytest.raises(ValueError, match="no preprocessing"):
        Preprocessing.from_dict(None, "raw ctrgcn")
    with pytest.raises(ValueError, match="layout"):
        Preprocessing.from_dict({"layout": "smpl24", "num_frames": 8, "use_timestamp": True})
    with pytest.raises(FileNotFoundError, match="not found"):
        find_inputs(tiny_babel_root / "nope.npz")


def tiny_ctrgcn(dm: BabelDataModule) -> torch.nn.Module:
    torch.manual_seed(0)
    net = create_model(
        "ctrgcn", **{**tiny_config("ctrgcn"), "num_classes": dm.num_classes, "in_channels": dm.in_channels}
    )
    net.label_maps, net.preprocessing = dm.label_maps, dm.preprocessing
    return net.eval()


def tiny_sasi(dm: BabelDataModule) -> SASIPipeline:
    torch.manual_seed(0)
    cfg = {**tiny_config("sasi_ctrgcn"), "num_classes": dm.num_classes, "in_channels": dm.in_channels}
    sasi = create_model("sasi_ctrgcn", **{**cfg, "label_maps": dm.label_maps})
    seg_cfg = {**tiny_config("fact"), "num_sub_actions": dm.num_sub_actions}
    segmenter = create_model("fact", **{**seg_cfg, "max_sub_actions": dm.max_sub_actions})
    pipe = SASIPipeline(sasi, segmenter).eval()
    pipe.label_maps, pipe.preprocessing = dm.label_maps, dm.preprocessing
    return pipe


def test_recognizer_predicts_the_datamodule_logits_with_names(tiny_babel_root, cache):
    dm = make_dm(tiny_babel_root, cache)
    net = tiny_ctrgcn(dm)
    rec = Recognizer(net)
    item = dm.dataset("test", 0.5)[0]
    source = next(s for s in find_inputs(tiny_babel_root / "babel_v1.0_release" / "val.json")
                  if s.sid == int(item["sid"]))  # fmt: skip
    joints, fps = raw_recording(source.path)
    out = rec.predict(joints, fps, ratio=0.5, top_k=2)
    with torch.no_grad():
        probs = net(item["x"][None])[0].softmax(-1)
    best = int(probs.argmax())
    assert out["label"] == dm.label_maps["actions"][best] and out["prob"] == pytest.approx(float(probs[best]))
    assert len(out["top_k"]) == 2 and out["top_k"][0][0] == out["label"]
    assert "sub_actions" not in out
    both = rec.predict(joints, fps, ratio=[0.5, 1.0])
    assert [b["ratio"] for b in both] == [0.5, 1.0] and both[0]["label"] == out["label"]


def test_recognizer_sasi_returns_the_segmenters_sub_action_texts(tiny_babel_root, cache):
    dm = make_dm(tiny_babel_root, cache)
    pipe = tiny_sasi(dm)
    rec = Recognizer(pipe)
    item = dm.dataset("test", 1.0)[1]
    x, valid = item["x"][None], item["valid_len"][None]
    details = pipe.forward_with_details(x, valid)
    out = rec.describe(rec.run(x, valid), 0, top_k=3)
    ids = details["sub_labels"][0][details["sub_mask"][0]].tolist()
    assert out["sub_actions"] == [dm.label_maps["sub_actions"][i] for i in ids if i != 0]
    probs = details["logits"][0].softmax(-1)
    assert out["prob"] == pytest.approx(float(probs.max()))


@pytest.mark.parametrize("kind", ["ctrgcn", "sasi"])
def test_recognizer_from_a_saved_artifact_folder(tiny_babel_root, cache, tmp_path, kind):
    import sasi_zoo

    dm = make_dm(tiny_babel_root, cache)
    net = tiny_ctrgcn(dm) if kind == "ctrgcn" else tiny_sasi(dm)
    folder = sasi_zoo.save_pretrained(
        net, tmp_path / kind, label_maps=dm.label_maps, preprocessing=dm.preprocessing
    )
    rec = sasi_zoo.Recognizer.from_pretrained(str(folder))
    assert rec.pre == Preprocessing.from_dict(dm.preprocessing) and rec.label_maps == dm.label_maps
    item = dm.dataset("test", 0.75)[2]
    x, valid = item["x"][None], item["valid_len"][None]
    with torch.no_grad():
        ref = net(x) if kind == "ctrgcn" else net(x, valid)
    torch.testing.assert_close(rec.run(x, valid)["logits"], ref, rtol=0, atol=1e-6)
