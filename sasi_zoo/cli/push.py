"""``python -m sasi_zoo push RUN_OR_CKPT --repo-id ORG/NAME [--private] [--local-dir DIR] [--no-upload]
[--inference] [--dtype float32|float16]``.

Writes the model folder of a training run (its best checkpoint, or the ``.ckpt`` given; ``config.yaml``,
``test_results.json`` and the generated card included; see ``sasi_zoo.hub.export``) and uploads it to the
Hugging Face Hub (``HF_ENDPOINT`` and the token of ``hf auth login`` apply, as for every huggingface_hub
client). ``--local-dir`` keeps a copy of the folder; ``--no-upload`` only writes it. ``--inference`` stores
the text-embedding table instead of the text tower (a folder that cannot be fine-tuned), ``--dtype float16``
halves the weights (``sasi_zoo.hub.artifact``).
"""

from __future__ import annotations

import argparse
import sys

from sasi_zoo.hub.export import artifact_from_run


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m sasi_zoo push", description=__doc__, allow_abbrev=False)
    parser.add_argument("source", help="a run folder (runs/<recipe>/version_<n>) or a .ckpt file")
    parser.add_argument("--repo-id", required=True, help="Hub repository ORG/NAME (created if missing)")
    parser.add_argument("--private", action="store_true", help="create the repository as private")
    parser.add_argument("--local-dir", help="also write the model folder here")
    parser.add_argument("--recipe", help="the recipe that trained it, for the card (default: from the run)")
    parser.add_argument("--no-upload", action="store_true", help="write --local-dir only, upload nothing")
    parser.add_argument(
        "--inference", action="store_true", help="store the text table, not the text tower (no fine-tuning)"
    )
    parser.add_argument("--dtype", choices=["float32", "float16"], default="float32", help="storage dtype")
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    if args.no_upload and not args.local_dir:
        print("push: --no-upload needs --local-dir (there would be nothing to keep)", file=sys.stderr)
        return 2
    try:
        artifact = artifact_from_run(args.source, args.recipe, args.inference, args.dtype)
    except (FileNotFoundError, ValueError) as err:
        print(f"push: {err}", file=sys.stderr)
        return 1
    if args.local_dir:
        artifact.save_pretrained(args.local_dir)
        print(f"model folder written to {args.local_dir}")
    if args.no_upload:
        return 0
    url = artifact.push_to_hub(
        args.repo_id, private=args.private or None, commit_message="Upload sasi_zoo model"
    )
    print(f"pushed to {args.repo_id}: {url}")
    return 0
