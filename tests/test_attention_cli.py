"""``python -m sasi_zoo attention``: Fig. 4 attention maps written as PNG from a SASI checkpoint."""

from __future__ import annotations

from pathlib import Path

import lightning
import torch
import yaml

from sasi_zoo.cli.attention import main, match_slots, spans_of
from sasi_zoo.models import tiny_config


def test_spans_and_slot_matching_by_hand():
    frames = torch.tensor([0, 3, 3, 5, 5, 5, 3, 0, -100, -100])
    assert spans_of(frames) == [(3, 1, 3), (5, 3, 6), (3, 6, 7)]
    # slots 3, 9 (an injected error: no run), 5, 3
    assert match_slots([3, 9, 5, 3], spans_of(frames)) == [(1, 3), None, (3, 6), (6, 7)]
    # a repeated sub-action is one run of frame labels: both slots share it
    assert match_slots([5, 5, 3], spans_of(frames)) == [(3, 6), (3, 6), (6, 7)]


def test_attention_command_writes_pngs(tmp_path: Path):
    from sasi_zoo.data import BabelDataModule
    from sasi_zoo.data.synthetic.writer import write_synthetic_babel
    from sasi_zoo.tasks.sasi import SASITask

    write_synthetic_babel(tmp_path / "data", num_sequences=24, seed=0)
    data_args = {
        "root": str(tmp_path / "data"),
        "num_frames": 16,
        "merge_threshold": None,
        "cache_dir": str(tmp_path / "cache"),
        "batch_size": 4,
    }
    dm = BabelDataModule(**data_args)
    model_args = {
        k: v for k, v in tiny_config("sasi_ctrgcn").items() if k not in ("num_classes", "label_maps")
    }
    task = SASITask(
        model="sasi_ctrgcn",
        model_args=model_args,
        num_classes=dm.num_classes,
        in_channels=dm.in_channels,
        num_sub_actions=dm.num_sub_actions,
        max_sub_actions=dm.max_sub_actions,
        label_maps=dm.label_maps,
        sub_action_source="ground_truth",
    )
    run = tmp_path / "run"
    (run / "checkpoints").mkdir(parents=True)
    ckpt = run / "checkpoints" / "best.ckpt"
    torch.save(
        {
            "state_dict": task.state_dict(),
            "hyper_parameters": dict(task.hparams),
            "pytorch-lightning_version": lightning.__version__,
        },
        ckpt,
    )
    config = {"data": {"class_path": "sasi_zoo.data.BabelDataModule", "init_args": data_args}}
    (run / "config.yaml").write_text(yaml.safe_dump(config))

    out = tmp_path / "maps"
    assert (
        main(
            [
                "--checkpoint",
                str(ckpt),
                "--out",
                str(out),
                "--samples",
                "0",
                "1",
                "--ratio",
                "0.5",
                "--split",
                "train",
            ]
        )
        == 0
    )
    pngs = sorted(out.glob("attention_*.png"))
    assert len(pngs) == 2
    for png in pngs:
        data = png.read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 5000
