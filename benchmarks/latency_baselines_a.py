"""Eval latency of ST-GCN, 2s-AGCN, Shift-GCN and InfoGCN++ next to CTR-GCN: batch 1, CPU, 60 classes,
3 channels, one person, T = 500 input frames.

    python benchmarks/latency_baselines_a.py [--frames 500] [--threads 2] [--passes 5] [--runs 5]

InfoGCN++ is timed twice: as the recipe builds it (``num_frames=64``: the 500 input frames are resampled to
the official 64-frame window inside the model) and built for the input length (``num_frames=500``, how
``shared/research/official_counts.md`` timed the official model). The models are timed round-robin (one
pass = 1 warm-up + ``runs`` timed forwards of each model in turn) so that the load of a shared machine hits
them alike; the median over passes of the per-pass median is reported, with the ratio to CTR-GCN measured
in the same run.
"""

from __future__ import annotations

import argparse
import statistics
import time

import torch

from sasi_zoo.models import create_model, is_model
from sasi_zoo.models.backbones.base import count_parameters

# label -> (registered name, builder overrides)
MODELS: dict[str, tuple[str, dict]] = {
    "ctrgcn": ("ctrgcn", {}),
    "stgcn": ("stgcn", {}),
    "agcn2s": ("agcn2s", {}),
    "shiftgcn": ("shiftgcn", {}),
    "infogcnpp (T->64)": ("infogcnpp", {"num_frames": 64}),
    "infogcnpp (T=500)": ("infogcnpp", {"num_frames": None}),
}


def time_forward(model: torch.nn.Module, x: torch.Tensor, runs: int) -> float:
    """Median milliseconds of ``runs`` forwards after one warm-up forward."""
    model(x)
    times = []
    for _ in range(runs):
        start = time.perf_counter()
        model(x)
        times.append((time.perf_counter() - start) * 1e3)
    return statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=500)
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--passes", type=int, default=5)
    parser.add_argument("--runs", type=int, default=5)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    models = {
        label: create_model(name, num_classes=60, in_channels=3, num_persons=1, **kw).eval()
        for label, (name, kw) in MODELS.items()
        if is_model(name)
    }
    x = torch.randn(1, 3, args.frames, 25, 1)
    per_pass: dict[str, list[float]] = {label: [] for label in models}
    with torch.inference_mode():
        for _ in range(args.passes):
            for label, model in models.items():
                per_pass[label].append(time_forward(model, x, args.runs))
    ms = {label: statistics.median(v) for label, v in per_pass.items()}
    ref = ms.get("ctrgcn")
    print(f"batch 1, T={args.frames}, {args.threads} threads, median of {args.passes} x {args.runs} runs")
    print(f"{'model':<20} {'params':>10} {'ms':>9} {'x ctrgcn':>9}")
    for label, model in models.items():
        ratio = f"{ms[label] / ref:9.2f}" if ref else f"{'-':>9}"
        print(f"{label:<20} {count_parameters(model):>10,} {ms[label]:9.1f} {ratio}")


if __name__ == "__main__":
    main()
