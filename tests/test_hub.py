"""Model folders and from_pretrained: exact round trips for every network, strict loading, the num_classes
override, SASI as one folder (segmenter and text table inside), moved runs, and sources in words."""

from __future__ import annotations

import json

import pytest
import torch
from hub_fixtures import PREPROCESSING, TINY_LABEL_MAPS, sasi_inputs, sasi_run, save_task, task_logits
from safetensors.torch import load_file, save_file

import sasi_zoo
from sasi_zoo.models import tiny_config
from sasi_zoo.models.sasi_pipeline import SASIPipeline

LABELS = {"actions": ["walk", "sit"], "sub_actions": ["none", "step", "bend"]}


@pytest.fixture()
def tiny_net():
    torch.manual_seed(0)
    return sasi_zoo.create_model("ctrgcn", **{**tiny_config("ctrgcn"), "num_classes": 2}).eval()


def _outputs(net, inputs):
    with torch.no_grad():
        out = net(*inputs)
    return out if isinstance(out, torch.Tensor) else out[0]


@pytest.mark.parametrize("name", sasi_zoo.list_models())
def test_every_network_round_trips_through_one_folder(tmp_path, name):
    torch.manual_seed(0)
    net = sasi_zoo.create_model(name, **tiny_config(name)).eval()
    sasi_zoo.save_pretrained(net, tmp_path, preprocessing=PREPROCESSING)
    assert {"config.json", "model.safetensors", "README.md"} <= {p.name for p in tmp_path.iterdir()}
    loaded = sasi_zoo.from_pretrained(tmp_path)
    assert not loaded.training and loaded.preprocessing == PREPROCESSING
    assert loaded.pretrained_config["architecture"] == name
    inputs = net.example_inputs(batch_size=2, num_frames=16)
    torch.testing.assert_close(_outputs(loaded, inputs), _outputs(net, inputs), rtol=0, atol=0)


def test_round_trip_keeps_label_maps_and_a_given_card(tmp_path, tiny_net):
    sasi_zoo.save_pretrained(tiny_net, tmp_path, label_maps=LABELS)
    config = json.loads((tmp_path / "config.json").read_text())
    assert config["architecture"] == "ctrgcn" and config["label_maps"] == LABELS
    assert config["model_args"]["num_classes"] == 2 and config["library_name"] == "sasi_zoo"
    loaded = sasi_zoo.from_pretrained(tmp_path)
    assert loaded.label_maps == LABELS and loaded.preprocessing is None
    again = tmp_path / "again"
    loaded.save_pretrained(again)  # a loaded model keeps its metadata
    assert json.loads((again / "config.json").read_text())["label_maps"] == LABELS


def test_mismatched_weights_are_an_error(tmp_path, tiny_net):
    sasi_zoo.save_pretrained(tiny_net, tmp_path)
    state = load_file(str(tmp_path / "model.safetensors"))
    state.pop("blocks.0.gcn.convs.0.conv1.weight")
    save_file(state, str(tmp_path / "model.safetensors"))
    with pytest.raises(RuntimeError, match="missing"):
        sasi_zoo.from_pretrained(tmp_path)


def test_new_class_count_reinitialises_the_classifier_only(tmp_path, tiny_net):
    sasi_zoo.save_pretrained(tiny_net, tmp_path)
    loaded = sasi_zoo.from_pretrained(tmp_path, num_classes=5)
    assert loaded.fc.out_features == 5
    own, new = tiny_net.state_dict(), loaded.state_dict()
    assert set(own) == set(new)
    for key in own:
        if key.startswith("fc."):
            assert new[key].shape[0] == 5
        else:
            torch.testing.assert_close(new[key], own[key], rtol=0, atol=0)


def test_new_class_count_still_refuses_other_missing_weights(tmp_path, tiny_net):
    sasi_zoo.save_pretrained(tiny_net, tmp_path)
    state = load_file(str(tmp_path / "model.safetensors"))
    state.pop("blocks.0.gcn.convs.0.conv1.weight")
    save_file(state, str(tmp_path / "model.safetensors"))
    with pytest.raises(RuntimeError, match="missing"):
        sasi_zoo.from_pretrained(tmp_path, num_classes=5)


def test_unknown_repo_offline_fails_at_once_in_words():
    assert __import__("os").environ.get("HF_HUB_OFFLINE") == "1"
    with pytest.raises(FileNotFoundError, match="neither a local folder"):
        sasi_zoo.from_pretrained("nobody/not-a-sasi-model")


@pytest.mark.parametrize(
    "source",
    ["runs/quickstart/version_0/checkpoints/best.ckpt", "best.ckpt", "./my_model", "~/x", "a/b/c", "ctrgcn"],
)
def test_a_mistyped_local_path_is_file_not_found(source):
    with pytest.raises(FileNotFoundError, match="file not found"):
        sasi_zoo.from_pretrained(source)


