"""`python -m sasi_zoo push` against a loopback Hub (tests/hub_server.py) with the real huggingface_hub
client: push a tiny SASI run (segmenter included), download it with from_pretrained, identical logits.

huggingface_hub reads HF_ENDPOINT and HF_HUB_OFFLINE at import, so the test patches the constants it
derived from them (the endpoint, the download URL template, offline mode, the cache) for its duration.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import torch
from hub_fixtures import sasi_inputs, sasi_run, task_logits
from hub_server import HubServer
from huggingface_hub import ModelCard, constants

import sasi_zoo
from sasi_zoo.__main__ import main
from sasi_zoo.models.sasi_pipeline import SASIPipeline

REPO = Path(__file__).resolve().parent.parent


@pytest.fixture()
def hub(tmp_path, monkeypatch):
    with HubServer() as server:
        monkeypatch.setattr(constants, "ENDPOINT", server.endpoint)
        template = server.endpoint + "/{repo_id}/resolve/{revision}/{filename}"
        monkeypatch.setattr(constants, "HUGGINGFACE_CO_URL_TEMPLATE", template)
        monkeypatch.setattr(constants, "HF_HUB_OFFLINE", False)
        monkeypatch.setattr(constants, "HF_HUB_CACHE", str(tmp_path / "hf_cache"))
        monkeypatch.setenv("HF_TOKEN", "hf_loopback_test_token")
        yield server
    assert not server.unknown, f"requests the loopback Hub does not implement: {server.unknown}"


def test_push_a_sasi_run_then_download_it_with_identical_logits(tmp_path, hub):
    run, task = sasi_run(tmp_path)
    x, valid_len = sasi_inputs(task)
    expected = task_logits(task, x, valid_len)

    local = tmp_path / "local"
    assert main(["push", str(run), "--repo-id", "zoo/tiny-sasi", "--private", "--local-dir", str(local)]) == 0
    repo = hub.repos["zoo/tiny-sasi"]
    assert repo.private and repo.commits == 1
    expected_files = {"config.json", "model.safetensors", "README.md", "text_table.safetensors"}
    expected_files |= {"segmenter/config.json", "segmenter/model.safetensors", "segmenter/README.md"}
    expected_files |= {"config.yaml", "test_results.json"}
    assert set(repo.files) == expected_files
    assert {p.relative_to(local).as_posix() for p in local.rglob("*") if p.is_file()} == expected_files
    assert hub.validated, "the README front matter went through the Hub's validate-yaml check"
    card = ModelCard(repo.files["README.md"].decode())
    assert card.data.model_name == "zoo/tiny-sasi" and card.data.library_name == "sasi_zoo"
    assert json.loads(repo.files["config.json"])["segmenter"]["folder"] == "segmenter"

    for ckpt in tmp_path.rglob("*.ckpt"):
        ckpt.unlink()  # nothing of the run is needed any more
    model = sasi_zoo.from_pretrained("zoo/tiny-sasi")
    assert isinstance(model, SASIPipeline) and model.label_maps == task.hparams.label_maps
    with torch.no_grad():
        torch.testing.assert_close(model(x, valid_len), expected, rtol=0, atol=0)
    pinned = sasi_zoo.from_pretrained(f"zoo/tiny-sasi@{repo.sha}")
    with torch.no_grad():
        torch.testing.assert_close(pinned(x, valid_len), expected, rtol=0, atol=0)


def test_model_push_to_hub_and_a_missing_repo(tmp_path, hub):
    torch.manual_seed(0)
    net = sasi_zoo.create_model("ctrgcn", **sasi_zoo.models.tiny_config("ctrgcn")).eval()
    sasi_zoo.save_pretrained(net, tmp_path / "net")
    loaded = sasi_zoo.from_pretrained(tmp_path / "net")
    loaded.push_to_hub("zoo/tiny-ctrgcn")
    assert {"config.json", "model.safetensors", "README.md"} == set(hub.repos["zoo/tiny-ctrgcn"].files)
    again = sasi_zoo.from_pretrained("zoo/tiny-ctrgcn")
    (x,) = net.example_inputs(batch_size=2, num_frames=16)
    with torch.no_grad():
        torch.testing.assert_close(again(x), net(x), rtol=0, atol=0)
    with pytest.raises(FileNotFoundError, match="no such Hub repository"):
        sasi_zoo.from_pretrained("zoo/never-pushed")


def test_push_without_a_run_says_so(tmp_path, capsys):
    assert main(["push", str(tmp_path / "nope"), "--repo-id", "zoo/x"]) == 1
    assert "file not found" in capsys.readouterr().err


def test_recipe_trained_sasi_goes_run_push_hub_from_pretrained(tiny_babel_root, tmp_path, hub):
    """The issue's acceptance path with real Lightning runs: a tiny FACT and a tiny SASI trained by their
    recipes, the segmenter run moved away, push, download: the logits of the run's own task, exactly."""
    from sasi_zoo.models import tiny_config
    from sasi_zoo.tasks.sasi import SASITask

    common = [
        "--data.root", str(tiny_babel_root), "--data.cache_dir", str(tmp_path / "cache"),
        "--data.merge_threshold", "null", "--data.num_frames", "16", "--data.batch_size", "4",
        "--trainer.enable_progress_bar", "false", "--trainer.enable_model_summary", "false",
        "--trainer.accelerator", "cpu", "--trainer.max_epochs", "1",
    ]  # fmt: skip
    fact = {k: v for k, v in tiny_config("fact").items() if k not in ("num_sub_actions", "max_sub_actions")}
    seg = ["fit", str(REPO / "recipes/segmenter/fact.yaml"), *common, "--test_after_fit", "false"]
    seg += [
        "--trainer.default_root_dir",
        str(tmp_path / "seg"),
        "--model.init_args.model_args",
        json.dumps(fact),
    ]
    assert main(seg) == 0
    text = {
        "text_encoder": "clip",
        "text_config": {"width": 16, "layers": 1, "heads": 2},
        "text_pretrained": None,
    }
    sasi = {"backbone_args": {"base_channels": 8, "stage_blocks": [1, 1, 1]}, **text}
    fit = [
        "fit",
        str(REPO / "recipes/sasi_ctrgcn.yaml"),
        *common,
        "--trainer.default_root_dir",
        str(tmp_path / "sasi"),
    ]
    fit += ["--model.init_args.model_args", json.dumps(sasi)]
    assert main([*fit, "--model.init_args.segmenter_checkpoint", str(tmp_path / "seg")]) == 0

    run = tmp_path / "sasi" / "version_0"
    results = json.loads((run / "test_results.json").read_text())
    task = SASITask.load_from_checkpoint(results["checkpoint"], map_location="cpu")
    torch.manual_seed(0)
    x, valid_len = torch.randn(3, task.hparams.in_channels, 16, 25, 1), torch.tensor([16, 8, 3])
    expected = task_logits(task, x, valid_len)
    (tmp_path / "seg").rename(tmp_path / "seg_moved")

    assert (
        main(["push", str(run), "--repo-id", "zoo/recipe-sasi", "--recipe", "recipes/sasi_ctrgcn.yaml"]) == 0
    )
    model = sasi_zoo.from_pretrained("zoo/recipe-sasi")
    assert isinstance(model, SASIPipeline) and model.preprocessing["num_frames"] == 16
    with torch.no_grad():
        torch.testing.assert_close(model(x, valid_len), expected, rtol=0, atol=0)
    card = ModelCard(hub.repos["zoo/recipe-sasi"].files["README.md"].decode())
    top1 = {r.metric_config: r.metric_value for r in card.data.eval_results}
    assert top1 == {tag: round(100 * v["top1"], 2) for tag, v in results["metrics"].items()}

    # last step: `predict` on a user's joints file, from the Hub artifact, gives the probabilities the run's
    # own task computes on the DataModule's tensor of that recording
    from sasi_zoo.data import BabelDataModule

    data = BabelDataModule(
        root=str(tiny_babel_root), cache_dir=str(tmp_path / "cache"), merge_threshold=None, num_frames=16
    )
    item = data.dataset("test", 1.0)[0]
    records = json.loads((tiny_babel_root / "babel_v1.0_release" / "val.json").read_text())
    motion = tiny_babel_root / "motion" / records[str(int(item["sid"]))]["feat_p"]
    out = tmp_path / "preds.jsonl"
    predict = ["predict", "--checkpoint", "zoo/recipe-sasi", "--input", str(motion), "--ratios", "1"]
    assert main([*predict, "--top-k", "3", "--out", str(out)]) == 0
    (line,) = [json.loads(x) for x in out.read_text().splitlines()]
    probs = task_logits(task, item["x"][None], item["valid_len"][None]).softmax(-1)[0]
    top = probs.topk(3)
    names = task.hparams.label_maps["actions"]
    assert [name for name, _ in line["top_k"]] == [names[i] for i in top.indices.tolist()]
    assert [p for _, p in line["top_k"]] == pytest.approx(top.values.tolist(), abs=1e-6)
