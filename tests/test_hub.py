"""save_pretrained / from_pretrained: exact round trip, strict loading, offline failure in words."""

from __future__ import annotations

import json

import pytest
import torch
from safetensors.torch import load_file, save_file

import sasi_zoo
from sasi_zoo.models import tiny_config

LABELS = {"actions": ["walk", "sit"], "sub_actions": ["none", "step", "bend"]}


@pytest.fixture()
def tiny_net():
    torch.manual_seed(0)
    return sasi_zoo.create_model("ctrgcn", **{**tiny_config("ctrgcn"), "num_classes": 2}).eval()


def test_round_trip_gives_identical_logits(tmp_path, tiny_net):
    sasi_zoo.save_pretrained(tiny_net, tmp_path, label_maps=LABELS, model_card="# card\n")
    config = json.loads((tmp_path / "config.json").read_text())
    assert config["architecture"] == "ctrgcn" and config["label_maps"] == LABELS
    loaded = sasi_zoo.from_pretrained(tmp_path)
    (x,) = tiny_net.example_inputs(batch_size=2, num_frames=16)
    with torch.no_grad():
        torch.testing.assert_close(loaded(x), tiny_net(x), rtol=0, atol=0)
    assert loaded.label_maps == LABELS
    assert (tmp_path / "README.md").read_text() == "# card\n"


def test_mismatched_weights_are_an_error(tmp_path, tiny_net):
    sasi_zoo.save_pretrained(tiny_net, tmp_path)
    state = load_file(str(tmp_path / "model.safetensors"))
    state.pop("blocks.0.gcn.convs.0.conv1.weight")
    save_file(state, str(tmp_path / "model.safetensors"))
    with pytest.raises(RuntimeError, match="missing"):
        sasi_zoo.from_pretrained(tmp_path)


def test_new_class_count_keeps_the_backbone(tmp_path, tiny_net):
    sasi_zoo.save_pretrained(tiny_net, tmp_path)
    loaded = sasi_zoo.from_pretrained(tmp_path, num_classes=5)
    assert loaded.fc.out_features == 5
    shared = [k for k in tiny_net.state_dict() if not k.startswith("fc.")]
    for key in shared:
        torch.testing.assert_close(loaded.state_dict()[key], tiny_net.state_dict()[key])


def test_unknown_repo_offline_fails_at_once_in_words(monkeypatch):
    assert __import__("os").environ.get("HF_HUB_OFFLINE") == "1"
    with pytest.raises(FileNotFoundError, match="neither a local folder"):
        sasi_zoo.from_pretrained("nobody/not-a-sasi-model")


def _task_checkpoint(task, path):
    torch.save({"hyper_parameters": dict(task.hparams), "state_dict": task.state_dict()}, path)
    return path


def test_sasi_and_segmenter_lightning_checkpoints_load(tmp_path):
    """Linked arguments beyond num_classes/in_channels: SASI's label maps, the segmenters' sizes."""
    from sasi_zoo.models.sasi import TINY_LABEL_MAPS
    from sasi_zoo.tasks.sasi import SASITask
    from sasi_zoo.tasks.segmentation import SegmentationTask

    torch.manual_seed(0)
    cfg = tiny_config("sasi_ctrgcn")
    sasi_task = SASITask(
        model="sasi_ctrgcn",
        model_args={k: v for k, v in cfg.items() if k not in ("num_classes", "label_maps")},
        num_classes=4,
        num_sub_actions=len(TINY_LABEL_MAPS["sub_actions"]),
        max_sub_actions=3,
        label_maps=TINY_LABEL_MAPS,
        sub_action_source="ground_truth",
    )
    loaded = sasi_zoo.from_pretrained(_task_checkpoint(sasi_task, tmp_path / "sasi.ckpt"))
    assert loaded.label_maps == TINY_LABEL_MAPS
    torch.testing.assert_close(loaded.fc.weight, sasi_task.net.fc.weight)

    cfg = tiny_config("fact")
    sizes = {k: cfg.pop(k) for k in ("num_sub_actions", "max_sub_actions")}
    seg_task = SegmentationTask(model="fact", model_args=cfg, in_channels=3, **sizes)
    loaded = sasi_zoo.from_pretrained(_task_checkpoint(seg_task, tmp_path / "seg.ckpt"))
    assert loaded.num_sub_actions == sizes["num_sub_actions"]
