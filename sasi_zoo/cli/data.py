"""``python -m sasi_zoo data synth|check``: write the synthetic benchmark, validate a dataset folder."""

from __future__ import annotations

import argparse
import os
import sys


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m sasi_zoo data", description=__doc__)
    sub = p.add_subparsers(dest="command", required=True)
    synth = sub.add_parser("synth", help="write the synthetic BABEL-format benchmark")
    synth.add_argument("--out", required=True, help="output folder (gets babel_v1.0_release/ and motion/)")
    synth.add_argument(
        "--num-sequences", type=int, default=None, help="number of sequences (default: built-in)"
    )
    synth.add_argument("--seed", type=int, default=0)
    check = sub.add_parser("check", help="validate a BABEL-format folder and print a summary")
    check.add_argument("--root", required=True, help="folder with babel_v1.0_release/ and motion/")
    check.add_argument("--motion-root", default=None, help="motion folder (default <root>/motion)")
    check.add_argument("--label-level", default="proc_label", choices=["proc_label", "act_cat"])
    check.add_argument(
        "--merge-threshold",
        type=float,
        default=0.5,
        help="Sentence-BERT cosine threshold (negative: no merging)",
    )
    check.add_argument("--merge-method", default="evidence", choices=["evidence", "embedding"])
    check.add_argument("--text-model", default="all-MiniLM-L6-v2")
    check.add_argument("--cache-dir", default=None)
    return p


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    os.environ.setdefault("HF_HUB_OFFLINE", "1")
    os.environ.setdefault("TRANSFORMERS_OFFLINE", "1")
    if args.command == "synth":
        from sasi_zoo.data.synthetic import write_synthetic_babel

        out = write_synthetic_babel(args.out, num_sequences=args.num_sequences, seed=args.seed, progress=True)
        print(f"wrote the synthetic benchmark to {out}")
        return 0
    from sasi_zoo.data.check import check_dataset

    threshold = args.merge_threshold if args.merge_threshold >= 0 else None
    report = check_dataset(
        args.root,
        motion_root=args.motion_root,
        cache_dir=args.cache_dir,
        progress=True,
        label_level=args.label_level,
        merge_threshold=threshold,
        merge_method=args.merge_method,
        text_model=args.text_model,
    )
    print(report.format())
    return 0 if report.ok else 1


if __name__ == "__main__":
    sys.exit(main())
