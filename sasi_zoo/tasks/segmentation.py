"""``SegmentationTask``: train the sub-action segmenter (FACT, or the ``framewise`` baseline) on the
shared DataModule, and ``load_segmenter`` to reuse it frozen in SASI.

The network sees only the observed prefix of each sample (``valid_len``) in training, validation and
test. Metrics are :class:`sasi_zoo.metrics.segmentation.SegmentationMetrics` (Edit, F1@{10,25,50},
frame accuracy, per-action accuracy of SASI Table II, "none" as background): on validation as
``val/<name>`` (checkpoint selection: ``val/f1_50``, FACT's criterion, on the hold-out instead of the
official code's test set), on every test loader (one per observation ratio) as ``test/<name>@or25`` ...,
and a test run writes ``<log_dir>/test_results.json`` in the layout of the recognition task.

Optimiser: FACT's Adam (lr 1e-4, no weight decay); ``lr_decay_epoch`` sets the LR to ``0.1 * lr`` from
that epoch on (FACT's ``lr_decay``: one effective step). Gradient clipping (FACT: 10) is the trainer's
``gradient_clip_val``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import lightning.pytorch as pl
import torch
from torch import Tensor, nn

from sasi_zoo.core.batch import IGNORE_INDEX
from sasi_zoo.metrics.segmentation import SegmentationMetrics
from sasi_zoo.models.registry import create_model
from sasi_zoo.tasks.recognition import check_finite_losses, ratio_tag, write_test_results

FROM_DATA = ("num_sub_actions", "max_sub_actions", "in_channels")
METRIC_NAMES = ("edit", "f1_10", "f1_25", "f1_50", "frame_acc", "action_acc")


def build_segmenter(hparams: dict[str, Any]) -> nn.Module:
    """The network of a :class:`SegmentationTask` from its hyper-parameters (also for ``load_segmenter``)."""
    model_args = dict(hparams.get("model_args") or {})
    clash = sorted(set(model_args) & set(FROM_DATA))
    if clash:
        raise ValueError(
            f"model_args sets {clash}: these come from the data (linked from the DataModule); remove them"
        )
    return create_model(hparams["model"], **{k: hparams[k] for k in FROM_DATA}, **model_args)


def segmented_samples(batch: dict[str, Tensor]) -> dict[str, Tensor] | None:
    """The samples of ``batch`` with a known segmentation (None when there is none). A sequence without
    BABEL ``frame_ann`` has every frame ``IGNORE_INDEX`` (``docs/data.md``): it trains no segmenter."""
    observed = torch.arange(batch["frame_labels"].shape[1], device=batch["valid_len"].device)
    observed = observed[None, :] < batch["valid_len"][:, None]
    keep = ((batch["frame_labels"] != IGNORE_INDEX) & observed).any(dim=1)
    if bool(keep.all()):
        return batch
    if not bool(keep.any()):
        return None
    rows = keep.shape
    return {k: v[keep] if isinstance(v, Tensor) and v.shape[:1] == rows else v for k, v in batch.items()}


class SegmentationTask(pl.LightningModule):
    """Sub-action segmentation on the zoo's batches (keys ``x``, ``valid_len``, ``frame_labels``).

    Args:
        model: registered segmenter (``"fact"`` or ``"framewise"``).
        model_args: builder keyword arguments other than the linked ``num_sub_actions``,
            ``max_sub_actions`` and ``in_channels``.
        num_classes, in_channels, num_sub_actions, max_sub_actions, label_maps: linked from the DataModule;
            ``num_classes`` (holistic actions) is unused; the label maps are stored with the checkpoint.
        lr, weight_decay: Adam settings (FACT: 1e-4, 0).
        lr_decay_epoch: epoch from which the LR is ``0.1 * lr`` (None: constant).
    """

    def __init__(
        self,
        model: str = "fact",
        model_args: dict[str, Any] | None = None,
        num_classes: int = 1,
        in_channels: int = 4,
        num_sub_actions: int = 2,
        max_sub_actions: int = 1,
        label_maps: dict[str, list[str]] | None = None,
        lr: float = 1e-4,
        weight_decay: float = 0.0,
        lr_decay_epoch: int | None = None,
    ) -> None:
        super().__init__()
        self.save_hyperparameters()
        self.net = build_segmenter(dict(self.hparams))
        self.val_metrics = SegmentationMetrics()
        self.test_metrics = nn.ModuleDict()

    def forward(self, x: Tensor, valid_len: Tensor) -> Tensor:
        return self.net(x, valid_len)

    def _step(self, batch: dict[str, Tensor], stage: str) -> tuple[Tensor, Tensor]:
        probs, losses = self.net.forward_train(batch["x"], batch["valid_len"], batch["frame_labels"])
        check_finite_losses(losses, stage, self)
        loss = torch.stack(list(losses.values())).sum()
        n = batch["x"].shape[0]
        for name, value in losses.items():
            self.log(f"{stage}/loss_{name}", value, on_step=False, on_epoch=True, batch_size=n)
        self.log(f"{stage}/loss", loss, on_step=stage == "train", on_epoch=True, prog_bar=True, batch_size=n)
        return probs, loss

    def training_step(self, batch: dict[str, Tensor], batch_idx: int) -> Tensor | None:
        batch = segmented_samples(batch)
        return None if batch is None else self._step(batch, "train")[1]

    def validation_step(self, batch: dict[str, Tensor], batch_idx: int) -> None:
        batch = segmented_samples(batch)
        if batch is None:
            return
        probs, _ = self._step(batch, "val")
        self.val_metrics.update(probs.argmax(-1), batch["frame_labels"])

    def on_validation_epoch_end(self) -> None:
        values = self.val_metrics.compute()
        self.val_metrics.reset()
        for name in METRIC_NAMES:
            self.log(f"val/{name}", values[name], prog_bar=name in ("edit", "f1_50"))

    # --- test at every observation ratio -----------------------------------------------------------------
    def on_test_epoch_start(self) -> None:
        self.test_metrics = nn.ModuleDict()
        self._test_ratio_of: dict[str, float] = {}
        # trainer.log_dir is a collective under DDP: every rank asks here, only rank 0 writes the results
        self.results_dir = Path(self.trainer.log_dir or self.trainer.default_root_dir)

    def test_step(self, batch: dict[str, Tensor], batch_idx: int, dataloader_idx: int = 0) -> None:
        ratios = getattr(getattr(self.trainer, "datamodule", None), "test_ratios", None)
        ratio = float(ratios[dataloader_idx]) if ratios is not None else float(batch["ratio"][0])
        tag = ratio_tag(ratio)
        if tag not in self.test_metrics:
            self.test_metrics[tag] = SegmentationMetrics().to(self.device)
            self._test_ratio_of[tag] = ratio
        probs = self(batch["x"], batch["valid_len"])
        self.test_metrics[tag].update(probs.argmax(-1), batch["frame_labels"])

    def on_test_epoch_end(self) -> None:
        results: dict[str, dict[str, float]] = {}
        for tag, metric in self.test_metrics.items():
            values = {name: float(v) for name, v in metric.compute().items()}
            for name in METRIC_NAMES:
                self.log(f"test/{name}@{tag}", values[name])
            with metric.sync_context():  # the sum over every rank under DDP
                values["num_samples"] = int(metric.num_seqs)
            results[tag] = values
        if self.trainer.is_global_zero:
            self._write_results(results)

    def _write_results(self, results: dict[str, dict[str, float]]) -> None:
        write_test_results(
            self,
            results,
            format_results(results),
            num_sub_actions=self.hparams.num_sub_actions,
            max_sub_actions=self.hparams.max_sub_actions,
        )

    # --- predict -----------------------------------------------------------------------------------------
    def predict_step(
        self, batch: dict[str, Tensor], batch_idx: int, dataloader_idx: int = 0
    ) -> dict[str, Tensor]:
        out = self.net.predict_sub_actions(batch["x"], batch["valid_len"])
        return {"sid": batch["sid"], "ratio": batch["ratio"], **out}

    def configure_optimizers(self) -> dict[str, Any]:
        hp = self.hparams
        optimizer = torch.optim.Adam(self.net.parameters(), lr=hp.lr, weight_decay=hp.weight_decay)
        decay = hp.lr_decay_epoch

        def factor(epoch: int) -> float:
            return 0.1 if decay is not None and epoch >= decay else 1.0

        scheduler = torch.optim.lr_scheduler.LambdaLR(optimizer, factor)
        return {"optimizer": optimizer, "lr_scheduler": {"scheduler": scheduler, "interval": "epoch"}}


def format_results(results: dict[str, dict[str, float]]) -> str:
    """A small table of the per-ratio test metrics (Edit and F1 in [0, 100], accuracies in percent)."""
    lines = [f"{'ratio':<7}{'edit':>7}{'F1@10':>7}{'F1@25':>7}{'F1@50':>7}{'frame':>7}{'action':>8}{'n':>6}"]
    for tag, v in results.items():
        lines.append(
            f"{tag:<7}{v['edit']:>7.2f}{v['f1_10']:>7.2f}{v['f1_25']:>7.2f}{v['f1_50']:>7.2f}"
            f"{100 * v['frame_acc']:>7.2f}{100 * v['action_acc']:>8.2f}{v['num_samples']:>6d}"
        )
    return "\n".join(lines)


def load_segmenter(checkpoint_path: str | Path) -> nn.Module:
    """The frozen network of a :class:`SegmentationTask` checkpoint (read with ``weights_only=True``: a
    crafted pickle is refused, nothing in it runs) or of a segmenter model folder (``config.json`` +
    ``model.safetensors``): rebuilt from the stored hyper-parameters, weights loaded strictly, eval mode,
    ``requires_grad=False``."""
    from sasi_zoo.hub.safe_load import load_checkpoint

    path = Path(checkpoint_path)
    if path.is_dir() and (path / "config.json").is_file():
        from sasi_zoo.hub.artifact import read_artifact

        net = read_artifact(path)
    elif not path.is_file():
        raise FileNotFoundError(
            f"segmenter checkpoint {path} does not exist (train one with recipes/segmenter/)"
        )
    else:
        ckpt = load_checkpoint(path)
        hparams = ckpt.get("hyper_parameters") or {}
        if "model" not in hparams or "num_sub_actions" not in hparams:
            raise ValueError(
                f"{path} is not a SegmentationTask checkpoint (its hyper_parameters lack "
                "model/num_sub_actions)"
            )
        net = build_segmenter(hparams)
        state = {k[len("net.") :]: v for k, v in ckpt["state_dict"].items() if k.startswith("net.")}
        net.load_state_dict(state, strict=True)
    if not hasattr(net, "predict_sub_actions"):
        raise ValueError(f"{path} holds a {type(net).__name__}, not a sub-action segmenter (fact, framewise)")
    net.eval()
    for p in net.parameters():
        p.requires_grad_(False)
    return net
