"""``python -m sasi_zoo export SRC --format onnx|torch-export --out FILE [--num-frames T]``.

Exports the whole inference path of an artifact (``sasi_zoo.from_pretrained(SRC)``): for SASI the
segmenter, the label-text table, the backbone, the fusion and the head, for one observed prefix
``x_observed (1, C, L, V, M)`` with ``L`` dynamic, giving ``logits, sub_labels, sub_mask``; for any other
network ``x (N, C, T, V, M) -> logits`` with ``N`` dynamic (``sasi_zoo/inference/export.py`` says how the
graph is made traceable and what is not exportable). The input is the artifact's preprocessed recording
(``sasi_zoo.inference.preprocess``); its ``preprocessing``, label maps and the input and output names are
stored as ONNX metadata properties (``torch-export``: ``extra_files["sasi_zoo.json"]``). An ONNX file is
checked against the eager model in onnxruntime (``--no-check`` skips it) and needs ``pip install
'sasi_zoo[export]'``.
"""

from __future__ import annotations

import argparse
import sys

from sasi_zoo.cli._errors import run_command


def parse_args(argv: list[str]) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog="python -m sasi_zoo export", description=__doc__.split("\n\n")[1])
    p.add_argument("source", help="artifact folder, Hub id (org/name[@rev]), .ckpt or name.tag")
    p.add_argument("--format", choices=["onnx", "torch-export"], default="onnx")
    p.add_argument("--out", required=True, help="the file to write (.onnx or .pt2)")
    p.add_argument("--num-frames", type=int, default=None, help="T (default: the artifact's preprocessing)")
    p.add_argument("--device", default=None, help="trace on this device (default: where it loads)")
    p.add_argument("--no-optimize", action="store_true", help="skip the ONNX graph optimiser (faster)")
    p.add_argument("--no-check", action="store_true", help="skip the onnxruntime check against eager")
    return p.parse_args(argv)


def main(argv: list[str] | None = None) -> int:
    return run_command(parse_args, run, argv)


def run(args: argparse.Namespace) -> int:
    from sasi_zoo import from_pretrained
    from sasi_zoo.inference.export import check_onnx, export_onnx, export_torch
    from sasi_zoo.models.sasi_pipeline import SASIPipeline

    model = from_pretrained(args.source)
    model = (model if args.device is None else model.to(args.device)).eval()
    num_frames = args.num_frames or (getattr(model, "preprocessing", None) or {}).get("num_frames")
    if not num_frames:
        print(f"error: {args.source} records no num_frames (a raw model): pass --num-frames", file=sys.stderr)
        return 2
    if args.format == "torch-export":
        print(f"wrote {export_torch(model, args.out, num_frames)}")
        return 0
    try:
        path = export_onnx(model, args.out, num_frames, optimize=not args.no_optimize)
    except ImportError as e:
        print(f"error: ONNX export needs pip install 'sasi_zoo[export]' ({e})", file=sys.stderr)
        return 2
    print(f"wrote {path}")
    if not args.no_check:
        sasi = isinstance(model, SASIPipeline)
        sizes = sorted({2, max(2, num_frames // 3), num_frames}) if sasi else [1, 3]
        diff = check_onnx(model, path, num_frames, sizes)
        print(f"onnxruntime vs eager: max |logits difference| {diff:.2e} over {len(sizes)} inputs")
        if diff > 1e-4:
            print(f"error: the exported graph differs from the eager model by {diff:.2e}", file=sys.stderr)
            return 1
    return 0
