"""``RecognitionTask``: the thin LightningModule around any registered recognition network.

The network (``self.net``) is a plain ``nn.Module`` built by ``create_model(model, **model_args)`` with the
DataModule's ``num_classes`` and ``in_channels``; everything the task adds is training plumbing:

* ``shared_step(batch) -> (logits, {name: loss})``: the one hook subclasses (SASI, GAP) override; by
  default ``self.net.forward_train(x, y, label_smoothing)``. The loss is the sum of the dict; every term is
  logged as ``<stage>/loss_<name>``.
* the metric set of ``sasi_zoo.metrics.recognition_metrics`` on train, val and on every test loader: the
  DataModule gives one test loader per observation ratio, logged as ``test/top1@or25`` and so on, and a
  test run writes ``<log_dir>/test_results.json``.
* SGD (Nesterov) or AdamW with the official per-epoch warm-up + multi-step (or cosine) schedule.

``save_hyperparameters()`` stores every argument, the label maps included, so that
``RecognitionTask.load_from_checkpoint(path)`` rebuilds the same network.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import lightning.pytorch as pl
import torch
from lightning.pytorch.utilities import rank_zero_info
from torch import Tensor, nn

import sasi_zoo
from sasi_zoo.core.batch import IGNORE_INDEX
from sasi_zoo.core.io import atomic_write_json
from sasi_zoo.core.provenance import git_commit
from sasi_zoo.metrics import recognition_metrics
from sasi_zoo.models.backbones.base import count_parameters
from sasi_zoo.models.registry import create_model
from sasi_zoo.tasks.optim import OptimizerName, ScheduleName, build_optimizer, lr_factor

LINKED_ARGS = ("num_classes", "in_channels", "num_sub_actions", "max_sub_actions", "label_maps")
RESULTS_FILENAME = "test_results.json"


def ratio_tag(ratio: float) -> str:
    """``0.25 -> "or25"``: the suffix of the per-ratio metric names and result keys."""
    return f"or{round(float(ratio) * 100)}"


class NonFiniteLossError(FloatingPointError):
    """A loss term became NaN or infinite: the run stops instead of training on it."""


def check_finite_losses(losses: dict[str, Tensor], stage: str, task: pl.LightningModule) -> None:
    """Raise :class:`NonFiniteLossError` naming the stage, epoch, step and every non-finite loss term."""
    bad = [name for name, value in losses.items() if not bool(torch.isfinite(value.detach()).all())]
    if bad:
        values = ", ".join(f"loss_{name}={float(losses[name].detach().float().mean())}" for name in bad)
        raise NonFiniteLossError(
            f"{stage} loss is not finite at epoch {task.current_epoch}, global step {task.global_step}: "
            f"{values} (check the input data for inf/NaN joints, or lower the learning rate)"
        )


def run_provenance(task: pl.LightningModule) -> dict[str, Any]:
    """What a result depends on besides the weights: the data settings (``datamodule.preprocessing``) and
    dataset fingerprint, seed, sasi_zoo version and git commit, time, and whether the weights were trained (a
    checkpoint loaded, or the fit of this process)."""
    preprocessing = getattr(getattr(task.trainer, "datamodule", None), "preprocessing", None)
    seed = os.environ.get("PL_GLOBAL_SEED")
    return {
        "trained": bool(task.trainer.ckpt_path) or task.trainer.global_step > 0,
        "data": preprocessing,
        "dataset_fingerprint": (preprocessing or {}).get("dataset", {}).get("fingerprint"),
        "seed": int(seed) if seed is not None else None,
        "sasi_zoo_version": sasi_zoo.__version__,
        "git_commit": git_commit(),
        "time": datetime.now(timezone.utc).isoformat(timespec="seconds"),
    }


def write_test_results(
    task: pl.LightningModule, results: dict[str, dict[str, float]], summary: str, **extra: Any
) -> Path:
    """Write a task's per-ratio test metrics (and what produced them) as ``test_results.json`` in
    ``task.results_dir``, atomically, and log ``summary`` (the task's table of ``results``)."""
    log_dir = task.results_dir
    payload = {
        "model": task.hparams.model,
        "model_args": dict(task.hparams.model_args or {}),
        "task": type(task).__name__,
        "num_parameters": count_parameters(task.net),
        **extra,
        "checkpoint": str(task.trainer.ckpt_path) if task.trainer.ckpt_path else None,
        **run_provenance(task),
        "test_ratios": {tag: task._test_ratio_of[tag] for tag in results},
        "metrics": results,
    }
    path = atomic_write_json(log_dir / RESULTS_FILENAME, payload)
    rank_zero_info(summary + f"\nresults written to {path}")
    return path


class RecognitionTask(pl.LightningModule):
    """Train, validate and test a registered network on holistic action labels.

    Args:
        model: registered network name (``sasi_zoo.list_models()``).
        model_args: builder keyword arguments other than ``num_classes`` and ``in_channels``.
        num_classes, in_channels, num_sub_actions, max_sub_actions, label_maps: linked from the DataModule
            by the CLI; this task uses the first two and stores the label maps with the checkpoint.
        optimizer: ``"sgd"`` (momentum, Nesterov) or ``"adamw"``.
        lr, momentum, nesterov, weight_decay: optimiser settings (CTR-GCN's official values by default).
        lr_schedule: ``"multistep"`` (warm-up then ``lr_gamma`` at each of ``milestones``), ``"cosine"``
            (warm-up then a half-cosine to 0 at ``trainer.max_epochs``) or ``"cosine_step"``; the LR is set
            once per epoch.
        warmup_epochs: linear warm-up epochs (``lr * (e + 1) / warmup_epochs``); 0 for none.
        cosine_epochs, cosine_floor: ``"cosine_step"`` only (DeGCN's hybrid: a half-cosine over
            ``cosine_epochs`` while the factor stays above ``cosine_floor``, then ``milestones``).
        label_smoothing: passed to the network's ``forward_train``.
        train_min_ratio: below 1, every training sample is cut at an observation ratio drawn from
            ``U(train_min_ratio, 1)`` of its observed frames (later frames zeroed, as the DataModule's
            ``"pad"`` policy does): observation-ratio augmentation for motion-only models (off in the
            paper's recipes; ``sub_labels`` are not cut, so tasks that read them must keep it at 1).
    """

    def __init__(
        self,
        model: str = "ctrgcn",
        model_args: dict[str, Any] | None = None,
        num_classes: int = 60,
        in_channels: int = 3,
        num_sub_actions: int = 1,
        max_sub_actions: int = 1,
        label_maps: dict[str, list[str]] | None = None,
        optimizer: OptimizerName = "sgd",
        lr: float = 0.1,
        momentum: float = 0.9,
        nesterov: bool = True,
        weight_decay: float = 4e-4,
        lr_schedule: ScheduleName = "multistep",
        warmup_epochs: int = 5,
        milestones: Sequence[int] = (35, 55),
        lr_gamma: float = 0.1,
        cosine_epochs: int | None = None,
        cosine_floor: float = 0.1,
        label_smoothing: float = 0.0,
        train_min_ratio: float = 1.0,
    ) -> None:
        super().__init__()
        self.save_hyperparameters()
        clash = sorted(set(model_args or {}) & {"num_classes", "in_channels"})
        if clash:
            raise ValueError(
                f"model_args sets {clash}: these come from the data (data.num_classes, data.use_timestamp) "
                "or the task's own num_classes / in_channels; remove them from model_args"
            )
        if not 0.0 < train_min_ratio <= 1.0:
            raise ValueError(f"train_min_ratio must be in (0, 1], got {train_min_ratio}")
        self.net = self.build_net()
        self.train_metrics = recognition_metrics(num_classes, prefix="train/")
        self.val_metrics = recognition_metrics(num_classes, prefix="val/")
        self.test_metrics = nn.ModuleDict()

    # --- network -----------------------------------------------------------------------------------------
    def build_net(self) -> nn.Module:
        """The plain network; subclasses that wrap a backbone (SASI, GAP) override this."""
        hp = self.hparams
        return create_model(
            hp.model, num_classes=hp.num_classes, in_channels=hp.in_channels, **(hp.model_args or {})
        )

    def forward(self, x: Tensor) -> Tensor:
        return self.net(x)

    def shared_step(self, batch: dict[str, Tensor]) -> tuple[Tensor, dict[str, Tensor]]:
        """Logits and every weighted loss term of one batch (in the zoo's batch format)."""
        return self.net.forward_train(batch["x"], batch["y"], self.hparams.label_smoothing)

    def _step(self, batch: dict[str, Tensor], stage: str) -> tuple[Tensor, Tensor]:
        logits, losses = self.shared_step(batch)
        check_finite_losses(losses, stage, self)
        loss = torch.stack(list(losses.values())).sum()
        n = batch["y"].shape[0]
        on_step = stage == "train"
        for name, value in losses.items():
            self.log(f"{stage}/loss_{name}", value, on_step=False, on_epoch=True, batch_size=n)
        self.log(f"{stage}/loss", loss, on_step=on_step, on_epoch=True, prog_bar=True, batch_size=n)
        return logits, loss

    # --- train / val -------------------------------------------------------------------------------------
    def training_step(self, batch: dict[str, Tensor], batch_idx: int) -> Tensor:
        if self.hparams.train_min_ratio < 1.0:
            batch = random_observation_cut(batch, self.hparams.train_min_ratio)
        logits, loss = self._step(batch, "train")
        self.train_metrics.update(logits.detach(), batch["y"])
        self.log_dict(self.train_metrics, on_step=False, on_epoch=True)
        return loss

    def validation_step(self, batch: dict[str, Tensor], batch_idx: int) -> None:
        logits, _ = self._step(batch, "val")
        self.val_metrics.update(logits, batch["y"])
        self.log_dict(self.val_metrics, on_step=False, on_epoch=True, prog_bar=True)

    # --- test at every observation ratio -----------------------------------------------------------------
    def _test_ratios(self) -> list[float] | None:
        datamodule = getattr(self.trainer, "datamodule", None)
        ratios = getattr(datamodule, "test_ratios", None)
        return [float(r) for r in ratios] if ratios is not None else None

    def on_test_epoch_start(self) -> None:
        self.test_metrics = nn.ModuleDict()
        self._test_ratio_of: dict[str, float] = {}
        # trainer.log_dir is a collective under DDP: every rank asks here, only rank 0 writes the results
        self.results_dir = Path(self.trainer.log_dir or self.trainer.default_root_dir)

    def test_step(self, batch: dict[str, Tensor], batch_idx: int, dataloader_idx: int = 0) -> None:
        ratios = self._test_ratios()
        ratio = ratios[dataloader_idx] if ratios is not None else float(batch["ratio"][0])
        tag = ratio_tag(ratio)
        if tag not in self.test_metrics:
            self.test_metrics[tag] = recognition_metrics(self.hparams.num_classes).to(self.device)
            self._test_ratio_of[tag] = ratio
        logits, _ = self.shared_step(batch)
        self.test_metrics[tag].update(logits, batch["y"])
        for name, metric in self.test_metrics[tag].items():
            # metrics created during the test loop: tell Lightning where each lives
            attribute = f"test_metrics.{tag}.{name}"
            self.log(f"test/{name}@{tag}", metric, metric_attribute=attribute, add_dataloader_idx=False)

    def on_test_epoch_end(self) -> None:
        results: dict[str, dict[str, float]] = {}
        for tag, metrics in self.test_metrics.items():
            values = {name: float(metric.compute()) for name, metric in metrics.items()}
            with metrics["top1_macro"].sync_context():  # the sum over every rank under DDP
                values["num_samples"] = int(metrics["top1_macro"].support.sum())
            results[tag] = values
        if self.trainer.is_global_zero:
            self._write_results(results)

    def _write_results(self, results: dict[str, dict[str, float]]) -> None:
        write_test_results(self, results, format_results(results), num_classes=self.hparams.num_classes)

    # --- predict -----------------------------------------------------------------------------------------
    def predict_step(
        self, batch: dict[str, Tensor], batch_idx: int, dataloader_idx: int = 0
    ) -> dict[str, Tensor]:
        logits = self(batch["x"])
        return {"sid": batch["sid"], "ratio": batch["ratio"], "logits": logits, "pred": logits.argmax(dim=1)}

    # --- optimisation ------------------------------------------------------------------------------------
    def param_groups(self) -> list[dict[str, Any]]:
        """Parameter groups for the optimiser (one group of every trainable parameter); subclasses may give
        groups their own ``lr`` (the schedule scales each group's LR by the same factor). A network with
        per-parameter weight decay in its official recipe (Shift-GCN) provides ``weight_decay_groups``."""
        groups = getattr(self.net, "weight_decay_groups", None)
        if callable(groups):
            return groups(self.hparams.weight_decay)
        return [{"params": [p for p in self.parameters() if p.requires_grad]}]

    def configure_optimizers(self) -> dict[str, Any]:
        hp = self.hparams
        optimizer = build_optimizer(
            self.param_groups(), hp.optimizer, hp.lr, hp.momentum, hp.nesterov, hp.weight_decay
        )
        factor = lr_factor(
            hp.lr_schedule,
            hp.warmup_epochs,
            hp.milestones,
            hp.lr_gamma,
            self.trainer.max_epochs,
            hp.cosine_epochs,
            hp.cosine_floor,
        )
        scheduler = torch.optim.lr_scheduler.LambdaLR(optimizer, factor)
        return {"optimizer": optimizer, "lr_scheduler": {"scheduler": scheduler, "interval": "epoch"}}


def lr_ratio_groups(task: pl.LightningModule, module: nn.Module, ratio: float) -> list[dict[str, Any]]:
    """Two parameter groups of ``task``'s trainable parameters: those of ``module`` (a text encoder) at
    ``ratio * lr``, the rest at the task's ``lr`` (SASI's and GAP's ``text_lr_ratio``)."""
    own = {id(p) for p in module.parameters()}
    trainable = [p for p in task.parameters() if p.requires_grad]
    return [
        {"params": [p for p in trainable if id(p) not in own]},
        {"params": [p for p in trainable if id(p) in own], "lr": task.hparams.lr * ratio},
    ]


def random_observation_cut(batch: dict[str, Tensor], min_ratio: float) -> dict[str, Tensor]:
    """Keep the first ``ceil(r * valid_len)`` frames of each sample, ``r ~ U(min_ratio, 1)``; zero the rest
    (``frame_labels`` there become ``IGNORE_INDEX``). Returns a new batch; the input is not modified."""
    x, valid = batch["x"], batch["valid_len"]
    r = torch.empty(valid.shape, device=x.device).uniform_(min_ratio, 1.0)
    keep = torch.ceil(r * valid).long().clamp(min=1)
    observed = torch.arange(x.shape[2], device=x.device)[None] < keep[:, None]  # (N, T)
    out = {
        **batch,
        "x": x * observed[:, None, :, None, None].to(x.dtype),
        "valid_len": torch.minimum(keep, valid),
    }
    if "frame_labels" in batch:
        out["frame_labels"] = batch["frame_labels"].masked_fill(~observed, IGNORE_INDEX)
    return out


def format_results(results: dict[str, dict[str, float]]) -> str:
    """A small table of the per-ratio test metrics, in percent."""
    lines = [f"{'observation ratio':<18}{'top-1':>8}{'top-5':>8}{'top-1 macro':>13}{'samples':>9}"]
    for tag, v in results.items():
        lines.append(
            f"{tag:<18}{100 * v['top1']:>8.2f}{100 * v['top5']:>8.2f}{100 * v['top1_macro']:>13.2f}"
            f"{v['num_samples']:>9d}"
        )
    return "\n".join(lines)