def test_sasi_and_segmenter_lightning_checkpoints_load(tmp_path):
    """Linked arguments beyond num_classes/in_channels: SASI's label maps, the segmenters' sizes."""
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
    loaded = sasi_zoo.from_pretrained(save_task(sasi_task, tmp_path / "sasi.ckpt"))
    assert loaded.label_maps == TINY_LABEL_MAPS and not isinstance(loaded, SASIPipeline)
    assert loaded.pretrained_config["sub_action_source"]["kind"] == "ground_truth"
    torch.testing.assert_close(loaded.fc.weight, sasi_task.net.fc.weight)

    cfg = tiny_config("fact")
    sizes = {k: cfg.pop(k) for k in ("num_sub_actions", "max_sub_actions")}
    seg_task = SegmentationTask(model="fact", model_args=cfg, in_channels=3, **sizes)
    loaded = sasi_zoo.from_pretrained(save_task(seg_task, tmp_path / "seg.ckpt"))
    assert loaded.num_sub_actions == sizes["num_sub_actions"]


@pytest.mark.parametrize("num_frames", [None, 24])
def test_sasi_checkpoint_loads_as_a_pipeline_without_the_segmenter_file(tmp_path, num_frames):
    run, task = sasi_run(tmp_path, num_frames)
    x, valid_len = sasi_inputs(task)
    expected = task_logits(task, x, valid_len)
    for ckpt in (tmp_path / "segmenter").rglob("*.ckpt"):
        ckpt.unlink()  # the run moved: the segmenter's original path is gone
    model = sasi_zoo.from_pretrained(run)  # the run folder: its best checkpoint
    assert isinstance(model, SASIPipeline) and model.segmenter_frames == num_frames
    assert model.preprocessing == PREPROCESSING and model.label_maps == TINY_LABEL_MAPS
    with torch.no_grad():
        torch.testing.assert_close(model(x, valid_len), expected, rtol=0, atol=0)


def test_a_moved_sasi_run_still_restores_in_its_task(tmp_path):
    """What `test --ckpt_path` does: build the task from its config (segmenter path gone), load the state."""
    from sasi_zoo.tasks.sasi import SASITask

    run, task = sasi_run(tmp_path, 24)
    x, valid_len = sasi_inputs(task)
    expected = task_logits(task, x, valid_len)
    ckpt = torch.load(next(run.rglob("best*.ckpt")), weights_only=True)
    for old in (tmp_path / "segmenter").rglob("*.ckpt"):
        old.unlink()
    rebuilt = SASITask(**{k: v for k, v in ckpt["hyper_parameters"].items()})
    with pytest.raises(FileNotFoundError, match="segmenter checkpoint"):
        rebuilt.sub_actions({"x": x, "valid_len": valid_len})  # unusable until a state dict arrives
    rebuilt.load_state_dict(ckpt["state_dict"], strict=True)
    assert rebuilt.sub_actions.num_frames == 24
    torch.testing.assert_close(task_logits(rebuilt, x, valid_len), expected, rtol=0, atol=0)


def test_sasi_folder_holds_segmenter_and_text_table_and_skips_the_text_tower(tmp_path):
    run, task = sasi_run(tmp_path)
    x, valid_len = sasi_inputs(task)
    expected = task_logits(task, x, valid_len)
    folder = tmp_path / "folder"
    sasi_zoo.from_pretrained(run).save_pretrained(folder)
    assert (folder / "segmenter" / "config.json").is_file() and (folder / "text_table.safetensors").is_file()
    seg = sasi_zoo.from_pretrained(folder / "segmenter")  # a complete folder of its own
    assert seg.pretrained_config["architecture"] == "fact"
    model = sasi_zoo.from_pretrained(folder)
    table = load_file(str(folder / "text_table.safetensors"))["table"]
    torch.testing.assert_close(model.sasi.labels.table(), table, rtol=0, atol=0)

    def no_text_tower(*args, **kwargs):
        raise AssertionError("the text tower ran at inference")

    model.sasi.labels.encode_ids = no_text_tower
    with torch.no_grad():
        torch.testing.assert_close(model(x, valid_len), expected, rtol=0, atol=0)
    model.sasi.labels._table = None  # recomputed from the stored tower: the same table
    del model.sasi.labels.encode_ids
    torch.testing.assert_close(model.sasi.labels.table(), table, rtol=0, atol=0)


def test_segmenter_loader_accepts_a_model_folder(tmp_path):
    from sasi_zoo.tasks.subaction_sources import SegmenterSource

    run, task = sasi_run(tmp_path)
    folder = tmp_path / "seg_folder"
    sasi_zoo.save_pretrained(
        task.sub_actions.segmenter, folder, preprocessing={**PREPROCESSING, "num_frames": 24}
    )
    source = SegmenterSource(str(folder), task.hparams.num_sub_actions)
    assert source.num_frames == 24 and not any(p.requires_grad for p in source.parameters())
