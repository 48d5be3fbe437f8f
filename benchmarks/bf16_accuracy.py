"""What bf16 autocast does to accuracy: every shipped recognizer re-evaluated on the synthetic benchmark in
fp32 and under CPU bf16 autocast, top-1 at each observation ratio (issue 12's reduced-precision path).

    python benchmarks/bf16_accuracy.py --data data/synthetic

One JSON line per (model, precision) with the top-1 (%) at every ratio and the largest change from fp32.
On a CPU without AVX512-BF16/AMX the bf16 arithmetic is emulated: slow, but the numbers are the same.
"""

from __future__ import annotations

import argparse
import contextlib
import json

import torch

from sasi_zoo.hub.pretrained_cfgs import SHIPPED, resolve_source
from sasi_zoo.hub.reproduce import evaluate_folder


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", required=True, help="the synthetic benchmark's root")
    parser.add_argument("--threads", type=int, default=1)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    for cfg in SHIPPED:
        if cfg.model == "fact":  # a segmenter: its bf16 change reaches the accuracy through SASI's rows
            continue
        fp32: dict[str, float] = {}
        for precision in ("fp32", "bf16"):
            autocast = (
                torch.autocast("cpu", dtype=torch.bfloat16)
                if precision == "bf16"
                else contextlib.nullcontext()
            )
            with autocast:
                measured = evaluate_folder(resolve_source(cfg), args.data)
            top1 = {tag: round(100 * r["top1"], 2) for tag, r in measured.items()}
            fp32 = fp32 or top1
            change = max(abs(top1[t] - fp32[t]) for t in top1)
            print(json.dumps({"model": cfg.id, "precision": precision, "top1": top1, "max_change": change}))


if __name__ == "__main__":
    main()
