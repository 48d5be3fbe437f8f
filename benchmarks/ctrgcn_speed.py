"""CTR-GCN inference variants side by side (round-robin, median): what each optimisation of docs/speed.md
gains, and how far each variant's logits are from the module path.

    python benchmarks/ctrgcn_speed.py --frames 500 --threads 2 [--official PATH] [--compile] [--onnx]

Variants: ``module`` (the plain eval module path), ``fused`` (the default eval path, ctrgcn_fused.py),
``fused+channels_last``, ``fused+bf16`` (autocast; only meaningful on CPUs with AVX512-BF16/AMX),
``official`` (Uason-Chen/CTR-GCN from a checkout, our weights), ``compile`` (torch.compile of the fused
model), ``onnxruntime`` (the fused model exported to ONNX). A variant that fails to build is reported, not
fatal. Prints one JSON line per variant.
"""

from __future__ import annotations

import argparse
import copy
import json
import statistics
import sys
import tempfile
import time
from collections.abc import Callable

import torch

from sasi_zoo import create_model
from sasi_zoo.bench.measure import precision


def _variants(args: argparse.Namespace, x: torch.Tensor) -> dict[str, Callable[[], torch.Tensor]]:
    fused = create_model("ctrgcn").eval()
    module = copy.deepcopy(fused)
    for block in module.blocks:
        block.fused = False
    out: dict[str, Callable[[], torch.Tensor]] = {"module": lambda: module(x), "fused": lambda: fused(x)}
    x_cl = x.contiguous(memory_format=torch.channels_last_3d)
    out["fused+channels_last"] = lambda: fused(x_cl)

    def bf16() -> torch.Tensor:
        with precision(x.device, True):
            return fused(x).float()

    out["fused+bf16"] = bf16
    if args.official:
        from sasi_zoo.bench.official import load_official

        official = load_official(args.official, fused)
        out["official"] = lambda: official(x)
    if args.compile:
        compiled = torch.compile(fused)
        out["compile"] = lambda: compiled(x)
    if args.onnx:
        import onnxruntime as ort

        path = tempfile.mkstemp(suffix=".onnx")[1]
        torch.onnx.export(fused, (x,), path, input_names=["x"], output_names=["logits"], dynamo=False)
        options = ort.SessionOptions()
        options.intra_op_num_threads = torch.get_num_threads()
        session = ort.InferenceSession(path, options, providers=["CPUExecutionProvider"])
        feed = {"x": x.numpy()}
        out["onnxruntime"] = lambda: torch.from_numpy(session.run(None, feed)[0])
    return out


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--frames", type=int, default=500)
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--official", default=None, help="a checkout of Uason-Chen/CTR-GCN")
    p.add_argument("--compile", action="store_true")
    p.add_argument("--onnx", action="store_true")
    args = p.parse_args()
    torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    x = torch.randn(1, 3, args.frames, 25, 1)
    variants = _variants(args, x)
    times: dict[str, list[float]] = {n: [] for n in variants}
    with torch.inference_mode():
        reference = variants["module"]()
        diffs, first_call_s = {}, {}
        for name, run in variants.items():  # warm-up (and compilation)
            start = time.perf_counter()
            try:
                diffs[name] = float((run() - reference).abs().max() / reference.abs().max())
                first_call_s[name] = round(time.perf_counter() - start, 1)
            except Exception as err:  # noqa: BLE001 - a variant that cannot run is reported
                print(json.dumps({"variant": name, "error": f"{type(err).__name__}: {err}"[:300]}))
        runnable = {n: v for n, v in variants.items() if n in diffs}
        for _ in range(args.repeats):
            for name, run in runnable.items():
                start = time.perf_counter()
                run()
                times[name].append((time.perf_counter() - start) * 1e3)
    base = statistics.median(times["module"])
    for name in runnable:
        ms = statistics.median(times[name])
        row = {"variant": name, "median_ms": round(ms, 1), "x_module": round(ms / base, 3)}
        row["first_call_s"] = first_call_s[name]
        print(json.dumps({**row, "max_rel_logit_diff": diffs[name], "frames": args.frames}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
