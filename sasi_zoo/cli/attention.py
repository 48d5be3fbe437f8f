"""``python -m sasi_zoo attention --checkpoint CKPT --out DIR [--samples 0 1 2 3] [--ratio 1.0]``.

The paper's Fig. 4: for chosen test samples, SASI's cross-attention weights ``softmax(QK^T/sqrt(d_k))``
projected onto the motion timeline, with the sub-action spans and labels and the holistic label.

Projection: the weights ``(heads, T', L)`` are averaged over heads and over the query time steps, giving
one weight per sub-action slot; each slot is drawn over the frames of its sub-action span. The spans are
the runs of the source's per-frame labels (the ground truth for ``sub_action_source=ground_truth``, the
segmenter's frame predictions for ``segmenter``), matched to the slots in order by label; a slot without
a matching run (an injected error) has no span. The data settings come from the run's ``config.yaml``
(LightningCLI saves it beside the ``checkpoints`` folder; ``--config`` to give another), ``--data-root``
overrides its root. One PNG per sample, ``<out>/attention_<index>_sid<sid>.png``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

import numpy as np
import torch
import yaml
from torch import Tensor

from sasi_zoo.core.batch import IGNORE_INDEX, NONE_INDEX


def parse_args(argv: list[str]) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog="python -m sasi_zoo attention", description=__doc__.split("\n\n")[1])
    p.add_argument(
        "--checkpoint", required=True, help="a SASITask checkpoint (.ckpt) with cross-attention fusion"
    )
    p.add_argument("--out", required=True, help="folder for the PNG files")
    p.add_argument("--samples", type=int, nargs="+", default=[0, 1, 2, 3], help="test-set indices")
    p.add_argument("--ratio", type=float, default=1.0, help="observation ratio of the shown samples")
    p.add_argument("--split", default="test", choices=["train", "val", "test"])
    p.add_argument(
        "--config", default=None, help="the run's config.yaml (default: found beside the checkpoint)"
    )
    p.add_argument("--data-root", default=None, help="override data.init_args.root of the config")
    return p.parse_args(argv)


def find_config(checkpoint: Path, config: str | None) -> Path:
    if config:
        return Path(config)
    for folder in (checkpoint.parent, checkpoint.parent.parent):
        if (folder / "config.yaml").is_file():
            return folder / "config.yaml"
    raise FileNotFoundError(
        f"no config.yaml beside {checkpoint} or in its parent folder: pass the run's config with --config"
    )


def build_datamodule(config: Path, root: str | None, ratio: float) -> Any:
    from sasi_zoo.data import BabelDataModule

    data = (yaml.safe_load(config.read_text()) or {}).get("data") or {}
    init_args = dict(data.get("init_args") or {})
    if root is not None:
        init_args["root"] = root
    init_args["test_ratios"] = [ratio]
    init_args["val_ratio"] = ratio
    return BabelDataModule(**init_args)


def spans_of(frame_labels: Tensor) -> list[tuple[int, int, int]]:
    """Runs ``(label, start, end)`` (end exclusive) of real sub-action labels in a frame-label row."""
    runs: list[tuple[int, int, int]] = []
    values = frame_labels.tolist()
    start = 0
    for f in range(1, len(values) + 1):
        if f == len(values) or values[f] != values[start]:
            if values[start] not in (NONE_INDEX, IGNORE_INDEX):
                runs.append((values[start], start, f))
            start = f
    return runs


def match_slots(labels: list[int], runs: list[tuple[int, int, int]]) -> list[tuple[int, int] | None]:
    """For each slot, the span of the next unused run with its label (in order); a repeat of the previous
    slot's label with no run of its own (repeats merge into one run of frame labels) shares that run;
    otherwise None."""
    out: list[tuple[int, int] | None] = []
    pos = 0
    for k, label in enumerate(labels):
        hit = next((j for j in range(pos, len(runs)) if runs[j][0] == label), None)
        if hit is None:
            out.append(out[-1] if k and labels[k - 1] == label else None)
        else:
            out.append(runs[hit][1:])
            pos = hit + 1
    return out


def plot_sample(
    path: Path,
    slot_weights: np.ndarray,
    labels: list[str],
    spans: list[tuple[int, int] | None],
    num_frames: int,
    valid_len: int,
    title: str,
) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    timeline = np.zeros(num_frames)
    for w, span in zip(slot_weights, spans):
        if span is not None:
            timeline[span[0] : span[1]] = w
    fig, (ax_a, ax_s) = plt.subplots(
        2, 1, figsize=(10, 3.2), sharex=True, gridspec_kw={"height_ratios": [1, 1.3]}
    )
    im = ax_a.imshow(
        timeline[None, :],
        aspect="auto",
        cmap="viridis",
        extent=(0, num_frames, 0, 1),
        vmin=0,
        vmax=max(float(slot_weights.max()), 1e-6),
    )
    ax_a.set_yticks([])
    ax_a.set_ylabel("attention")
    fig.colorbar(im, ax=[ax_a, ax_s], fraction=0.03, pad=0.01)
    colors = plt.get_cmap("tab20")
    for k, (name, span, w) in enumerate(zip(labels, spans, slot_weights)):
        if span is None:
            continue
        ax_s.barh(0, span[1] - span[0], left=span[0], height=0.8, color=colors(k % 20), edgecolor="black")
        ax_s.text((span[0] + span[1]) / 2, 0, f"{name}\n{w:.2f}", ha="center", va="center", fontsize=7)
    if valid_len < num_frames:
        ax_s.axvline(valid_len, color="red", linestyle="--", linewidth=1)
    missing = [f"{n} ({w:.2f})" for n, s, w in zip(labels, spans, slot_weights) if s is None]
    ax_s.set_yticks([])
    ax_s.set_xlim(0, num_frames)
    ax_s.set_xlabel("frame" + (f"   (slots without a span: {', '.join(missing)})" if missing else ""))
    ax_a.set_title(title, fontsize=9)
    fig.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(fig)


def main(argv: list[str]) -> int:
    args = parse_args(argv)
    from sasi_zoo.tasks.sasi import SASITask

    checkpoint = Path(args.checkpoint)
    if not checkpoint.is_file():
        raise FileNotFoundError(f"checkpoint {checkpoint} does not exist")
    hparams = torch.load(checkpoint, map_location="cpu", weights_only=True).get("hyper_parameters") or {}
    if "sub_action_source" not in hparams:
        print(
            f"error: {checkpoint} is not a SASI checkpoint (model {hparams.get('model')!r}): attention maps "
            "need a SASITask checkpoint (recipes/sasi_*.yaml)",
            file=sys.stderr,
        )
        return 2
    task = SASITask.load_from_checkpoint(str(checkpoint), map_location="cpu").eval()
    dm = build_datamodule(find_config(checkpoint, args.config), args.data_root, args.ratio)
    ds = dm.dataset(args.split, args.ratio)
    bad = [i for i in args.samples if not 0 <= i < len(ds)]
    if bad:
        raise IndexError(f"--samples {bad} out of range: the {args.split} split has {len(ds)} samples")
    batch = torch.utils.data.default_collate([ds[i] for i in args.samples])
    actions, subs = task.hparams.label_maps["actions"], task.hparams.label_maps["sub_actions"]
    with torch.no_grad():
        source = task.sub_action_inputs(batch)
        labels, mask = task.net.fill_empty(source["sub_labels"], source["sub_mask"])
        logits, attn = task.net.forward_with_attention(batch["x"], labels, mask)
    if attn is None:
        raise ValueError(
            f"{checkpoint}: fusion {task.net.fusion.__class__.__name__} has no attention weights"
        )
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    weights = attn.mean(dim=(1, 2))  # (N, L): over heads and query time steps
    for row, index in enumerate(args.samples):
        slots = labels[row][mask[row]].tolist()
        spans = match_slots(slots, spans_of(source["frame_labels"][row]))
        y, pred = int(batch["y"][row]), int(logits[row].argmax())
        title = (
            f"sample {index} (sid {int(batch['sid'][row])}), OR {round(100 * args.ratio)}%: holistic "
            f"'{actions[y]}', predicted '{actions[pred]}'"
        )
        path = out / f"attention_{index}_sid{int(batch['sid'][row])}.png"
        plot_sample(
            path,
            weights[row][mask[row]].numpy(),
            [subs[s] for s in slots],
            spans,
            batch["x"].shape[2],
            int(batch["valid_len"][row]),
            title,
        )
        print(path)
    return 0
