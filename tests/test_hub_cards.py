"""Model cards: the front matter parses with huggingface_hub and its model-index holds top-1 at every
observation ratio with the dataset, split and recipe; the text has every section a user needs."""

from __future__ import annotations

import json

from hub_fixtures import METRICS, PREPROCESSING, sasi_run
from huggingface_hub import ModelCard
from huggingface_hub.repocard_data import model_index_to_eval_results

from sasi_zoo.hub.export import export_run


def test_card_of_an_exported_sasi_run(tmp_path):
    run, task = sasi_run(tmp_path)
    folder = export_run(run, tmp_path / "folder")
    config = json.loads((folder / "config.json").read_text())
    assert config["preprocessing"] == PREPROCESSING and config["results"]["metrics"] == METRICS
    assert config["recipe"] == "recipes/sasi_tiny.yaml" and str(tmp_path) not in json.dumps(config)
    card = ModelCard.load(folder / "README.md")
    data = card.data.to_dict()
    assert data["library_name"] == "sasi_zoo" and data["license"] == "cc-by-nc-4.0"
    assert {"sasi_ctrgcn", "early-action-recognition"} <= set(data["tags"])
    assert data["datasets"] == [PREPROCESSING["dataset"]["name"]] and data["metrics"] == ["accuracy"]

    name, results = model_index_to_eval_results(data["model-index"])
    assert name == "sasi_ctrgcn"
    by_ratio = {r.metric_config: r for r in results}
    assert set(by_ratio) == set(METRICS)
    for tag, values in METRICS.items():
        result = by_ratio[tag]
        assert result.metric_value == round(100 * values["top1"], 2)
        assert result.metric_type == "accuracy" and result.dataset_split == "test"
        assert result.dataset_name == "tiny_babel"
        assert result.metric_args == {
            "observation_ratio": int(tag[2:]) / 100,
            "recipe": "recipes/sasi_tiny.yaml",
        }

    text = card.text
    for section in ("## Results", "## Recipe", "## Model", "## Protocol", "## Deviations from the paper"):
        assert section in text
    assert "## How to load" in text and "## Citation" in text and "SASI: Leveraging Sub-Action" in text
    n_params = sum(p.numel() for p in task.net.parameters()) + sum(
        p.numel() for p in task.sub_actions.segmenter.parameters()
    )
    assert f"parameters: {n_params:,}" in text
    assert "| 25 % | 25.0 | 100.0 | 20.0 | 8 |" in text  # the results table, in %
    assert "lr: 0.1" in text  # the run's config.yaml is quoted
    assert "Deviations, all off the official path" in text  # the backbone's own Deviations paragraph
    assert "segmenter/" in text and "from_pretrained" in text


def test_results_of_another_checkpoint_are_not_claimed(tmp_path):
    run, _ = sasi_run(tmp_path)
    (run / "checkpoints" / "best-epoch001.ckpt").rename(run / "checkpoints" / "best-epoch002.ckpt")
    folder = export_run(run, tmp_path / "folder")
    card = ModelCard.load(folder / "README.md")
    assert "model-index" not in card.data.to_dict()
    assert "No test results recorded" in card.text and not (folder / "test_results.json").exists()
