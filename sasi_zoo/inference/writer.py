"""``JsonlPredictionWriter``: what ``python -m sasi_zoo predict RECIPE.yaml`` predicts, written to disk.

A Lightning ``BasePredictionWriter`` (registered by ``SasiCLI`` for the ``predict`` subcommand unless the
recipe configures another writer). At the end of the prediction epoch it writes one JSON line per sample
of every dataloader (one per observation ratio): the task's ``predict_step`` fields as numbers and lists
(``sid``, ``ratio``, ``logits``, ``pred`` or the segmenter's ``sub_labels``, ``sub_mask``,
``frame_labels``), plus the class name ``pred_label`` when the task has label maps. The file is written
atomically to ``output`` (default ``<trainer.log_dir>/predictions.jsonl``).
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from lightning.pytorch import LightningModule, Trainer
from lightning.pytorch.callbacks import BasePredictionWriter
from torch import Tensor

from sasi_zoo.core.io import atomic_write_text

DEFAULT_NAME = "predictions.jsonl"


def batch_records(batch: dict[str, Any], actions: Sequence[str] | None = None) -> list[dict[str, Any]]:
    """Split one ``predict_step`` output ``{key: (B, ...) tensor}`` into ``B`` JSON-able records."""
    size = next(len(v) for v in batch.values() if isinstance(v, Tensor) and v.ndim)
    columns = {
        k: v.detach().cpu().tolist() if isinstance(v, Tensor) else [v] * size for k, v in batch.items()
    }
    records = [{k: col[i] for k, col in columns.items()} for i in range(size)]
    if actions:
        for r in records:
            if isinstance(r.get("pred"), int):
                r["pred_label"] = actions[r["pred"]]
    return records


class JsonlPredictionWriter(BasePredictionWriter):
    """See the module docstring; ``output`` is the file to write (None: in the run's log folder)."""

    def __init__(self, output: str | None = None) -> None:
        super().__init__(write_interval="epoch")
        self.output = output

    def path(self, trainer: Trainer) -> Path:
        if self.output:
            return Path(self.output)
        return Path(trainer.log_dir or trainer.default_root_dir) / DEFAULT_NAME

    def write_on_epoch_end(
        self, trainer: Trainer, pl_module: LightningModule, predictions: Sequence[Any], batch_indices: Any
    ) -> None:
        if not trainer.is_global_zero:
            return
        loaders = predictions if predictions and isinstance(predictions[0], list) else [predictions]
        label_maps = getattr(pl_module, "hparams", {}).get("label_maps") or {}
        records = [
            {"dataloader": i, **r}
            for i, batches in enumerate(loaders)
            for batch in batches
            for r in batch_records(batch, label_maps.get("actions"))
        ]
        path = atomic_write_text(self.path(trainer), "".join(json.dumps(r) + "\n" for r in records))
        print(f"wrote {len(records)} predictions to {path}")
