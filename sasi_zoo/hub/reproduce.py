"""Re-evaluate a model folder on a BABEL-format root: the numbers its card records, recomputed.

The folder's ``config.yaml`` (the recipe the run trained) gives the data settings; the DataModule is rebuilt
on ``root`` with them, its label maps must equal the folder's (else the numbers would not be comparable),
and the folder's module runs on every test loader exactly as the run's test loop did: a recognizer is
scored by top-1, a segmenter by the metrics of Table II (``action_acc`` is the paper's). Used by the test
that each shipped checkpoint reproduces its recorded top-1 (``tests/test_shipped_weights.py``) and by
``python -m sasi_zoo checkpoints --verify``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import torch
import yaml

from sasi_zoo.core.batch import IGNORE_INDEX
from sasi_zoo.hub.errors import ArtifactError


def data_settings(folder: str | Path) -> dict[str, Any]:
    """The ``data.init_args`` of the recipe stored in a model folder."""
    path = Path(folder) / "config.yaml"
    if not path.is_file():
        raise ArtifactError(f"{folder}: no config.yaml (the recipe the run trained), so its data is unknown")
    config = yaml.safe_load(path.read_text()) or {}
    return dict((config.get("data") or {}).get("init_args") or {})


@torch.inference_mode()
def evaluate_folder(
    folder: str | Path, root: str | Path, cache_dir: str | Path | None = None
) -> dict[str, Any]:
    """``{ratio_tag: {"top1": ...}}`` for a recognizer or ``{ratio_tag: {"action_acc": ..., ...}}`` for a
    segmenter, on the test split of ``root`` with the folder's data settings (fractions, as the runs'
    ``test_results.json``)."""
    from sasi_zoo.data import BabelDataModule
    from sasi_zoo.hub.sources import from_pretrained
    from sasi_zoo.inference.recognizer import is_segmenter
    from sasi_zoo.metrics.segmentation import SegmentationMetrics
    from sasi_zoo.models.sasi_pipeline import SASIPipeline
    from sasi_zoo.tasks.recognition import ratio_tag

    model = from_pretrained(str(folder)).eval()
    settings = {**data_settings(folder), "root": str(root), "synthesize_if_missing": False}
    settings.update(cache_dir=str(cache_dir) if cache_dir else None, num_workers=0)
    data = BabelDataModule(**settings)
    data.prepare_data()
    data.setup("test")
    stored = getattr(model, "label_maps", None)
    if stored is not None and dict(stored) != dict(data.label_maps):
        raise ArtifactError(
            f"{folder}: its label maps differ from those of {root}; the numbers would not compare"
        )
    segmenter = is_segmenter(model)
    results: dict[str, Any] = {}
    for ratio, loader in zip(data.test_ratios, data.test_dataloader()):
        seg_metrics, correct, total = SegmentationMetrics(), 0, 0
        for batch in loader:
            if segmenter:
                seg_metrics.update(model(batch["x"], batch["valid_len"]).argmax(-1), batch["frame_labels"])
                continue
            logits = (
                model(batch["x"], batch["valid_len"])
                if isinstance(model, SASIPipeline)
                else model(batch["x"])
            )
            keep = batch["y"] != IGNORE_INDEX
            correct += int((logits.argmax(1)[keep] == batch["y"][keep]).sum())
            total += int(keep.sum())
        if segmenter:
            results[ratio_tag(ratio)] = {k: float(v) for k, v in seg_metrics.compute().items()}
        else:
            results[ratio_tag(ratio)] = {"top1": correct / max(total, 1), "num_samples": total}
    return results
