"""``python -m sasi_zoo predict --checkpoint ...`` on one's own files, and the recipe ``predict`` writer."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import torch
from data_fixtures import ramp_joints, write_motion
from test_inference import make_dm, tiny_ctrgcn, tiny_sasi

import sasi_zoo
from sasi_zoo.__main__ import is_file_prediction, main

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def dm(tiny_babel_root, tmp_path_factory):
    return make_dm(tiny_babel_root, tmp_path_factory.mktemp("predict_cache"))


def read_jsonl(path: Path) -> list[dict]:
    return [json.loads(line) for line in path.read_text().splitlines()]


def test_babel_json_input_gives_the_datamodule_logits(dm, tiny_babel_root, tmp_path, monkeypatch):
    net = tiny_ctrgcn(dm)
    monkeypatch.setattr(sasi_zoo, "from_pretrained", lambda source, **kw: net)
    out = tmp_path / "preds.jsonl"
    val = tiny_babel_root / "babel_v1.0_release" / "val.json"
    args = ["predict", "--checkpoint", "tiny", "--input", str(val), "--ratios", "0.25", "1.0"]
    assert main([*args, "--out", str(out), "--top-k", "2"]) == 0
    records = read_jsonl(out)
    assert len(records) == 12 and [r["ratio"] for r in records[:2]] == [0.25, 1.0]
    by_key = {(r["sid"], r["ratio"]): r for r in records}
    actions = dm.label_maps["actions"]
    for ratio in (0.25, 1.0):
        for item in dm.dataset("test", ratio):
            r = by_key[(int(item["sid"]), ratio)]
            with torch.no_grad():
                probs = net(item["x"][None])[0].softmax(-1)
            assert r["pred"] == actions[int(probs.argmax())]
            assert r["prob"] == pytest.approx(float(probs.max()))
            assert len(r["top_k"]) == 2 and r["label"] in actions and r["input"].endswith(".npz")


def test_folder_and_file_inputs_with_sasi_sub_actions(dm, tmp_path, monkeypatch):
    net = tiny_sasi(dm)
    monkeypatch.setattr(sasi_zoo, "from_pretrained", lambda source, **kw: net)
    for i, fps in enumerate((30.0, 120.0)):
        write_motion(tmp_path / "mine", f"take{i}.npz", ramp_joints(60 + 40 * i, seed=i) * 0.01, fps)
    out = tmp_path / "preds.jsonl"
    assert main(["predict", "--checkpoint", "x", "--input", str(tmp_path / "mine"), "--out", str(out)]) == 0
    records = read_jsonl(out)
    assert len(records) == 8 and {r["ratio"] for r in records} == {0.25, 0.5, 0.75, 1.0}
    assert all(set(r["sub_actions"]) <= set(dm.label_maps["sub_actions"]) for r in records)
    assert "sid" not in records[0] and records[0]["input"].endswith("take0.npz")
    one = tmp_path / "one.jsonl"
    main(["predict", "--checkpoint", "x", "--input", records[0]["input"], "--ratios", "1", "--out", str(one)])
    alone, batched = read_jsonl(one)[0]["top_k"], records[3]["top_k"]  # batch of 1 vs. of 4 ratios
    assert [n for n, _ in alone] == [n for n, _ in batched]
    assert [p for _, p in alone] == pytest.approx([p for _, p in batched], abs=1e-5)


def test_routing_and_errors(tmp_path, capsys):
    assert is_file_prediction(["predict", "--checkpoint", "a", "--input", "b"])
    assert not is_file_prediction(["predict", "recipes/quickstart.yaml", "--ckpt_path", "c.ckpt"])
    assert not is_file_prediction(["predict", "--config", "r.yaml", "--checkpoint.monitor", "val/top1"])
    with pytest.raises(SystemExit):
        main(["predict", "--checkpoint", "a", "--input", "b", "--out", "c", "--ratios", "1.5"])
    assert "--ratios must lie in (0, 1]" in capsys.readouterr().err
    assert main(["predict", "--checkpoint", "a", "--input", str(tmp_path / "missing.npz"), "--out", "c"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: ") and "missing.npz: file not found" in err and len(err.splitlines()) == 1


def test_recipe_predict_writes_its_predictions(tiny_babel_root, tmp_path):
    root = tmp_path / "runs"
    args = [
        "predict", str(REPO / "recipes" / "quickstart.yaml"),
        "--data.root", str(tiny_babel_root), "--data.cache_dir", str(tmp_path / "cache"),
        "--data.merge_threshold", "null", "--data.num_frames", "16", "--data.batch_size", "4",
        "--trainer.default_root_dir", str(root), "--trainer.enable_progress_bar", "false",
        "--trainer.accelerator", "cpu",
        "--model.init_args.model_args", '{"base_channels": 8, "stage_blocks": [1, 1, 1]}',
    ]  # fmt: skip
    assert main(args) == 0
    (path,) = root.rglob("predictions.jsonl")
    records = read_jsonl(path)
    assert len(records) == 24  # 6 test sequences x 4 observation ratios
    assert {r["dataloader"] for r in records} == {0, 1, 2, 3} and {r["ratio"] for r in records} == {
        0.25, 0.5, 0.75, 1.0
    }  # fmt: skip
    assert all(len(r["logits"]) == 3 and isinstance(r["pred_label"], str) for r in records)
