"""Compact artifacts: inference-only folders (the text table instead of the text tower) that load without
building any text encoder and give the full artifact's logits exactly; float16 storage (stated tolerance,
identical top-1); shipped folder tags under sasi_zoo/weights."""

from __future__ import annotations

import json
from contextlib import contextmanager
from pathlib import Path

import pytest
import torch
from hub_fixtures import sasi_inputs, sasi_run, task_logits
from safetensors.torch import load_file

import sasi_zoo
from sasi_zoo.__main__ import main
from sasi_zoo.hub import pretrained_cfgs
from sasi_zoo.hub.export import export_run
from sasi_zoo.hub.pretrained_cfgs import PretrainedCfg, register_pretrained, unregister_pretrained
from sasi_zoo.models import tiny_config
from sasi_zoo.models.sasi_pipeline import SASIPipeline

REPO = Path(__file__).resolve().parent.parent
FP16_ATOL = 5e-3  # float16 storage: |logit difference| bound on these tiny models (measured: 6e-4)


def _refuse(*args, **kwargs):
    raise AssertionError("a text encoder was built while loading an inference-only artifact")


@contextmanager
def no_text_tower(monkeypatch):
    """Building any text encoder (CLIP or Sentence-BERT) inside this block fails the test."""
    with monkeypatch.context() as patch:
        for module in ("sasi_zoo.models.sasi", "sasi_zoo.models.gap"):
            patch.setattr(f"{module}.text_encoder_from_args", _refuse)
        yield


def _tiny(name: str, **kwargs):
    torch.manual_seed(0)
    return sasi_zoo.create_model(name, **{**tiny_config(name), **kwargs}).eval()


def _logits(net, inputs):
    with torch.no_grad():
        return net(*inputs)


@pytest.mark.parametrize("features", ["pooled", "tokens"])
def test_inference_only_sasi_loads_without_a_text_tower_and_gives_the_same_logits(
    tmp_path, features, monkeypatch
):
    net = _tiny("sasi_ctrgcn", text_features=features, num_frames=16)
    inputs = net.example_inputs(batch_size=3, num_frames=16)
    sasi_zoo.save_pretrained(net, tmp_path / "full")
    sasi_zoo.save_pretrained(net, tmp_path / "inference", inference=True)
    config = json.loads((tmp_path / "inference" / "config.json").read_text())
    assert config["inference_only"] is True and config["storage_dtype"] == "float32"
    assert config["model_args"]["text_table"] == {"dim": 16, "context_length": 77}
    tower = sum(p.numel() for p in net.labels.parameters())
    assert config["num_parameters"] == sum(p.numel() for p in net.parameters()) - tower
    stored = load_file(str(tmp_path / "inference" / "model.safetensors"))
    assert not [k for k in stored if k.startswith("labels.")]
    full = sasi_zoo.from_pretrained(tmp_path / "full")

    with no_text_tower(monkeypatch):
        light = sasi_zoo.from_pretrained(tmp_path / "inference")
    assert light.labels.encoder is None and not list(light.labels.parameters())
    torch.testing.assert_close(_logits(light, inputs), _logits(full, inputs), rtol=0, atol=0)
    torch.testing.assert_close(_logits(light, inputs), _logits(net, inputs), rtol=0, atol=0)
    size = (tmp_path / "inference" / "model.safetensors").stat().st_size
    assert size < (tmp_path / "full" / "model.safetensors").stat().st_size - 4 * tower

    again = tmp_path / "again"  # a loaded inference-only model saves as one
    light.save_pretrained(again)
    assert json.loads((again / "config.json").read_text())["inference_only"] is True
    torch.testing.assert_close(_logits(sasi_zoo.from_pretrained(again), inputs), _logits(net, inputs))


def test_training_an_inference_only_model_fails_in_words(tmp_path):
    net = _tiny("sasi_ctrgcn")
    sasi_zoo.save_pretrained(net, tmp_path, inference=True)
    light = sasi_zoo.from_pretrained(tmp_path).train()
    x, sub_labels, sub_mask = net.example_inputs(batch_size=2, num_frames=16)
    with pytest.raises(RuntimeError, match="no text tower .* cannot be trained"):
        light.forward_train(x, torch.tensor([0, 1]), sub_labels, sub_mask)
    bare = sasi_zoo.create_model("sasi_ctrgcn", **light.pretrained_config["model_args"]).eval()
    with pytest.raises(RuntimeError, match="no table installed"):
        bare(x, sub_labels, sub_mask)


def test_inference_only_model_refuses_other_labels(tmp_path):
    net = _tiny("sasi_ctrgcn")
    sasi_zoo.save_pretrained(net, tmp_path, inference=True)
    maps = net.model_args["label_maps"]
    other = {**maps, "actions": [f"{a} slowly" for a in maps["actions"]]}
    with pytest.raises(ValueError, match="other label texts"):
        sasi_zoo.from_pretrained(tmp_path, label_maps=other)
    (tmp_path / "text_table.safetensors").unlink()
    with pytest.raises(FileNotFoundError, match="text_table.safetensors not found"):
        sasi_zoo.from_pretrained(tmp_path)


