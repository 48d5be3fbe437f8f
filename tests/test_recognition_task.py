"""RecognitionTask plumbing: the official per-epoch LR schedule, the optimiser, the loss hook, hparams."""

from __future__ import annotations

import lightning.pytorch as pl
import pytest
import torch
from torch import Tensor

from sasi_zoo.models import tiny_config
from sasi_zoo.tasks import RecognitionTask
from sasi_zoo.tasks.optim import lr_factor
from sasi_zoo.tasks.recognition import ratio_tag


def test_warmup_multistep_matches_the_official_rule() -> None:
    # CTR-GCN: lr = 0.1 (e + 1) / 5 for e < 5, then x0.1 from epoch 35 and x0.01 from epoch 55
    factor = lr_factor("multistep", warmup_epochs=5, milestones=[35, 55], gamma=0.1)
    expected = {0: 0.2, 1: 0.4, 4: 1.0, 5: 1.0, 34: 1.0, 35: 0.1, 54: 0.1, 55: 0.01, 64: 0.01}
    for epoch, value in expected.items():
        assert factor(epoch) == pytest.approx(value), epoch
    assert lr_factor("multistep", warmup_epochs=0, milestones=[10, 50])(0) == 1.0


def test_cosine_schedule() -> None:
    factor = lr_factor("cosine", warmup_epochs=2, max_epochs=12)
    assert factor(0) == pytest.approx(0.5) and factor(2) == pytest.approx(1.0)
    assert factor(7) == pytest.approx(0.5)  # half-way through the 10 post-warm-up epochs
    assert factor(11) == pytest.approx(0.5 * (1 + torch.cos(torch.tensor(0.9 * torch.pi)).item()))
    with pytest.raises(ValueError, match="max_epochs"):
        lr_factor("cosine", max_epochs=None)


def _task(**kwargs) -> RecognitionTask:
    return RecognitionTask("ctrgcn", tiny_config("ctrgcn"), num_classes=5, in_channels=4, **kwargs)


def test_optimiser_follows_hparams_and_the_scheduler_steps_per_epoch() -> None:
    task = _task(lr=0.2, weight_decay=1e-3, warmup_epochs=2, milestones=[3])
    task.trainer = pl.Trainer(max_epochs=5, logger=False, enable_checkpointing=False)
    config = task.configure_optimizers()
    opt, sched = config["optimizer"], config["lr_scheduler"]
    assert isinstance(opt, torch.optim.SGD) and config["lr_scheduler"]["interval"] == "epoch"
    group = opt.param_groups[0]
    assert group["nesterov"] and group["momentum"] == 0.9 and group["weight_decay"] == 1e-3
    assert len(group["params"]) == len(list(task.net.parameters()))
    lrs = []
    for _ in range(5):
        lrs.append(opt.param_groups[0]["lr"])
        opt.step()
        sched["scheduler"].step()
    assert lrs == pytest.approx([0.1, 0.2, 0.2, 0.02, 0.02])
    adamw = _task(optimizer="adamw", lr=1e-3)
    adamw.trainer = task.trainer
    assert isinstance(adamw.configure_optimizers()["optimizer"], torch.optim.AdamW)


def test_loss_is_the_sum_of_the_shared_step_terms() -> None:
    class TwoTerms(RecognitionTask):
        def shared_step(self, batch: dict[str, Tensor]) -> tuple[Tensor, dict[str, Tensor]]:
            logits, losses = super().shared_step(batch)
            return logits, {**losses, "extra": torch.tensor(2.5)}

    task = TwoTerms("ctrgcn", tiny_config("ctrgcn"), num_classes=5, in_channels=4)
    batch = {"x": torch.randn(2, 4, 16, 25, 1), "y": torch.tensor([1, 3])}
    logits, losses = task.shared_step(batch)
    assert logits.shape == (2, 5) and set(losses) == {"ce", "extra"}
    task.log = lambda *args, **kwargs: None  # no trainer attached
    _, loss = task._step(batch, "train")
    assert float(loss) == pytest.approx(float(losses["ce"]) + 2.5, rel=1e-4)


def test_hparams_keep_label_maps_and_refuse_duplicated_model_args() -> None:
    maps = {"actions": ["a", "b", "c", "d", "e"], "sub_actions": ["none", "x"]}
    task = _task(label_maps=maps, num_sub_actions=2, max_sub_actions=3)
    assert task.hparams.label_maps == maps and task.hparams.model == "ctrgcn"
    assert task.net.num_classes == 5 and task.net.in_channels == 4
    with pytest.raises(ValueError, match="num_classes"):
        RecognitionTask("ctrgcn", {"num_classes": 3}, num_classes=5)
    with pytest.raises(ValueError, match="train_min_ratio"):
        _task(train_min_ratio=0.0)


