"""Training reliability: exact resume (`last.ckpt` every epoch, `--ckpt_path last`, random state restored,
SIGTERM), NaN losses that stop the run, and oracle SASI results marked as such."""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import time
import warnings
from pathlib import Path

import pytest
import torch

from sasi_zoo.__main__ import run_trainer_command

REPO = Path(__file__).resolve().parents[1]
RECIPE = str(REPO / "recipes" / "quickstart.yaml")
TINY_NET = '{"base_channels": 8, "stage_blocks": [1, 1, 1]}'


def fit_args(data: Path, tmp: Path, root: str, epochs: int, *extra: str) -> list[str]:
    """A tiny quickstart fit whose LR schedule does not depend on ``max_epochs`` (so a 1-epoch run is the
    first epoch of a 2-epoch run); the quickstart's observation cuts and rotations draw random numbers."""
    return [
        "fit", RECIPE, "--data.root", str(data), "--data.cache_dir", str(tmp / "cache"),
        "--data.merge_threshold", "null", "--data.num_frames", "16", "--data.batch_size", "4",
        "--trainer.default_root_dir", str(tmp / root), "--trainer.enable_progress_bar", "false",
        "--trainer.enable_model_summary", "false", "--trainer.accelerator", "cpu",
        "--model.init_args.model_args", TINY_NET, "--model.init_args.lr_schedule", "multistep",
        "--model.init_args.warmup_epochs", "1", "--model.init_args.milestones", "[1]",
        "--trainer.max_epochs", str(epochs), *extra,
    ]  # fmt: skip


def _val_rows(run: Path) -> list[dict[str, str]]:
    with open(run / "metrics.csv", newline="") as f:
        return [row for row in csv.DictReader(f) if row.get("val/loss")]


def test_resume_from_last_reproduces_the_uninterrupted_run(tiny_babel_root: Path, tmp_path: Path) -> None:
    assert run_trainer_command(fit_args(tiny_babel_root, tmp_path, "straight", 2)) == 0
    first = fit_args(tiny_babel_root, tmp_path, "resumed", 1, "--test_after_fit", "false")
    assert run_trainer_command(first) == 0
    resume = fit_args(tiny_babel_root, tmp_path, "resumed", 2, "--ckpt_path", "last")
    assert run_trainer_command(resume) == 0

    straight, resumed = tmp_path / "straight" / "version_0", tmp_path / "resumed" / "version_0"
    assert sorted(p.name for p in (tmp_path / "resumed").iterdir()) == ["version_0"]  # same version folder
    a = torch.load(straight / "checkpoints" / "last.ckpt", map_location="cpu", weights_only=True)
    b = torch.load(resumed / "checkpoints" / "last.ckpt", map_location="cpu", weights_only=True)
    assert a["epoch"] == b["epoch"] == 1 and a["global_step"] == b["global_step"] > 0
    assert a["state_dict"].keys() == b["state_dict"].keys()
    for key, value in a["state_dict"].items():
        assert torch.equal(value, b["state_dict"][key]), key
    results_a = json.loads((straight / "test_results.json").read_text())
    results_b = json.loads((resumed / "test_results.json").read_text())
    assert results_a["metrics"] == results_b["metrics"]
    # the resumed run continued the first run's metrics.csv: both epochs, equal to the straight run's
    rows_a, rows_b = _val_rows(straight), _val_rows(resumed)
    assert [r["epoch"] for r in rows_b] == ["0", "1"]
    assert [r["val/loss"] for r in rows_a] == [r["val/loss"] for r in rows_b]


def _last(root: Path) -> dict:
    return torch.load(root / "version_0" / "checkpoints" / "last.ckpt", map_location="cpu", weights_only=True)


