"""Tiny training runs for the hub tests: a FACT segmenter checkpoint and a SASI run that uses it.

The checkpoints hold what a Lightning checkpoint holds for loading (``hyper_parameters`` and the task's
``state_dict``); the run folder has the ``config.yaml`` and ``test_results.json`` that ``fit`` writes.
"""

from __future__ import annotations

import json
from pathlib import Path

import torch

from sasi_zoo.models import tiny_config
from sasi_zoo.models.sasi import TINY_LABEL_MAPS

NUM_SUB = len(TINY_LABEL_MAPS["sub_actions"])
PREPROCESSING = {
    "layout": "ntu25",
    "fps": 30,
    "num_frames": 16,
    "use_timestamp": False,
    "centering": {"joint": 1, "frame": "first"},
    "or_policy": "pad",
    "label_cleansing": {"label_level": "proc_label", "num_classes": 4, "merge_threshold": None},
    "dataset": {"name": "tiny_babel", "fingerprint": "abc123", "num_sequences": 12},
}
METRICS = {
    "or25": {"top1": 0.25, "top5": 1.0, "top1_macro": 0.2, "num_samples": 8},
    "or50": {"top1": 0.5, "top5": 1.0, "top1_macro": 0.45, "num_samples": 8},
    "or75": {"top1": 0.625, "top5": 1.0, "top1_macro": 0.6, "num_samples": 8},
    "or100": {"top1": 0.75, "top5": 1.0, "top1_macro": 0.7, "num_samples": 8},
}


def save_task(task: torch.nn.Module, path: Path, **extra: object) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    torch.save({"hyper_parameters": dict(task.hparams), "state_dict": task.state_dict(), **extra}, path)
    return path


def segmenter_checkpoint(path: Path, model: str = "fact") -> Path:
    from sasi_zoo.tasks.segmentation import SegmentationTask

    torch.manual_seed(1)
    cfg = tiny_config(model)
    for key in ("num_sub_actions", "max_sub_actions", "in_channels"):
        cfg.pop(key, None)
    task = SegmentationTask(
        model=model, model_args=cfg, in_channels=3, num_sub_actions=NUM_SUB, max_sub_actions=3
    )
    return save_task(task, path)


def sasi_task(segmenter: Path | str, num_frames: int | None = None):  # noqa: ANN201 - a SASITask
    from sasi_zoo.tasks.sasi import SASITask

    torch.manual_seed(0)
    cfg = tiny_config("sasi_ctrgcn")
    return SASITask(
        model="sasi_ctrgcn",
        model_args={k: v for k, v in cfg.items() if k not in ("num_classes", "label_maps")},
        num_classes=len(TINY_LABEL_MAPS["actions"]),
        in_channels=3,
        num_sub_actions=NUM_SUB,
        max_sub_actions=3,
        label_maps=TINY_LABEL_MAPS,
        segmenter_checkpoint=str(segmenter),
        segmenter_num_frames=num_frames,
    ).eval()


def sasi_run(root: Path, num_frames: int | None = None):  # noqa: ANN201 - (run folder, task)
    """``root/runs/sasi_tiny/version_0`` with a best checkpoint, config.yaml and test_results.json."""
    seg = segmenter_checkpoint(root / "segmenter" / "checkpoints" / "best-epoch003.ckpt")
    task = sasi_task(seg, num_frames)
    run = root / "runs" / "sasi_tiny" / "version_0"
    ckpt = save_task(task, run / "checkpoints" / "best-epoch001.ckpt", preprocessing=PREPROCESSING)
    (run / "config.yaml").write_text(
        "model:\n  class_path: sasi_zoo.tasks.SASITask\n  init_args:\n    lr: 0.1\n"
    )
    results = {"model": "sasi_ctrgcn", "checkpoint": str(ckpt), "test_ratios": {}, "metrics": METRICS}
    results["test_ratios"] = {tag: int(tag[2:]) / 100 for tag in METRICS}
    (run / "test_results.json").write_text(json.dumps(results))
    return run, task


def sasi_inputs(task) -> tuple[torch.Tensor, torch.Tensor]:  # noqa: ANN001
    torch.manual_seed(3)
    x = torch.randn(3, 3, 16, 25, 1)
    valid_len = torch.tensor([16, 9, 4])
    x = x * (torch.arange(16) < valid_len[:, None]).float()[:, None, :, None, None]
    return x, valid_len


@torch.no_grad()
def task_logits(task, x: torch.Tensor, valid_len: torch.Tensor) -> torch.Tensor:  # noqa: ANN001
    """What the SASI task computes at evaluation: its segmenter source, then its network."""
    task.eval()
    sub = task.sub_actions({"x": x, "valid_len": valid_len})
    return task.net(x, sub["sub_labels"], sub["sub_mask"])
