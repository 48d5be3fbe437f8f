"""``python -m sasi_zoo checkpoints [--write | --check] [--path checkpoints.md]``: the generated
``checkpoints.md`` (printed, rewritten, or checked for staleness: exit 1 when it differs)."""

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
    parser.add_argument("--path", default="checkpoints.md", help="the file (default: ./checkpoints.md)")
    args = parser.parse_args(argv)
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
