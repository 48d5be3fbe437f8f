"""The command line: every recipe parses, the positional-recipe shim, dispatch, and a tiny fit + test."""

from __future__ import annotations

import contextlib
import copy
import functools
import io
import json
from pathlib import Path

import pytest
import torch
import yaml

import sasi_zoo
from sasi_zoo.__main__ import available_commands, main, recipe_as_config
from sasi_zoo.tasks import RecognitionTask

REPO = Path(__file__).resolve().parents[1]
RECIPES = sorted(p.relative_to(REPO).as_posix() for p in (REPO / "recipes").rglob("*.yaml"))
TINY_NET = '{"base_channels": 8, "stage_blocks": [1, 1, 1]}'
BASELINES = ["stgcn", "agcn2s", "shiftgcn", "ctrgcn", "mixformer", "infogcnpp", "blockgcn", "skateformer",
             "degcn", "protogcn"]  # fmt: skip
TABLE_I = [*BASELINES, "gap_ctrgcn", "sasi_ctrgcn", "sasi_blockgcn", "sasi_protogcn"]
TABLE_I_RECIPES = [f"recipes/{m}.yaml" for m in TABLE_I] + [
    f"recipes/or/{m}_or{r}.yaml" for m in TABLE_I for r in (25, 50, 75)
]
# what a Table I row may set for its own method; everything else is the shared protocol
OWN_KEYS = {"model", "model_args", "sub_action_source", "segmenter_checkpoint", "segmenter_num_frames",
            "segmentation_accuracy", "error_seed", "text_lr_ratio"}  # fmt: skip
# CTR-GCN's official NTU schedule (Uason-Chen/CTR-GCN config/nturgbd-cross-subject/default.yaml, seed 1)
SHARED_TASK = {"optimizer": "sgd", "lr": 0.1, "momentum": 0.9, "nesterov": True, "weight_decay": 4e-4,
               "lr_schedule": "multistep", "warmup_epochs": 5, "milestones": [35, 55], "lr_gamma": 0.1,
               "label_smoothing": 0.0, "train_min_ratio": 1.0}  # fmt: skip


def _print_config(args: list[str]) -> dict:
    return copy.deepcopy(_print_config_cached(tuple(args)))


@functools.cache
def _print_config_cached(args: tuple[str, ...]) -> dict:
    out = io.StringIO()
    with contextlib.redirect_stdout(out), pytest.raises(SystemExit) as exit_info:
        main(list(args))
    assert exit_info.value.code in (0, None), out.getvalue()
    return yaml.safe_load(out.getvalue())


