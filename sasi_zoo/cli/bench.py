"""``python -m sasi_zoo bench``: latency, throughput, FLOPs and memory of every model, side by side.

Every registered model (SASI with its segmenter and the segmenters included; ``--from-pretrained`` adds
trained artifacts) runs in one process on the same input size, interleaved round-robin so that machine noise
hits all alike; each figure is also given as a ratio to ``--reference`` (CTR-GCN) measured in the same run,
and the achieved GFLOP/s next to a 2048x2048 matmul of the same precision measured in the same run. bf16
runs under autocast where the hardware has it and falls back to fp32 (said in the output) where not.
Numbers compare models on one machine; tests never assert them (``sasi_zoo/bench/``, ``docs/speed.md``).
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import torch

from sasi_zoo.bench import measure, report
from sasi_zoo.bench.machine import bf16_native, machine_record, matmul_gflops
from sasi_zoo.bench.subjects import BuildOptions, Subject, build, from_source, select
from sasi_zoo.core.io import atomic_write_json, atomic_write_text

DTYPES = {"fp32": torch.float32, "bf16": torch.bfloat16}


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m sasi_zoo bench", description=__doc__.splitlines()[0])
    p.add_argument("--models", nargs="*", default=None, help="names or shell patterns (default: every model)")
    p.add_argument(
        "--from-pretrained", nargs="*", default=[], metavar="SRC", help="folders, .ckpt or Hub ids"
    )
    p.add_argument(
        "--frames", type=int, nargs="+", default=[500], help="input frames T (fixed-T models keep theirs)"
    )
    p.add_argument("--batch-size", type=int, nargs="+", default=[1])
    p.add_argument("--threads", type=int, default=None, help="torch threads (default: torch's)")
    p.add_argument("--device", default="cpu", help="cpu, cuda or cuda:N")
    p.add_argument("--precision", nargs="+", choices=("fp32", "bf16"), default=["fp32"])
    p.add_argument("--warmup", type=int, default=2)
    p.add_argument("--repeats", type=int, default=5, help="timed round-robin runs")
    p.add_argument("--matmul-size", type=int, default=2048, help="side of the reference matmul")
    p.add_argument("--reference", default="ctrgcn", help="model the ratios are relative to (always run)")
    p.add_argument("--num-classes", type=int, default=60)
    p.add_argument("--in-channels", type=int, default=3)
    p.add_argument(
        "--num-sub-actions", type=int, default=58, help="sub-action classes with 'none' (SASI, FACT)"
    )
    p.add_argument("--max-sub-actions", type=int, default=8)
    p.add_argument("--tiny", action="store_true", help="the registered test-sized configurations (CI)")
    p.add_argument(
        "--segmenter-frames",
        type=int,
        default=None,
        metavar="N",
        help="SASI's segmenter sees the input resampled to N frames (a segmenter trained at that length; "
        "default: T, the paper's setting)",
    )
    p.add_argument(
        "--official-ctrgcn",
        type=Path,
        default=None,
        metavar="PATH",
        help="a checkout of Uason-Chen/CTR-GCN: time its model with our weights next to ours",
    )
    p.add_argument(
        "--stream-rate",
        type=float,
        default=None,
        metavar="HZ",
        help="also replay --stream-seconds of 30-fps motion through an EarlyRecognizer of every SASI model "
        "and the reference at this update rate: the sustained updates per second (fp32, first T and batch)",
    )
    p.add_argument("--stream-seconds", type=float, default=5.0)
    p.add_argument("--json", type=Path, default=None, help="write the results here")
    p.add_argument("--markdown", type=Path, default=None, help="write the table here")
    return p


def main(argv: list[str]) -> int:
    args = _parser().parse_args(argv)
    if args.threads:
        torch.set_num_threads(args.threads)
    device = torch.device(args.device)
    if device.type == "cuda" and not torch.cuda.is_available():
        raise SystemExit("bench: --device cuda but torch sees no CUDA device; use --device cpu")
    names = select(args.models)
    if args.reference not in names:
        names.insert(0, args.reference)
    precisions = {"fp32": {"used": "fp32", "note": "fp32 requested"}}
    if "bf16" in args.precision:
        native, why = bf16_native(device)
        precisions["bf16"] = {"used": "bf16" if native else "fp32", "note": why}
    precisions = {p: precisions[p] for p in args.precision}
    used = {p["used"] for p in precisions.values()}
    matmul = {u: matmul_gflops(device, DTYPES[u], args.matmul_size) for u in ("fp32", "bf16") if u in used}
    payload: dict[str, Any] = {
        "machine": machine_record(device),
        "precisions": precisions,
        "matmul_gflops": matmul,
        "matmul_size": args.matmul_size,
        "reference": args.reference,
        "warmup": args.warmup,
        "repeats": args.repeats,
        "records": [],
        "notes": [],
    }
    opts = BuildOptions(
        args.num_classes,
        args.in_channels,
        args.num_sub_actions,
        args.max_sub_actions,
        args.tiny,
        args.segmenter_frames,
    )
    payload["segmenter_frames"] = args.segmenter_frames
    for frames in args.frames:
        for batch in args.batch_size:
            subjects = [build(n, frames, batch, device, opts) for n in names]
            subjects += [from_source(s, frames, batch, device) for s in args.from_pretrained]
            if args.official_ctrgcn is not None:
                subjects.append(_official(args, subjects, payload))
            for name, p in precisions.items():
                bf16 = p["used"] == "bf16"
                for record in _run(subjects, device, bf16, args, matmul[p["used"]]):
                    payload["records"].append({**record, "precision": name, "precision_used": p["used"]})
            if args.stream_rate and frames == args.frames[0] and batch == args.batch_size[0]:
                payload["stream"] = _stream(subjects, args)
    _ratios(payload["records"], args.reference)
    print(report.markdown(payload))
    if args.json:
        atomic_write_json(args.json, payload)
    if args.markdown:
        atomic_write_text(args.markdown, report.markdown(payload))
    return 0


def _official(args: argparse.Namespace, subjects: list[Subject], payload: dict[str, Any]) -> Subject:
    from sasi_zoo.bench.official import load_official, max_logit_difference

    ours = next(s for s in subjects if s.name == "ctrgcn")
    net = load_official(args.official_ctrgcn, ours.module.cpu()).to(ours.inputs[0].device)
    ours.module.to(ours.inputs[0].device)
    diff = max_logit_difference(ours.module, net, ours.inputs[0])
    payload["notes"].append(
        f"ctrgcn_official: {args.official_ctrgcn}, our weights, max |logit difference| {diff:.2e}"
    )
    return Subject("ctrgcn_official", net, ours.inputs, "backbone")


def _stream(subjects: list[Subject], args: argparse.Namespace) -> list[dict[str, Any]]:
    """The sustained update rate of an :class:`~sasi_zoo.EarlyRecognizer` on each SASI model and the
    reference (``sasi_zoo.inference.early.benchmark_stream``: still motion pushed as fast as it goes)."""
    from sasi_zoo.inference.early import EarlyRecognizer, benchmark_stream
    from sasi_zoo.inference.recognizer import Recognizer

    out = []
    for s in subjects:
        if s.kind != "sasi" and s.name != args.reference:
            continue
        x = s.inputs[0]
        pre = {"num_frames": int(x.shape[2]), "use_timestamp": x.shape[1] == 4, "or_policy": "pad"}
        early = EarlyRecognizer(Recognizer(s.module, preprocessing=pre), rate=args.stream_rate)
        out.append(
            {
                "model": s.name,
                "frames": pre["num_frames"],
                **benchmark_stream(early, seconds=args.stream_seconds),
            }
        )
    return out


def _run(subjects: list[Subject], device: torch.device, bf16: bool, args, rate: float) -> list[dict]:
    jobs: dict[str, Any] = {}
    for s in subjects:
        jobs[s.name] = lambda s=s: s.module(*s.inputs)
        jobs.update({f"{s.name}/{part}": fn for part, fn in s.components.items()})
    times = measure.time_round_robin(jobs, device, bf16, args.warmup, args.repeats)
    records = []
    for s in subjects:
        latency = measure.median(times[s.name])
        counts = measure.count(s, device, bf16)
        x = s.inputs[0]
        components = {
            part: {"latency_ms": measure.median(times[f"{s.name}/{part}"])} for part in s.components
        }
        for c in components.values():
            c["share"] = c["latency_ms"] / latency
        gflops_per_s = counts["gflops"] / (latency / 1e3)
        records.append(
            {
                "model": s.name,
                "kind": s.kind,
                "params": sum(p.numel() for p in s.module.parameters()),  # frozen ones included
                "frames": int(x.shape[2]),
                "batch": int(x.shape[0]),
                "latency_ms": latency,
                "times_ms": times[s.name],
                "throughput": x.shape[0] / (latency / 1e3),
                "gflops": counts["gflops"],
                "gflops_per_s": gflops_per_s,
                "matmul_fraction": gflops_per_s / rate,
                "peak_memory_mb": counts["peak_memory_mb"],
                "components": components,
                "segments": s.segments,
            }
        )
    return records


def _ratios(records: list[dict], reference: str) -> None:
    refs = {(r["frames"], r["batch"], r["precision"]): r for r in records if r["model"] == reference}
    for r in records:
        ref = refs.get((r["frames"], r["batch"], r["precision"]))
        keys = ("latency_ms", "throughput", "gflops", "peak_memory_mb")
        r["ratios"] = {
            k.removesuffix("_ms").removesuffix("_mb"): (r[k] / ref[k] if ref and ref[k] else None)
            for k in keys
        }