def test_ratio_tags() -> None:
    assert [ratio_tag(r) for r in (0.25, 0.5, 0.75, 1.0)] == ["or25", "or50", "or75", "or100"]


def test_random_observation_cut_zeroes_only_the_unobserved_tail() -> None:
    from sasi_zoo.core.batch import IGNORE_INDEX
    from sasi_zoo.tasks.recognition import random_observation_cut

    torch.manual_seed(0)
    x = torch.rand(64, 4, 20, 25, 1) + 1.0  # no zeros anywhere
    valid = torch.tensor([20, 10] * 32)
    x[1::2, :, 10:] = 0.0  # samples with 10 observed frames (already cut by the DataModule)
    batch = {"x": x, "valid_len": valid, "frame_labels": torch.zeros(64, 20, dtype=torch.long)}
    out = random_observation_cut(batch, min_ratio=0.5)
    assert torch.equal(batch["x"], x)  # the input batch is untouched
    kept = (out["x"] != 0).any(dim=(1, 3, 4)).sum(dim=1)  # observed frames per sample
    assert torch.equal(kept, out["valid_len"])
    assert torch.all(kept >= torch.ceil(0.5 * valid)) and torch.all(kept <= valid)
    assert len(set(kept[::2].tolist())) > 3  # the ratio really varies between samples
    for i in range(64):
        k = int(kept[i])
        assert torch.equal(out["x"][i, :, :k], x[i, :, :k])
        assert torch.all(out["frame_labels"][i, k:] == IGNORE_INDEX) and torch.all(
            out["frame_labels"][i, :k] == 0
        )


def test_cosine_step_schedule_matches_degcn_by_hand():
    # DeGCN: lr = 0.1 * (1 + cos(pi * (e - 5) / 60)) / 2 while that stays above 0.01, then 0.1 * 0.1^#{35, 60,
    # 75 <= e}. By hand: e = 52 -> (1 + cos(47 pi / 60)) / 2 = 0.11143; e = 53 -> 0.0994 < 0.1, so the
    # step rule gives 0.1 (one milestone passed); e = 60 -> 0.01; e = 75 -> 0.001; warm-up e = 0 -> 1/5.
    f = lr_factor("cosine_step", 5, [35, 60, 75], 0.1, 80, cosine_epochs=60, cosine_floor=0.1)
    assert f(0) == pytest.approx(0.2)
    assert f(5) == pytest.approx(1.0)
    assert f(52) == pytest.approx(0.11143, abs=1e-5)
    assert f(53) == pytest.approx(0.1)
    assert f(60) == pytest.approx(0.01)
    assert f(75) == pytest.approx(0.001)


def test_test_loop_logs_and_writes_one_metric_set_per_observation_ratio(tmp_path) -> None:
    """One test loader per ratio -> ``test/top1@or25`` ... logged, and the same numbers in the JSON."""
    import json

    torch.manual_seed(0)
    task = RecognitionTask("ctrgcn", tiny_config("ctrgcn"), num_classes=3, in_channels=4)

    def loader(ratio: float, n: int) -> torch.utils.data.DataLoader:
        y = torch.arange(n) % 3
        batch = {"x": torch.randn(n, 4, 16, 25, 1), "y": y, "ratio": torch.full((n,), ratio)}
        return torch.utils.data.DataLoader([batch], batch_size=None)

    trainer = pl.Trainer(
        default_root_dir=tmp_path,
        logger=False,
        enable_progress_bar=False,
        enable_model_summary=False,
        accelerator="cpu",
    )
    trainer.test(task, dataloaders=[loader(0.25, 4), loader(0.5, 6)], verbose=False)
    results = json.loads((tmp_path / "test_results.json").read_text())
    assert set(results["metrics"]) == {"or25", "or50"}
    assert [results["metrics"][t]["num_samples"] for t in ("or25", "or50")] == [4, 6]
    for tag in ("or25", "or50"):
        for name in ("top1", "top5", "top1_macro"):
            logged = float(trainer.callback_metrics[f"test/{name}@{tag}"])
            assert logged == pytest.approx(results["metrics"][tag][name])