@pytest.mark.parametrize("recipe", RECIPES)
def test_every_recipe_parses(recipe: str, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(REPO)
    config = _print_config(["fit", recipe, "--print_config"])
    assert config["model"]["class_path"] and config["data"]["class_path"]
    assert isinstance(config["seed_everything"], int), f"{recipe}: set an integer seed_everything"


def _protocol(config: dict) -> tuple[dict, tuple[float, list[float]]]:
    """The shared part of a resolved recipe, and its (train_ratio, test_ratios)."""
    config = copy.deepcopy(config)
    config.pop("config", None)
    config["trainer"].pop("default_root_dir")
    config["model"] = {k: v for k, v in config["model"]["init_args"].items() if k not in OWN_KEYS}
    data = config["data"]["init_args"]
    return config, (data.pop("train_ratio"), data.pop("test_ratios"))


def test_table_i_rows_share_one_set_of_hyperparameters(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(REPO)
    reference, _ = _protocol(_print_config(["fit", "recipes/ctrgcn.yaml", "--print_config"]))
    assert reference["model"] == {**SHARED_TASK, "cosine_epochs": None, "cosine_floor": 0.1}
    assert reference["seed_everything"] == 1 and reference["trainer"]["max_epochs"] == 65
    assert reference["trainer"]["gradient_clip_val"] is None
    data = reference["data"]["init_args"]
    assert (data["num_frames"], data["use_timestamp"], data["batch_size"]) == (500, True, 64)
    assert (data["merge_threshold"], data["merge_method"]) == (0.5, "evidence")
    for recipe in TABLE_I_RECIPES:
        protocol, (train_ratio, test_ratios) = _protocol(_print_config(["fit", recipe, "--print_config"]))
        for section in reference:
            assert protocol[section] == reference[section], f"{recipe}: {section} differs from ctrgcn's"
        assert protocol == reference, recipe
        if "/or/" in recipe:
            ratio = int(recipe.rsplit("_or", 1)[1].removesuffix(".yaml")) / 100
            assert (train_ratio, test_ratios) == (ratio, [ratio]), recipe
        else:
            assert (train_ratio, test_ratios) == (1.0, [0.25, 0.5, 0.75, 1.0]), recipe


# each official schedule (epochs, optimiser, lr, weight decay), from the file headers' upstream configs
OFFICIAL = {"stgcn": (80, "sgd", 0.1, 1e-4), "agcn2s": (50, "sgd", 0.1, 1e-4),
            "shiftgcn": (140, "sgd", 0.1, 1e-4), "ctrgcn": (65, "sgd", 0.1, 4e-4),
            "mixformer": (100, "sgd", 0.1, 5e-4),
            "infogcnpp": (110, "sgd", 0.1, 3e-4), "blockgcn": (140, "sgd", 0.05, 4e-4),
            "skateformer": (500, "adamw", 1e-3, 0.1), "degcn": (80, "sgd", 0.1, 4e-4),
            "protogcn": (150, "sgd", 0.025, 5e-4), "gap_ctrgcn": (110, "sgd", 0.1, 5e-4)}  # fmt: skip


def test_official_schedules_are_kept_beside_the_table_i_rows() -> None:
    kept = sorted(p.stem for p in (REPO / "recipes" / "official").glob("*.yaml"))
    assert kept == sorted(OFFICIAL), "recipes/official/ holds one file per model with a published schedule"
    for model, expected in OFFICIAL.items():
        config = yaml.safe_load((REPO / "recipes" / "official" / f"{model}.yaml").read_text())
        init = config["model"]["init_args"]
        assert init["model"] == model
        got = (config["trainer"]["max_epochs"], init["optimizer"], init["lr"], init["weight_decay"])
        assert got == expected, f"recipes/official/{model}.yaml"


@pytest.mark.parametrize("recipe", [r for r in RECIPES if not r.startswith("recipes/segmenter/")])
def test_recipes_state_their_label_merging(recipe: str) -> None:
    data = yaml.safe_load((REPO / recipe).read_text())["data"]["init_args"]
    assert {"merge_threshold", "merge_method"} <= set(data), f"{recipe}: state the label merging settings"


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

    # every result says what produced it; the checkpoint stores the same data settings
    assert results["trained"] is True and results["seed"] == 0
    assert results["data"]["num_frames"] == 16 and results["data"]["use_timestamp"] is True
    assert results["dataset_fingerprint"] == results["data"]["dataset"]["fingerprint"] is not None
    assert results["sasi_zoo_version"] == sasi_zoo.__version__ and results["time"].endswith("+00:00")
    assert "git_commit" in results
    assert torch.load(best, map_location="cpu", weights_only=True)["preprocessing"] == results["data"]


def _one_error_line(capsys: pytest.CaptureFixture[str]) -> str:
    lines = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
    assert len(lines) == 1, lines
    return lines[0]


def test_testing_a_checkpoint_with_other_data_settings_is_refused(
    tiny_babel_root: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    common = [
        "--data.root", str(tiny_babel_root), "--data.cache_dir", str(tmp_path / "cache"),
        "--data.merge_threshold", "null", "--data.num_frames", "16", "--data.batch_size", "4",
        "--trainer.default_root_dir", str(tmp_path / "runs"), "--trainer.enable_progress_bar", "false",
        "--trainer.enable_model_summary", "false", "--trainer.accelerator", "cpu",
    ]  # fmt: skip
    recipe = str(REPO / "recipes" / "quickstart.yaml")
    fit = ["fit", recipe, *common, "--trainer.max_epochs", "1", "--model.init_args.model_args", TINY_NET]
    assert main([*fit, "--test_after_fit", "false", "--trainer.limit_train_batches", "1"]) == 0
    last = tmp_path / "runs" / "version_0" / "checkpoints" / "last.ckpt"
    capsys.readouterr()
    assert main(["test", recipe, *common, "--data.num_frames", "8", "--ckpt_path", str(last)]) == 1
    line = _one_error_line(capsys)
    assert "other data settings" in line and "num_frames (checkpoint 16, recipe 8)" in line
    assert not list((tmp_path / "runs").glob("version_*/test_results.json"))
    # `attention` needs a SASI checkpoint
    assert main(["attention", "--checkpoint", str(last), "--out", str(tmp_path / "maps")]) == 2
    assert "is not a SASI checkpoint (model 'ctrgcn')" in _one_error_line(capsys)


QUICK = "recipes/quickstart.yaml"


@pytest.mark.parametrize(
    ("args", "expected"),
    [
        (["fit", "recipes/nope.yaml"], "recipe recipes/nope.yaml not found"),
        (["fit", QUICK, "--trainer.max_epoch", "2"], "did you mean --trainer.max_epochs?"),  # abbreviated
        (["fit", QUICK, "--data.batch_sise", "2"], "did you mean --data.batch_size?"),
        (["fit", QUICK, "--model.init_args.lrr", "2"], "class; did you mean --model.lr?"),
        (["test", QUICK], "test needs --ckpt_path"),
    ],
)
def test_command_line_mistakes_get_one_line(
    args: list[str], expected: str, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.chdir(REPO)
    assert main(args) == 2
    line = _one_error_line(capsys)
    assert line.startswith("error: ") and expected in line


@pytest.mark.parametrize("empty", ["train", "test"])
def test_missing_or_empty_data_gets_one_line(
    empty: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from data_fixtures import write_tiny_dataset

    root = write_tiny_dataset(tmp_path / "data", **({"n_train": 0} if empty == "train" else {"n_val": 0}))
    common = ["--data.cache_dir", str(tmp_path / "cache"), "--data.merge_threshold", "null",
              "--trainer.default_root_dir", str(tmp_path / "runs")]  # fmt: skip
    recipe = str(REPO / "recipes" / "quickstart.yaml")
    assert main(["fit", recipe, "--data.root", str(root), *common]) == 1
    assert f"no usable {empty} sample" in _one_error_line(capsys)
    missing = ["--data.root", str(tmp_path / "nowhere"), "--data.synthesize_if_missing", "false"]
    assert main(["fit", recipe, *missing, *common]) == 1
    assert "BABEL annotation file not found" in _one_error_line(capsys)
