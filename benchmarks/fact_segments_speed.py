"""What FACT costs as a function of the segments its TDU block pools the frames into.

    python benchmarks/fact_segments_speed.py --frames 500 --threads 2 [--data data/synthetic]

The TDU block runs a BiGRU over the segments of the previous block's prediction, so FACT's time depends on
what it predicts. This times the paper-sized FACT the bench builds, round-robin, with its TDU block given
``K`` equal segments (``--segments``, default 1 4 16 64 192), one JSON line per ``K``. With ``--data`` it
also prints how many segments the shipped ``fact.synth_cpu`` predicts per test sequence of that benchmark
against the ground truth (what a trained segmenter predicts; an untrained one predicts anything from one
segment to one per frame).
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from unittest import mock

import torch

from sasi_zoo.bench.subjects import BuildOptions, _segmenter, _skeletons, count_segments
from sasi_zoo.models.segmenters import fact_blocks


def _equal_segments(k: int):
    def segments(labels: torch.Tensor) -> tuple[torch.Tensor, int]:
        t = labels.numel()
        return torch.arange(t, device=labels.device) * k // t, k

    return segments


def _timings(args: argparse.Namespace) -> None:
    torch.manual_seed(0)
    net = _segmenter("fact", BuildOptions(), None).eval()
    x = _skeletons(1, 3, args.frames, net.num_joints, net.num_persons)
    valid_len = torch.tensor([args.frames])
    times: dict[int, list[float]] = {k: [] for k in args.segments}
    with torch.inference_mode():
        for _ in range(args.repeats + 1):  # the first round is the warm-up
            for k in args.segments:
                with mock.patch.object(fact_blocks, "frame_segments", _equal_segments(k)):
                    start = time.perf_counter()
                    net.predict_sub_actions(x, valid_len)
                    times[k].append((time.perf_counter() - start) * 1e3)
    for k in args.segments:
        ms = statistics.median(times[k][1:])
        print(json.dumps({"segments": k, "frames": args.frames, "median_ms": round(ms, 1)}))


def _trained(root: str) -> None:
    from sasi_zoo.data import BabelDataModule
    from sasi_zoo.hub.pretrained_cfgs import get_pretrained_cfg, resolve_source
    from sasi_zoo.hub.reproduce import data_settings
    from sasi_zoo.hub.sources import from_pretrained

    folder = resolve_source(get_pretrained_cfg("fact", "synth_cpu"))
    net = from_pretrained(folder).eval()
    data = BabelDataModule(
        **{**data_settings(folder), "root": root, "synthesize_if_missing": False, "num_workers": 0}
    )
    data.prepare_data()
    data.setup("test")
    predicted, truth = [], []
    with torch.inference_mode():
        for batch in data.test_dataloader()[-1]:  # OR 100 %
            labels = net.predict_sub_actions(batch["x"], batch["valid_len"])["frame_labels"]
            for i in range(labels.shape[0]):
                predicted.append(count_segments(labels[i : i + 1]))
                truth.append(count_segments(batch["frame_labels"][i : i + 1]))
    row = {"model": "fact.synth_cpu", "sequences": len(truth), "frames": int(batch["x"].shape[2])}
    row.update(predicted_mean=statistics.mean(predicted), truth_mean=statistics.mean(truth))
    print(json.dumps({**row, "predicted_max": max(predicted), "truth_max": max(truth)}))


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--frames", type=int, default=500)
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--segments", type=int, nargs="+", default=[1, 4, 16, 64, 192])
    p.add_argument(
        "--data", default=None, help="a synthetic benchmark root: also count fact.synth_cpu's segments"
    )
    args = p.parse_args()
    torch.set_num_threads(args.threads)
    _timings(args)
    if args.data:
        _trained(args.data)
    return 0


if __name__ == "__main__":
    sys.exit(main())