def test_a_mid_epoch_checkpoint_resumes_exactly(tiny_babel_root: Path, tmp_path: Path) -> None:
    # a second checkpoint callback writes every training step; resuming from one written inside the second
    # epoch must end where the run that wrote it ended (same batches, order and augmentations)
    steps = tmp_path / "steps"
    every_step = (
        "--trainer.callbacks+=lightning.pytorch.callbacks.ModelCheckpoint",
        f"--trainer.callbacks.dirpath={steps}", "--trainer.callbacks.every_n_train_steps=1",
        "--trainer.callbacks.save_top_k=-1", "--trainer.callbacks.filename={step}",
        "--test_after_fit", "false",
    )  # fmt: skip
    assert run_trainer_command(fit_args(tiny_babel_root, tmp_path, "straight", 2, *every_step)) == 0
    straight = _last(tmp_path / "straight")
    per_epoch = straight["global_step"] // 2
    assert per_epoch >= 3  # a checkpoint strictly inside the second epoch exists
    middle = steps / f"step={per_epoch + 1}.ckpt"
    saved = torch.load(middle, map_location="cpu", weights_only=True)
    position = saved["loops"]["fit_loop"]["state_dict"]["combined_loader"][0]
    assert position["fetched"] == 1  # the batches of this epoch trained on

    resume = fit_args(tiny_babel_root, tmp_path, "resumed", 2, "--test_after_fit", "false", "--ckpt_path")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        assert run_trainer_command([*resume, str(middle)]) == 0
    assert not [w for w in caught if "not resumable" in str(w.message)]
    resumed = _last(tmp_path / "resumed")
    assert resumed["global_step"] == straight["global_step"]
    for key, value in straight["state_dict"].items():
        assert torch.equal(value, resumed["state_dict"][key]), key


def test_last_ckpt_holds_the_latest_epoch_without_improvement(tiny_babel_root: Path, tmp_path: Path) -> None:
    # monitoring the epoch in "min" mode makes epoch 0 the only best: last.ckpt must still move on
    extra = ("--checkpoint.monitor", "epoch", "--checkpoint.mode", "min", "--test_after_fit", "false")
    assert run_trainer_command(fit_args(tiny_babel_root, tmp_path, "runs", 2, *extra)) == 0
    checkpoints = tmp_path / "runs" / "version_0" / "checkpoints"
    assert sorted(p.name for p in checkpoints.iterdir()) == ["best-epoch000.ckpt", "last.ckpt"]
    last = torch.load(checkpoints / "last.ckpt", map_location="cpu", weights_only=True)
    assert last["epoch"] == 1


