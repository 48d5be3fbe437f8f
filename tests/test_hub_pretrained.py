"""timm-style pretrained configs: name.tag ids, create_model(pretrained=...), list_models(pretrained=True),
and checkpoints.md generated from the configs (this test fails when the file is stale)."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch

import sasi_zoo
from sasi_zoo.hub.checkpoints_doc import render_checkpoints_md
from sasi_zoo.hub.pretrained_cfgs import PretrainedCfg, register_pretrained, unregister_pretrained
from sasi_zoo.models import tiny_config

REPO = Path(__file__).resolve().parent.parent


@pytest.fixture()
def folder_tag(tmp_path):
    torch.manual_seed(0)
    net = sasi_zoo.create_model("agcn2s", **tiny_config("agcn2s")).eval()
    sasi_zoo.save_pretrained(net, tmp_path / "agcn2s.test_tiny")
    cfg = PretrainedCfg(
        model="agcn2s",
        tag="test_tiny",
        source=f"folder:{tmp_path / 'agcn2s.test_tiny'}",
        recipe="recipes/quickstart.yaml",
        data="tiny test data",
        results={"or25": 10.0, "or50": 20.0, "or75": 30.0, "or100": 40.0},
        num_parameters=sum(p.numel() for p in net.parameters()),
        default=True,
    )
    register_pretrained(cfg)
    yield net, cfg
    unregister_pretrained(cfg.id)


def _same(a, b):
    (x,) = a.example_inputs(batch_size=2, num_frames=16)
    with torch.no_grad():
        torch.testing.assert_close(a(x), b(x), rtol=0, atol=0)


def test_every_way_of_naming_a_tag_loads_it(folder_tag):
    net, cfg = folder_tag
    assert "agcn2s.test_tiny" in sasi_zoo.list_models(pretrained=True)
    assert sasi_zoo.list_models("agcn*", pretrained=True) == ["agcn2s.test_tiny"]
    for model in (
        sasi_zoo.create_model("agcn2s", pretrained=True),
        sasi_zoo.create_model("agcn2s", pretrained="test_tiny"),
        sasi_zoo.create_model("agcn2s.test_tiny"),
        sasi_zoo.from_pretrained("agcn2s.test_tiny"),
    ):
        _same(net, model)
        assert model.pretrained_cfg is cfg and not model.training
    tuned = sasi_zoo.create_model("agcn2s", pretrained=True, num_classes=7)
    assert tuned.fc.out_features == 7


def test_missing_tags_are_clear_errors(folder_tag):
    with pytest.raises(KeyError, match="no pretrained weights agcn2s.nope; available: agcn2s.test_tiny"):
        sasi_zoo.create_model("agcn2s", pretrained="nope")
    with pytest.raises(KeyError, match="no pretrained weights for 'stgcn'"):
        sasi_zoo.create_model("stgcn", pretrained=True)
    with pytest.raises(ValueError, match="must be hf-hub"):
        register_pretrained(PretrainedCfg("stgcn", "x", "somewhere", "r", "d"))
    with pytest.raises(ValueError, match="registered twice"):
        register_pretrained(folder_tag[1])


def test_a_tag_whose_folder_holds_another_model_is_refused(folder_tag, tmp_path):
    cfg = PretrainedCfg("stgcn", "wrong", folder_tag[1].source, "r", "d")
    register_pretrained(cfg)
    try:
        with pytest.raises(ValueError, match="holds a 'agcn2s' model"):
            sasi_zoo.create_model("stgcn", pretrained="wrong")
    finally:
        unregister_pretrained(cfg.id)


def test_checkpoints_md_is_generated_from_the_configs():
    assert (REPO / "checkpoints.md").read_text() == render_checkpoints_md(), (
        "checkpoints.md is stale: run `python -m sasi_zoo checkpoints --write`"
    )


def test_checkpoints_md_lists_a_registered_tag(folder_tag):
    text = render_checkpoints_md()
    assert "| `agcn2s.test_tiny` (default) |" in text and "10.0 / 20.0 / 30.0 / 40.0" in text
