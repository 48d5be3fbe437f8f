"""``python -m sasi_zoo stream --checkpoint SRC --input FILE.npz [--rate 30] [--realtime] [--plot OUT.png]``.

Replays a recording through ``sasi_zoo.EarlyRecognizer`` (``sasi_zoo/inference/early.py``: what the
observation ratio means online), as fast as possible or in real time, and prints the prediction timeline;
``--plot`` draws the class probabilities over time above the sub-action segments of the last prediction.
A ``joints`` + ``fps`` file is pushed at its own frame rate (resampled to 30 fps as in training); an AMASS
file is converted to 30-fps joints first (``sasi_zoo.data.motion``).
"""

from __future__ import annotations

import argparse
import io
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from sasi_zoo.cli._errors import run_command
from sasi_zoo.core.io import atomic_write_bytes
from sasi_zoo.data.motion import TARGET_FPS
from sasi_zoo.inference.preprocess import check_joints, load_recording

MAX_PLOTTED = 6


def parse_args(argv: list[str]) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog="python -m sasi_zoo stream", description=__doc__.split("\n\n")[1])
    p.add_argument("--checkpoint", required=True, help="artifact folder, Hub id, .ckpt or name.tag")
    p.add_argument("--input", required=True, help="motion .npz (joints + fps, or AMASS poses)")
    p.add_argument("--rate", type=float, default=30.0, help="predictions per second of stream time")
    p.add_argument("--ratio", type=float, default=1.0, help="assumed observed fraction (or_policy pad)")
    p.add_argument("--top-k", type=int, default=3)
    p.add_argument("--realtime", action="store_true", help="push frames at the recording's own pace")
    p.add_argument("--plot", default=None, help="PNG of the probabilities and sub-action segments")
    p.add_argument("--device", default=None, help="cpu, cuda, cuda:1 ... (default: where it loads)")
    p.add_argument("--smplh-model", default=None, help="SMPL-H model file for AMASS input")
    return p.parse_args(argv)


def read_stream(path: str, smplh_model: str | None = None) -> tuple[np.ndarray, float]:
    """Raw ``joints`` and their fps, or an AMASS file's 30-fps joints."""
    with np.load(path, allow_pickle=False) as z:
        if "joints" in z.files and "fps" in z.files:
            return check_joints(z["joints"], path), float(np.asarray(z["fps"]).reshape(()))
    return load_recording(path, smplh_model), float(TARGET_FPS)


def replay(early: Any, joints: np.ndarray, realtime: bool = False, echo: Any = None) -> list[dict]:
    """Push ``joints`` in steps of ``1 / rate`` s (sleeping to keep pace when ``realtime``)."""
    early.reset()
    step = max(1, int(round(early.fps / early.rate)))
    start = time.perf_counter()
    for i in range(0, len(joints), step):
        if realtime:
            time.sleep(max(0.0, start + i / early.fps - time.perf_counter()))
        result = early.push(joints[i : i + step])
        if result is not None and echo is not None:
            echo(result)
    return early.timeline


def format_line(result: dict[str, Any]) -> str:
    top = ", ".join(f"{name} {p:.2f}" for name, p in result.get("top_k", []))
    subs = result.get("sub_actions")
    tail = f" | sub-actions: {', '.join(subs) or '-'}" if subs is not None else ""
    return f"{result['time_s']:7.2f} s  {top}{tail}"


def plot_timeline(timeline: list[dict[str, Any]], class_name: Any, out: str | Path) -> Path:
    """Class probabilities over time (the classes that lead at some point, at most six) and the segments."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    times = np.array([r["time_s"] for r in timeline])
    fig, (ax, seg_ax) = plt.subplots(
        2, 1, figsize=(9, 4.5), sharex=True, gridspec_kw={"height_ratios": [3, 1]}
    )
    if timeline and "probs" in timeline[0]:
        probs = np.stack([r["probs"] for r in timeline])
        leaders = list(dict.fromkeys(int(k) for k in probs.argmax(1)))
        extra = [int(k) for k in np.argsort(-probs[-1]) if int(k) not in leaders]
        for k in (leaders + extra)[:MAX_PLOTTED]:
            ax.plot(times, probs[:, k], label=class_name(k))
        ax.set_ylim(0, 1)
        ax.legend(loc="upper left", fontsize=8)
    ax.set_ylabel("probability")
    segs = timeline[-1].get("segments") if timeline else None
    for j, s in enumerate(segs or []):
        seg_ax.broken_barh([(s["start_s"], s["end_s"] - s["start_s"])], (0, 1), color=f"C{j % 10}")
        seg_ax.text(
            (s["start_s"] + s["end_s"]) / 2, 0.5, s["sub_action"], ha="center", va="center", fontsize=7
        )
    seg_ax.set_yticks([])
    seg_ax.set_ylabel("sub-actions" if segs is not None else "")
    seg_ax.set_xlabel("time (s)")
    fig.tight_layout()
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=100)
    plt.close(fig)
    return atomic_write_bytes(out, buffer.getvalue())


def main(argv: list[str] | None = None) -> int:
    return run_command(parse_args, run, argv)


def run(args: argparse.Namespace) -> int:
    from sasi_zoo.inference.early import EarlyRecognizer
    from sasi_zoo.inference.recognizer import Recognizer

    joints, fps = read_stream(args.input, args.smplh_model)
    recognizer = Recognizer.from_pretrained(args.checkpoint, device=args.device)
    early = EarlyRecognizer(recognizer, fps=fps, rate=args.rate, ratio=args.ratio, top_k=args.top_k)
    start = time.perf_counter()
    timeline = replay(early, joints, args.realtime, echo=lambda r: print(format_line(r), flush=True))
    wall = time.perf_counter() - start
    print(
        f"{len(timeline)} predictions over {len(joints) / fps:.2f} s of motion in {wall:.2f} s "
        f"({len(timeline) / max(wall, 1e-9):.1f} updates/s)",
        file=sys.stderr,
    )
    if args.plot:
        print(f"wrote {plot_timeline(timeline, recognizer.action_name, args.plot)}", file=sys.stderr)
    return 0