def test_ckpt_path_last_without_a_run_fails(
    tiny_babel_root: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert run_trainer_command(fit_args(tiny_babel_root, tmp_path, "none", 1, "--ckpt_path", "last")) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no " in err[0] and "last.ckpt to resume" in err[0]
    assert not (tmp_path / "none").exists()


def test_sigterm_saves_the_state_exits_non_zero_and_resumes(tiny_babel_root: Path, tmp_path: Path) -> None:
    args = fit_args(tiny_babel_root, tmp_path, "runs", 1000, "--test_after_fit", "false")
    env = {**os.environ, "OMP_NUM_THREADS": "1", "HF_HUB_OFFLINE": "1", "PYTHONUNBUFFERED": "1"}
    proc = subprocess.Popen(
        [sys.executable, "-m", "sasi_zoo", *args], cwd=REPO, env=env, stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    last = tmp_path / "runs" / "version_0" / "checkpoints" / "last.ckpt"
    deadline = time.monotonic() + 300
    while not last.is_file() and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.2)
    assert proc.poll() is None, proc.stderr.read()
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 128 + signal.SIGTERM, err
    message = [line for line in err.splitlines() if line.startswith("interrupted by SIGTERM")]
    assert len(message) == 1 and f"state saved to {last}" in message[0], err
    assert message[0].endswith("--ckpt_path last") and "--trainer.max_epochs 1000" in message[0]

    saved = torch.load(last, map_location="cpu", weights_only=True)
    stopped_epoch, stopped_step = saved["epoch"], saved["global_step"]
    assert stopped_step > 0 and "preprocessing" in saved
    more = stopped_epoch + 2
    resume = fit_args(tiny_babel_root, tmp_path, "runs", more, "--test_after_fit=false", "--ckpt_path=last")
    assert run_trainer_command(resume) == 0
    final = torch.load(last, map_location="cpu", weights_only=True)
    assert final["epoch"] == more - 1 and final["global_step"] > stopped_step
    # wherever in the epoch the signal landed, the resumed run ends as one never stopped
    straight = fit_args(tiny_babel_root, tmp_path, "straight", more, "--test_after_fit=false")
    assert run_trainer_command(straight) == 0
    expected = _last(tmp_path / "straight")
    assert expected["global_step"] == final["global_step"]
    for key, value in expected["state_dict"].items():
        assert torch.equal(value, final["state_dict"][key]), key


def _nan_batch(x: torch.Tensor, n_sub: int = 3) -> dict[str, torch.Tensor]:
    x = x.clone()
    x[0, :, 0] = float("nan")  # one bad frame of one sample
    n, t = x.shape[0], x.shape[2]
    return {
        "x": x,
        "y": torch.zeros(n, dtype=torch.long),
        "sub_labels": torch.ones(n, n_sub, dtype=torch.long),
        "sub_mask": torch.ones(n, n_sub, dtype=torch.bool),
        "frame_labels": torch.ones(n, t, dtype=torch.long),
        "valid_len": torch.full((n,), t),
        "sid": torch.arange(n),
        "ratio": torch.ones(n),
    }


def _tasks() -> dict[str, tuple[object, torch.Tensor]]:
    from sasi_zoo.models import tiny_config
    from sasi_zoo.models.sasi import TINY_LABEL_MAPS
    from sasi_zoo.tasks import GAPTask, RecognitionTask, SASITask, SegmentationTask

    def args(name: str, *drop: str) -> dict:
        return {k: v for k, v in tiny_config(name).items() if k not in drop}

    n_sub = len(TINY_LABEL_MAPS["sub_actions"])
    sasi = SASITask(
        model_args=args("sasi_ctrgcn", "num_classes", "label_maps"), num_classes=4, in_channels=3,
        num_sub_actions=n_sub, max_sub_actions=3, label_maps=TINY_LABEL_MAPS,
        sub_action_source="ground_truth",
    )  # fmt: skip
    gap = GAPTask(
        model_args=args("gap_ctrgcn"), num_classes=4, in_channels=3,
        label_maps={"actions": ["walk", "run", "jump", "sit"]},
    )  # fmt: skip
    recognition = RecognitionTask(model_args=args("ctrgcn"), num_classes=4, in_channels=3)
    segmentation = SegmentationTask(
        model="fact", model_args=args("fact", "num_sub_actions", "max_sub_actions"), num_sub_actions=4,
        max_sub_actions=3, in_channels=3,
    )  # fmt: skip
    x = torch.randn(2, 3, 16, 25, 1)
    return {
        "recognition": (recognition, x),
        "sasi": (sasi, x),
        "gap": (gap, x),
        "segmentation": (segmentation, x),
    }


@pytest.mark.parametrize("kind", ["recognition", "sasi", "gap", "segmentation"])
def test_a_non_finite_loss_stops_training_and_names_the_term(
    kind: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    from sasi_zoo.tasks.recognition import NonFiniteLossError

    task, x = _tasks()[kind]
    task.train()
    batch = _nan_batch(x)
    if kind == "segmentation":  # FACT's matching rejects NaN input itself: make one loss term infinite
        batch["x"] = x
        forward_train = task.net.forward_train

        def infinite(*args: object) -> tuple:
            probs, losses = forward_train(*args)
            first = next(iter(losses))
            return probs, {**losses, first: losses[first] * float("inf")}

        monkeypatch.setattr(task.net, "forward_train", infinite)
    pattern = r"train loss is not finite at epoch 0, global step 0: loss_\w+=(nan|inf)"
    with pytest.raises(NonFiniteLossError, match=pattern):
        task.training_step(batch, 0)


def test_a_nan_loss_ends_the_command_with_one_line(
    tiny_babel_root: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    args = fit_args(tiny_babel_root, tmp_path, "runs", 2, "--model.init_args.lr", "1e30")
    assert run_trainer_command(args) == 1
    err = [line for line in capsys.readouterr().err.splitlines() if line.startswith("error:")]
    assert len(err) == 1 and "train loss is not finite at epoch 0, global step 1: loss_ce=nan" in err[0]
    assert not list((tmp_path / "runs").glob("version_*/test_results.json"))


def test_an_oracle_sasi_result_says_so() -> None:
    sasi, _ = _tasks()["sasi"]
    assert sasi.sub_action_provenance() == {
        "kind": "ground_truth", "oracle": True, "segmentation_accuracy": 1.0, "error_seed": 0,
    }  # fmt: skip
