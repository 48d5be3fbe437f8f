"""The command line: every recipe parses, the positional-recipe shim, dispatch, and a tiny fit + test."""

from __future__ import annotations

import contextlib
import io
import json
from pathlib import Path

import pytest
import torch
import yaml

from sasi_zoo.__main__ import available_commands, main, recipe_as_config
from sasi_zoo.tasks import RecognitionTask

REPO = Path(__file__).resolve().parents[1]
RECIPES = sorted(p.relative_to(REPO).as_posix() for p in (REPO / "recipes").rglob("*.yaml"))
TINY_NET = '{"base_channels": 8, "stage_blocks": [1, 1, 1]}'


def _print_config(args: list[str]) -> dict:
    out = io.StringIO()
    with contextlib.redirect_stdout(out), pytest.raises(SystemExit) as exit_info:
        main(args)
    assert exit_info.value.code in (0, None), out.getvalue()
    return yaml.safe_load(out.getvalue())


@pytest.mark.parametrize("recipe", RECIPES)
def test_every_recipe_parses(recipe: str, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(REPO)
    config = _print_config(["fit", recipe, "--print_config"])
    assert config["model"]["class_path"] and config["data"]["class_path"]
    assert isinstance(config["seed_everything"], int), f"{recipe}: set an integer seed_everything"


def test_recipe_shim_and_config_flag_agree(monkeypatch: pytest.MonkeyPatch) -> None:
    assert recipe_as_config(["fit", "r.yaml", "--x", "1"]) == ["fit", "--config", "r.yaml", "--x", "1"]
    assert recipe_as_config(["test", "--config", "r.yaml"]) == ["test", "--config", "r.yaml"]
    assert recipe_as_config(["data", "r.yaml"]) == ["data", "r.yaml"]
    monkeypatch.chdir(REPO)
    override = ["--model.init_args.lr", "0.05"]
    positional = _print_config(["fit", "recipes/quickstart.yaml", *override, "--print_config"])
    flagged = _print_config(["fit", "--config", "recipes/quickstart.yaml", *override, "--print_config"])
    assert positional == flagged
    assert positional["model"]["init_args"]["lr"] == 0.05
    assert positional["checkpoint"]["monitor"] == "val/top1" and positional["checkpoint"]["save_last"]


def test_unknown_command_lists_the_commands(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["frobnicate"]) == 2
    err = capsys.readouterr().err
    assert "unknown command 'frobnicate'" in err
    assert {"fit", "test", "data"} <= set(available_commands())
    assert all(c in err for c in available_commands())
    assert main(["--help"]) == 0


def test_tiny_fit_then_test_writes_results_at_every_ratio(tiny_babel_root: Path, tmp_path: Path) -> None:
    common = [
        "--data.root", str(tiny_babel_root), "--data.cache_dir", str(tmp_path / "cache"),
        "--data.merge_threshold", "null", "--data.num_frames", "16", "--data.batch_size", "4",
        "--trainer.default_root_dir", str(tmp_path / "runs"), "--trainer.enable_progress_bar", "false",
        "--trainer.enable_model_summary", "false", "--trainer.accelerator", "cpu",
    ]  # fmt: skip
    recipe = str(REPO / "recipes" / "quickstart.yaml")
    fit = ["fit", recipe, *common, "--trainer.max_epochs", "1", "--model.init_args.model_args", TINY_NET]
    assert main(fit) == 0

    run = tmp_path / "runs" / "version_0"
    assert (run / "config.yaml").is_file()
    results = json.loads((run / "test_results.json").read_text())
    assert set(results["metrics"]) == {"or25", "or50", "or75", "or100"}
    assert results["test_ratios"] == {"or25": 0.25, "or50": 0.5, "or75": 0.75, "or100": 1.0}
    for values in results["metrics"].values():
        assert set(values) == {"top1", "top5", "top1_macro", "num_samples"}
        assert values["num_samples"] == 6  # the tiny dataset's val.json (the reported test split)
        assert all(0.0 <= values[k] <= 1.0 for k in ("top1", "top5", "top1_macro"))
        assert values["top5"] == 1.0  # 3 classes: the top-5 holds all of them
    assert results["model"] == "ctrgcn" and results["num_classes"] == 3
    best = Path(results["checkpoint"])
    assert best.is_file() and (run / "checkpoints" / "last.ckpt").is_file()

    task = RecognitionTask.load_from_checkpoint(best, map_location="cpu")
    assert task.hparams.label_maps["actions"] and task.hparams.in_channels == 4
    assert results["num_parameters"] == sum(p.numel() for p in task.net.parameters())
    with torch.no_grad():
        assert task.eval()(torch.zeros(1, 4, 16, 25, 1)).shape == (1, 3)

    # a separate `test` of the same (one-epoch) checkpoint reproduces the numbers
    assert main(["test", recipe, *common, "--ckpt_path", str(best)]) == 0
    again = json.loads((tmp_path / "runs" / "version_1" / "test_results.json").read_text())
    assert again["metrics"] == results["metrics"] and again["checkpoint"] == str(best)
