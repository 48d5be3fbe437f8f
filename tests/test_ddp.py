"""Distributed training on CPU (gloo, 2 processes): metrics synchronised across ranks, a recipe unchanged."""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
from pathlib import Path

import pytest
import torch
import torch.distributed as dist
import torch.multiprocessing as mp

from sasi_zoo.__main__ import run_trainer_command
from sasi_zoo.metrics import ClassBalancedAccuracy, SegmentationMetrics

REPO = Path(__file__).resolve().parents[1]
TINY_NET = '{"base_channels": 8, "stage_blocks": [1, 1, 1]}'


def _data() -> dict[str, torch.Tensor]:
    g = torch.Generator().manual_seed(0)
    target = torch.tensor([0, 0, 0, 1, 1, 2, 0, 1, 3, 3])  # class 2 has one sample: its rank matters
    frames = torch.randint(0, 4, (6, 20), generator=g)
    return {
        "logits": torch.randn(10, 4, generator=g),
        "target": target,
        "frame_pred": torch.where(torch.rand(6, 20, generator=g) < 0.7, frames, (frames + 1) % 4),
        "frame_target": frames,
    }


def _scores(logits, target, frame_pred, frame_target) -> dict[str, float]:  # noqa: ANN001
    macro, seg = ClassBalancedAccuracy(4), SegmentationMetrics()
    macro.update(logits, target)
    seg.update(frame_pred, frame_target)
    out = {"top1_macro": float(macro.compute()), **{k: float(v) for k, v in seg.compute().items()}}
    with macro.sync_context(), seg.sync_context():
        out["num_samples"] = int(macro.support.sum())
        out["num_seqs"] = int(seg.num_seqs)
    return out


def _worker(rank: int, port: int, out: str) -> None:
    dist.init_process_group("gloo", init_method=f"tcp://127.0.0.1:{port}", rank=rank, world_size=2)
    data = _data()
    # uneven shards (7 + 3 samples, 4 + 2 sequences): sums, not means of per-rank scores, must come out
    cut, seq_cut = (slice(0, 7), slice(0, 4)) if rank == 0 else (slice(7, 10), slice(4, 6))
    scores = _scores(
        data["logits"][cut], data["target"][cut], data["frame_pred"][seq_cut], data["frame_target"][seq_cut]
    )
    Path(out, f"rank{rank}.json").write_text(json.dumps(scores))
    dist.destroy_process_group()


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_metric_states_are_summed_across_ranks(tmp_path: Path) -> None:
    # fork: the workers reuse this process's imports (a spawned interpreter would import torch again)
    mp.start_processes(_worker, args=(_free_port(), str(tmp_path)), nprocs=2, join=True, start_method="fork")
    data = _data()
    single = _scores(data["logits"], data["target"], data["frame_pred"], data["frame_target"])
    assert single["num_samples"] == 10 and single["num_seqs"] == 6
    for rank in (0, 1):
        assert json.loads((tmp_path / f"rank{rank}.json").read_text()) == pytest.approx(single, abs=1e-6)


def test_a_recipe_trains_under_ddp_and_evaluates_like_one_process(
    tiny_babel_root: Path, tmp_path: Path
) -> None:
    common = [
        str(REPO / "recipes" / "quickstart.yaml"), "--data.root", str(tiny_babel_root),
        "--data.cache_dir", str(tmp_path / "cache"), "--data.merge_threshold", "null",
        "--data.num_frames", "16", "--data.eval_batch_size", "2", "--trainer.accelerator", "cpu",
        "--trainer.enable_progress_bar", "false", "--trainer.enable_model_summary", "false",
        "--model.init_args.model_args", TINY_NET,
    ]  # fmt: skip
    ddp = ["--trainer.strategy", "ddp", "--trainer.devices", "2", "--data.batch_size", "2"]  # global batch 4
    env = {**os.environ, "OMP_NUM_THREADS": "1", "HF_HUB_OFFLINE": "1"}
    fit = [sys.executable, "-m", "sasi_zoo", "fit", *common, *ddp, "--trainer.max_epochs", "1",
           "--trainer.default_root_dir", str(tmp_path / "ddp")]  # fmt: skip
    done = subprocess.run(fit, cwd=REPO, env=env, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]
    distributed = json.loads((tmp_path / "ddp" / "version_0" / "test_results.json").read_text())

    one = ["test", *common, "--trainer.devices", "1", "--trainer.default_root_dir", str(tmp_path / "one")]
    assert run_trainer_command([*one, "--ckpt_path", distributed["checkpoint"]]) == 0
    single = json.loads((tmp_path / "one" / "version_0" / "test_results.json").read_text())
    assert {tag: v["num_samples"] for tag, v in distributed["metrics"].items()} == dict.fromkeys(
        ("or25", "or50", "or75", "or100"), 6
    )  # every test sequence counted once, over both ranks
    assert distributed["metrics"].keys() == single["metrics"].keys()
    for tag, values in distributed["metrics"].items():
        assert values == pytest.approx(single["metrics"][tag], abs=1e-6), tag
