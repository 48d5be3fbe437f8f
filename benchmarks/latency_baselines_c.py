"""Eval latency of ProtoGCN and DeGCN next to CTR-GCN: batch 1, T=500, CPU, 3 channels, one person.

    python benchmarks/latency_baselines_c.py [--frames 500] [--threads 2] [--passes 5] [--runs 5]

The models are timed round-robin (one pass = 1 warm-up + ``runs`` timed forwards of each model in turn), so
that the load of a shared machine hits them alike; the median over passes of the per-pass median is
reported, with the ratio to CTR-GCN measured in the same run.
"""

from __future__ import annotations

import argparse
import statistics
import time

import torch

from sasi_zoo.models import create_model, is_model

MODELS = ("ctrgcn", "protogcn", "degcn")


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
    models = {name: create_model(name).eval() for name in MODELS if is_model(name)}
    x = torch.randn(1, 3, args.frames, 25, 1)
    per_pass: dict[str, list[float]] = {name: [] for name in models}
    with torch.inference_mode():
        for _ in range(args.passes):
            for name, model in models.items():
                per_pass[name].append(time_forward(model, x, args.runs))
    base = statistics.median(per_pass["ctrgcn"]) if "ctrgcn" in per_pass else None
    print(f"T={args.frames}, batch 1, eval, {args.threads} threads, {torch.__version__}")
    for name, values in per_pass.items():
        ms = statistics.median(values)
        params = sum(p.numel() for p in models[name].parameters())
        ratio = f"{ms / base:.2f}x CTR-GCN" if base else "no CTR-GCN registered"
        print(f"{name:10s} {params:>10,d} params  {ms:8.1f} ms  ({ratio})")


if __name__ == "__main__":
    main()