def test_inference_only_gap_drops_its_training_only_text_branch(tmp_path, monkeypatch):
    net = _tiny("gap_ctrgcn")
    (x,) = net.example_inputs(batch_size=2, num_frames=16)
    sasi_zoo.save_pretrained(net, tmp_path, inference=True)
    assert not [k for k in load_file(str(tmp_path / "model.safetensors")) if k.startswith("text.")]
    with no_text_tower(monkeypatch):
        light = sasi_zoo.from_pretrained(tmp_path)
    torch.testing.assert_close(_logits(light, (x,)), _logits(net, (x,)), rtol=0, atol=0)
    with pytest.raises(RuntimeError, match="cannot be trained"):
        light.train().forward_train(x, torch.tensor([0, 1]))


def test_float16_storage_reproduces_logits_and_top1(tmp_path):
    run, task = sasi_run(tmp_path, 24)
    x, valid_len = sasi_inputs(task)
    expected = task_logits(task, x, valid_len)
    full32 = export_run(run, tmp_path / "f32")
    half = export_run(run, tmp_path / "f16", inference=True, dtype="float16")
    config = json.loads((half / "config.json").read_text())
    assert config["storage_dtype"] == "float16" and config["inference_only"] is True
    assert json.loads((half / "segmenter" / "config.json").read_text())["storage_dtype"] == "float16"
    for name in ("model.safetensors", "text_table.safetensors", "segmenter/model.safetensors"):
        floats = [v for v in load_file(str(half / name)).values() if v.is_floating_point()]
        assert floats and all(v.dtype == torch.float16 for v in floats), name
    model = sasi_zoo.from_pretrained(half)
    assert isinstance(model, SASIPipeline)
    assert all(p.dtype == torch.float32 for p in model.parameters())
    assert model.sasi.labels.table().dtype == torch.float32
    with torch.no_grad():
        logits = model(x, valid_len)
    assert 0 < float((logits - expected).abs().max()) <= FP16_ATOL
    assert torch.equal(logits.argmax(dim=1), expected.argmax(dim=1))
    size = lambda f: sum(p.stat().st_size for p in f.rglob("*.safetensors"))  # noqa: E731
    assert size(half) < size(full32) / 10  # the tiny CLIP tower (3 MB) is most of the full folder


def test_push_cli_writes_an_inference_float16_folder(tmp_path):
    run, task = sasi_run(tmp_path)
    x, valid_len = sasi_inputs(task)
    local = tmp_path / "local"
    argv = ["push", str(run), "--repo-id", "zoo/x", "--local-dir", str(local), "--no-upload"]
    assert main([*argv, "--inference", "--dtype", "float16"]) == 0
    config = json.loads((local / "config.json").read_text())
    assert config["inference_only"] and config["storage_dtype"] == "float16"
    card = (local / "README.md").read_text()
    assert "inference only" in card and "stored in float16" in card
    with torch.no_grad():
        logits = sasi_zoo.from_pretrained(local)(x, valid_len)
    torch.testing.assert_close(logits, task_logits(task, x, valid_len), rtol=0, atol=FP16_ATOL)


def test_float16_refuses_values_it_cannot_hold(tmp_path):
    net = _tiny("ctrgcn")
    with torch.no_grad():
        net.fc.bias[0] = 1e5
    with pytest.raises(ValueError, match="fc.bias has values beyond the float16 range"):
        sasi_zoo.save_pretrained(net, tmp_path, dtype="float16")
    with pytest.raises(ValueError, match="storage dtype must be one of"):
        sasi_zoo.save_pretrained(net, tmp_path, dtype="bfloat16")


def test_a_folder_tag_under_the_package_weights_resolves(tmp_path, monkeypatch):
    """``folder:NAME`` resolves under sasi_zoo/weights (a temporary copy here, nothing committed)."""
    assert pretrained_cfgs.WEIGHTS_DIR == Path(sasi_zoo.__file__).parent / "weights"
    monkeypatch.setattr(pretrained_cfgs, "WEIGHTS_DIR", tmp_path / "weights")
    net = _tiny("sasi_ctrgcn")
    sasi_zoo.save_pretrained(net, tmp_path / "weights" / "sasi_ctrgcn.tiny", inference=True, dtype="float16")
    cfg = PretrainedCfg("sasi_ctrgcn", "test_shipped", "folder:sasi_ctrgcn.tiny", "recipes/x.yaml", "tiny")
    register_pretrained(cfg)
    try:
        model = sasi_zoo.create_model("sasi_ctrgcn.test_shipped")
    finally:
        unregister_pretrained(cfg.id)
    inputs = net.example_inputs(batch_size=2, num_frames=16)
    torch.testing.assert_close(_logits(model, inputs), _logits(net, inputs), rtol=0, atol=FP16_ATOL)


def test_wheels_carry_the_shipped_weight_folders():
    tomllib = pytest.importorskip("tomllib")
    package_data = tomllib.loads((REPO / "pyproject.toml").read_text())["tool"]["setuptools"]["package-data"]
    assert "weights/**/*" in package_data["sasi_zoo"]
