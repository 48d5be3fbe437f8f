"""``python -m sasi_zoo checkpoints [--write | --check | --verify ROOT] [--path checkpoints.md]``: the
generated ``checkpoints.md`` (printed, rewritten, or checked for staleness: exit 1 when it differs), or every
shipped checkpoint re-evaluated on a BABEL-format root (``--verify data/synthetic``: exit 1 when a number
differs from the one recorded by more than 0.01 points)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from sasi_zoo.core.io import atomic_write_text
from sasi_zoo.hub.checkpoints_doc import render_checkpoints_md


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m sasi_zoo checkpoints", description=__doc__, allow_abbrev=False
    )
    group = parser.add_mutually_exclusive_group()
    group.add_argument("--write", action="store_true", help="rewrite the file")
    group.add_argument("--check", action="store_true", help="exit 1 when the file is stale")
    group.add_argument("--verify", metavar="ROOT", help="re-evaluate every shipped checkpoint on ROOT")
    parser.add_argument("--path", default="checkpoints.md", help="the file (default: ./checkpoints.md)")
    args = parser.parse_args(argv)
    if args.verify:
        return verify(args.verify)
    text = render_checkpoints_md()
    path = Path(args.path)
    if args.write:
        atomic_write_text(path, text)
        print(f"wrote {path}")
    elif args.check:
        if not path.is_file() or path.read_text() != text:
            print(f"{path} is stale: run `python -m sasi_zoo checkpoints --write`", file=sys.stderr)
            return 1
    else:
        print(text, end="")
    return 0


def verify(root: str) -> int:
    """Recompute the recorded results of every shipped tag on ``root``; one line per tag and ratio."""
    from sasi_zoo.hub.pretrained_cfgs import SHIPPED, resolve_source
    from sasi_zoo.hub.reproduce import evaluate_folder

    status = 0
    for cfg in SHIPPED:
        measured = evaluate_folder(resolve_source(cfg), root)
        metric = "action_acc" if cfg.model == "fact" else "top1"
        for tag, recorded in cfg.results.items():
            value = 100 * measured.get(tag, {}).get(metric, float("nan"))
            same = abs(value - recorded) <= 0.01
            status |= not same
            print(f"{cfg.id:<28} {tag:<6} {metric:<10} recorded {recorded:6.2f}  measured {value:6.2f}  "
                  f"{'ok' if same else 'DIFFERENT'}")  # fmt: skip
    return status
