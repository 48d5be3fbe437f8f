"""The bench's markdown table and console summary from its JSON payload."""

from __future__ import annotations

from typing import Any


def _f(value: float | None, fmt: str) -> str:
    return "-" if value is None else format(value, fmt)


def markdown(payload: dict[str, Any]) -> str:
    m = payload["machine"]
    lines = [
        "# bench",
        "",
        f"{m['cpu']['model']} ({', '.join(m['cpu']['flags'])}), {m['threads']} threads, "
        f"device {m['device']}, "
        f"torch {m['torch']}, load average {m['load_average']} at the start; median of {payload['repeats']} "
        f"round-robin runs after {payload['warmup']} warm-up; ratios are to `{payload['reference']}` in the "
        "same run.",
        "",
        f"matmul {payload['matmul_size']}x{payload['matmul_size']}: "
        + ", ".join(f"{k} {v:.0f} GFLOP/s" for k, v in payload["matmul_gflops"].items()),
        "",
        *(f"{name}: runs in {p['used']} ({p['note']})" for name, p in payload["precisions"].items()),
        *(
            [f"SASI's segmenter sees the input resampled to {payload['segmenter_frames']} frames"]
            if payload.get("segmenter_frames")
            else []
        ),
        "",
        "| model | precision | kind | params | T | batch | ms | x ref | samples/s | GFLOP | GFLOP/s "
        "| % matmul | peak MB | x ref mem |",
        "|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in payload["records"]:
        ratio = r["ratios"]
        lines.append(
            f"| {r['model']} | {r['precision']} | {r['kind']} | {r['params']:,} | {r['frames']} | "
            f"{r['batch']} | "
            f"{r['latency_ms']:.1f} | {_f(ratio['latency'], '.2f')} | {r['throughput']:.2f} | "
            f"{r['gflops']:.2f} | {r['gflops_per_s']:.1f} | {100 * r['matmul_fraction']:.1f} | "
            f"{r['peak_memory_mb']:.0f} | {_f(ratio['peak_memory'], '.2f')} |"
        )
    segmented = {r["model"]: r["segments"] for r in payload["records"] if r.get("segments") is not None}
    if segmented:
        lines += [
            "",
            "Segments each segmenter predicts on the bench input (FACT's TDU block runs a BiGRU over them): "
            + ", ".join(f"{m} {n}" for m, n in segmented.items()),
        ]
    parts = [r for r in payload["records"] if r["components"]]
    if parts:
        lines += [
            "",
            "SASI by component (each timed on its own, inputs precomputed), ms (share of the whole):",
            "",
        ]
        lines += ["| model | precision | T | batch | " + " | ".join(parts[0]["components"]) + " |"]
        lines += ["|---|---|---:|---:|" + "---:|" * len(parts[0]["components"])]
        for r in parts:
            cells = " | ".join(
                f"{c['latency_ms']:.1f} ({100 * c['share']:.0f} %)" for c in r["components"].values()
            )
            lines.append(f"| {r['model']} | {r['precision']} | {r['frames']} | {r['batch']} | {cells} |")
    if payload.get("stream"):
        lines += [
            "",
            "Streaming (`EarlyRecognizer`, 30-fps motion pushed as fast as it goes, one update per push), "
            "fp32:",
            "",
            "| model | T | asked rate (Hz) | updates | sustained updates/s | x real time |",
            "|---|---:|---:|---:|---:|---:|",
        ]
        for r in payload["stream"]:
            lines.append(
                f"| {r['model']} | {r['frames']} | {r['rate']:g} | {r['updates']} | "
                f"{r['updates_per_s']:.1f} | {r['realtime_factor']:.2f} |"
            )
    for note in payload.get("notes", []):
        lines += ["", note]
    return "\n".join(lines) + "\n"
