"""``python -m sasi_zoo bench``: eval latency and size of registered models, measured side by side.

Every model runs in the same process on the same input size, interleaved round-robin so that machine
noise hits all of them alike; the table reports the median latency and its ratio to a reference model
(``ctrgcn`` by default). Numbers are for comparison on one machine, never for tests.
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import torch

from sasi_zoo.core.io import atomic_write_json
from sasi_zoo.models.backbones.base import count_parameters
from sasi_zoo.models.registry import create_model, list_models


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m sasi_zoo bench", description=__doc__.splitlines()[0])
    p.add_argument("--models", nargs="*", default=None, help="names or patterns (default: all backbones)")
    p.add_argument("--frames", type=int, default=500, help="input frames T (fixed-T models use their own)")
    p.add_argument("--batch-size", type=int, default=1)
    p.add_argument("--in-channels", type=int, default=3)
    p.add_argument("--num-classes", type=int, default=60)
    p.add_argument("--threads", type=int, default=None, help="torch threads (default: all cores)")
    p.add_argument("--repeats", type=int, default=5, help="timed runs per model, after one warm-up")
    p.add_argument("--reference", default="ctrgcn", help="model the ratios are relative to")
    p.add_argument("--device", default="cpu")
    p.add_argument("--out", type=Path, default=None, help="write the results as JSON here")
    return p


def _select(patterns: list[str] | None) -> list[str]:
    if not patterns:
        return list_models(module="backbones")
    chosen: list[str] = []
    for pattern in patterns:
        found = list_models(pattern)
        if not found:
            raise SystemExit(f"bench: no registered model matches {pattern!r}; see sasi_zoo.list_models()")
        chosen.extend(n for n in found if n not in chosen)
    return chosen


def main(argv: list[str]) -> int:
    args = _parser().parse_args(argv)
    if args.threads:
        torch.set_num_threads(args.threads)
    names = _select(args.models)
    device = torch.device(args.device)
    models, inputs, rows = {}, {}, {}
    for name in names:
        kwargs = {"num_classes": args.num_classes, "in_channels": args.in_channels}
        model = create_model(name, **kwargs).to(device).eval()
        example = model.example_inputs(batch_size=args.batch_size, num_frames=args.frames)
        models[name], inputs[name] = model, tuple(t.to(device) for t in example)
        rows[name] = {"params": count_parameters(model), "frames": int(example[0].shape[2]), "times_ms": []}
    with torch.inference_mode():
        for name in names:  # warm-up
            models[name](*inputs[name])
        for _ in range(args.repeats):
            for name in names:
                if device.type == "cuda":
                    torch.cuda.synchronize()
                start = time.perf_counter()
                models[name](*inputs[name])
                if device.type == "cuda":
                    torch.cuda.synchronize()
                rows[name]["times_ms"].append((time.perf_counter() - start) * 1e3)
    ref = args.reference if args.reference in rows else None
    for row in rows.values():
        row["median_ms"] = statistics.median(row["times_ms"])
    for row in rows.values():
        row["ratio"] = row["median_ms"] / rows[ref]["median_ms"] if ref else None
    _print_table(rows, args, ref)
    if args.out:
        payload = {
            "device": str(device),
            "threads": torch.get_num_threads(),
            "batch_size": args.batch_size,
            "frames": args.frames,
            "reference": ref,
            "models": rows,
        }
        atomic_write_json(args.out, payload)
    return 0


def _print_table(rows: dict, args: argparse.Namespace, ref: str | None) -> None:
    from rich.console import Console
    from rich.table import Table

    table = Table(
        title=f"eval latency, batch {args.batch_size}, T={args.frames}, {torch.get_num_threads()} threads, "
        f"median of {args.repeats}"
    )
    for col in ("model", "params", "T", "median ms", f"x {ref}" if ref else "ratio"):
        table.add_column(col, justify="right" if col != "model" else "left")
    for name, row in rows.items():
        ratio = f"{row['ratio']:.2f}" if row["ratio"] is not None else "-"
        table.add_row(name, f"{row['params']:,}", str(row["frames"]), f"{row['median_ms']:.1f}", ratio)
    Console().print(table)
