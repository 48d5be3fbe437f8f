"""``python -m sasi_zoo predict --checkpoint SRC --input FILE.npz|DIR|BABEL.json [--ratios 0.25 0.5 ...]
[--top-k 5] --out preds.jsonl``: classify one's own recordings with an artifact's own preprocessing.

One JSON line per input and ratio: ``input``, ``sid`` and ``label`` (the unmerged holistic text, BABEL
input only), ``ratio``, ``pred``, ``prob``, ``top_k`` (``[[name, prob], ...]``) and, for SASI and the
segmenters, ``sub_actions`` (the texts predicted on the observed prefix). The file is written atomically
when every input is done. ``python -m sasi_zoo predict RECIPE.yaml`` (a recipe) is LightningCLI's
``predict`` instead; its predictions go through ``sasi_zoo.inference.writer.JsonlPredictionWriter``.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from sasi_zoo.cli._errors import run_command
from sasi_zoo.core.io import atomic_write_text

DEFAULT_RATIOS = (0.25, 0.5, 0.75, 1.0)


def parse_args(argv: list[str]) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog="python -m sasi_zoo predict", description=__doc__.split("\n\n")[1])
    p.add_argument(
        "--checkpoint", required=True, help="artifact folder, Hub id (org/name[@rev]), .ckpt, name.tag"
    )
    p.add_argument("--input", required=True, help="a motion .npz, a folder of them, or a BABEL .json")
    p.add_argument("--out", required=True, help="the JSON-lines file to write")
    p.add_argument("--ratios", type=float, nargs="+", default=list(DEFAULT_RATIOS), help="observation ratios")
    p.add_argument("--top-k", type=int, default=5)
    p.add_argument(
        "--motion-root", default=None, help="motion folder of a BABEL .json (default <root>/motion)"
    )
    p.add_argument("--device", default=None, help="cpu, cuda, cuda:1 ... (default: where it loads)")
    p.add_argument("--smplh-model", default=None, help="SMPL-H model file for AMASS input")
    args = p.parse_args(argv)
    bad = [r for r in args.ratios if not 0 < r <= 1]
    if bad:
        p.error(f"--ratios must lie in (0, 1], got {bad}")
    return args


def progress(items: list, description: str) -> Any:
    """A rich progress bar on a terminal for more than one input; the plain list otherwise."""
    if len(items) < 2 or not sys.stderr.isatty():
        return items
    from rich.console import Console
    from rich.progress import track

    return track(items, description=description, transient=True, console=Console(stderr=True))


def predict_records(
    recognizer: Any, sources: list, ratios: list[float], top_k: int, smplh: str | None
) -> list:
    """The JSON records of every source at every ratio."""
    from sasi_zoo.inference.preprocess import center

    records = []
    for source in progress(sources, "predicting"):
        centred = center(source.load(smplh), recognizer.pre)
        for result in recognizer.predict_prepared(centred, ratios, top_k):
            head: dict[str, Any] = {"input": str(source.path)}
            if source.sid is not None:
                head.update(sid=source.sid, label=source.label)
            if "top_k" in result:  # pred, prob, top_k in that order; tuples as lists
                top = [[name, p] for name, p in result.pop("top_k")]
                result = {"ratio": result.pop("ratio"), "pred": result.pop("label"), **result, "top_k": top}
                if "sub_actions" in result:
                    result["sub_actions"] = result.pop("sub_actions")
            records.append({**head, **result})
    return records


def main(argv: list[str] | None = None) -> int:
    return run_command(parse_args, run, argv)


def run(args: argparse.Namespace) -> int:
    from sasi_zoo.inference.inputs import find_inputs
    from sasi_zoo.inference.recognizer import Recognizer

    sources = find_inputs(args.input, args.motion_root)
    recognizer = Recognizer.from_pretrained(args.checkpoint, device=args.device)
    records = predict_records(recognizer, sources, args.ratios, args.top_k, args.smplh_model)
    atomic_write_text(Path(args.out), "".join(json.dumps(r) + "\n" for r in records))
    print(
        f"wrote {len(records)} predictions ({len(sources)} inputs x {len(args.ratios)} ratios) to {args.out}"
    )
    return 0
