"""What the bench runs: each model as a :class:`Subject` (a module, its inputs, and for SASI its parts).

* backbones (and GAP, whose text branch is for training only): ``net(x)``;
* segmenters (``fact``, ``framewise``): ``net(x, valid_len)``, the whole sequence observed;
* SASI: a :class:`~sasi_zoo.models.sasi_pipeline.SASIPipeline`, FACT inside, the label texts served from
  the cached table (so the text tower's size does not matter at inference: the bench builds a one-layer
  tower with CLIP ViT-B-32's 512-d output, whose table stands in for the real one), timed as a whole and
  split into segmenter, text lookup, backbone, and fusion + head;
* a model folder, ``.ckpt`` or Hub id (``sasi_zoo.from_pretrained``), named by its source.

Untrained models are built after ``torch.manual_seed(0)``, so a bench is repeatable. Segmenters and SASI
also record ``segments``, the number of segments the segmenter predicts on the bench input: FACT's cost
grows with it (its TDU block runs a BiGRU over the segments).

Paper-sized by default (each builder's defaults, ``num_classes`` actions, ``num_sub_actions`` sub-action
classes with ``"none"``); ``tiny=True`` uses the registered test-sized configurations (CI).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import torch
from torch import Tensor, nn

from sasi_zoo.core.batch import IGNORE_INDEX
from sasi_zoo.models.registry import create_model, list_models, tiny_config
from sasi_zoo.models.sasi_pipeline import SASIPipeline

SEGMENTERS = ("fact", "framewise")
TABLE_TEXT = {"width": 64, "layers": 1, "heads": 1, "output_dim": 512}  # ViT-B-32's output width
ALIASES = ("sasi",)  # ``sasi(backbone=...)`` is ``sasi_ctrgcn`` by default: not benched twice


@dataclass
class Subject:
    """One benched model: ``module(*inputs)``; ``components`` time its parts on precomputed inputs."""

    name: str
    module: nn.Module
    inputs: tuple[Tensor, ...]
    kind: str
    components: dict[str, Callable[[], Any]] = field(default_factory=dict)
    segments: int | None = None  # segments the segmenter predicts on the first input (segmenters, SASI)


def default_models() -> list[str]:
    """Every registered model except aliases."""
    return [n for n in list_models() if n not in ALIASES]


def select(patterns: list[str] | None) -> list[str]:
    """Registered names matching the shell patterns (all by default); an unmatched pattern is an error."""
    if not patterns:
        return default_models()
    chosen: list[str] = []
    for pattern in patterns:
        found = [n for n in list_models(pattern) if n not in ALIASES or n == pattern]
        if not found:
            raise SystemExit(f"bench: no registered model matches {pattern!r}; see sasi_zoo.list_models()")
        chosen.extend(n for n in found if n not in chosen)
    return chosen


def label_maps(num_classes: int, num_sub_actions: int) -> dict[str, list[str]]:
    """Placeholder label texts (only their count matters for speed)."""
    subs = ["none", *(f"sub-action {i}" for i in range(1, num_sub_actions))]
    return {"actions": [f"action {i}" for i in range(num_classes)], "sub_actions": subs}


@dataclass
class BuildOptions:
    num_classes: int = 60
    in_channels: int = 3
    num_sub_actions: int = 58
    max_sub_actions: int = 8
    tiny: bool = False
    segmenter_frames: int | None = None  # SASIPipeline.segmenter_frames: FACT on fewer frames than T


def build(name: str, frames: int, batch: int, device: torch.device, opts: BuildOptions) -> Subject:
    """The subject of a registered model name, in eval mode on ``device``."""
    torch.manual_seed(0)
    if name.startswith("sasi"):
        return _sasi(name, frames, batch, device, opts)
    if name in SEGMENTERS:
        net = _segmenter(name, opts, None)
        x = _skeletons(batch, opts.in_channels, frames, net.num_joints, net.num_persons)
        return _segmenter_subject(name, net, x, device)
    kwargs = tiny_config(name) if opts.tiny else {}
    kwargs.update(num_classes=opts.num_classes, in_channels=opts.in_channels)
    net = create_model(name, **kwargs)
    inputs = net.example_inputs(batch_size=batch, num_frames=frames)
    return _subject(name, net, tuple(inputs), "backbone", device)


def from_source(source: str, frames: int, batch: int, device: torch.device) -> Subject:
    """A trained model from a folder, ``.ckpt`` or Hub id (``sasi_zoo.from_pretrained``)."""
    import sasi_zoo

    net = sasi_zoo.from_pretrained(source, map_location=device)
    if isinstance(net, SASIPipeline):
        sasi = net.sasi
        x = _skeletons(
            batch, sasi.backbone.in_channels, frames, sasi.backbone.num_joints, sasi.backbone.num_persons
        )
        return _pipeline_subject(source, net, x, _full(batch, frames), device)
    if hasattr(net, "predict_sub_actions"):
        x = _skeletons(batch, net.in_channels, frames, net.num_joints, net.num_persons)
        return _segmenter_subject(source, net, x, device)
    return _subject(
        source, net, tuple(net.example_inputs(batch_size=batch, num_frames=frames)), "backbone", device
    )


def _segmenter(name: str, opts: BuildOptions, num_sub_actions: int | None) -> nn.Module:
    kwargs: dict[str, Any] = tiny_config(name) if opts.tiny else {}
    if not opts.tiny or num_sub_actions is not None:
        kwargs["num_sub_actions"] = num_sub_actions or opts.num_sub_actions
    if not opts.tiny:
        kwargs["max_sub_actions"] = opts.max_sub_actions
    return create_model(name, in_channels=opts.in_channels, **kwargs)


def _sasi(name: str, frames: int, batch: int, device: torch.device, opts: BuildOptions) -> Subject:
    if opts.tiny:
        kwargs = tiny_config(name)
    else:
        maps = label_maps(opts.num_classes, opts.num_sub_actions)
        kwargs = {"num_classes": opts.num_classes, "label_maps": maps, "text_config": TABLE_TEXT}
    kwargs.update(in_channels=opts.in_channels, freeze_text=True)
    sasi = create_model(name, **kwargs)
    segmenter = _segmenter("fact", opts, sasi.num_sub_actions)
    pipeline = SASIPipeline(sasi, segmenter, opts.segmenter_frames)
    bb = sasi.backbone
    x = _skeletons(batch, opts.in_channels, bb.fixed_num_frames or frames, bb.num_joints, bb.num_persons)
    return _pipeline_subject(name, pipeline, x, _full(batch, x.shape[2]), device)


def _pipeline_subject(name: str, pipeline: SASIPipeline, x: Tensor, valid_len: Tensor, device) -> Subject:
    """The pipeline and its four parts, each fed the outputs of the one before (computed once here)."""
    subject = _subject(name, pipeline, (x, valid_len), "sasi", device)
    pipeline, (x, valid_len) = subject.module, subject.inputs
    sasi = pipeline.sasi
    with torch.inference_mode():
        sub = pipeline.sub_actions(x, valid_len)
        labels, mask = sasi.fill_empty(sub["sub_labels"], sub["sub_mask"])
        sasi.embed_labels(labels)  # builds the cached table once
        tokens = sasi.skeleton_tokens(x)
        t_sub, _ = sasi.embed_labels(labels)
    subject.segments = count_segments(sub["frame_labels"])
    subject.components = {
        "segmenter": lambda: pipeline.sub_actions(x, valid_len),
        "text lookup": lambda: sasi.embed_labels(*sasi.fill_empty(sub["sub_labels"], sub["sub_mask"])[:1]),
        "backbone": lambda: sasi.skeleton_tokens(x),
        "fusion and head": lambda: sasi.classify(tokens, t_sub, mask),
    }
    return subject


def _segmenter_subject(name: str, net: nn.Module, x: Tensor, device) -> Subject:
    subject = _subject(name, net, (x, _full(x.shape[0], x.shape[2])), "segmenter", device)
    with torch.inference_mode():
        subject.segments = count_segments(subject.module.predict_sub_actions(*subject.inputs)["frame_labels"])
    return subject


def count_segments(frame_labels: Tensor) -> int:
    """The runs of equal labels in the observed frames of the first sequence."""
    labels = frame_labels[0][frame_labels[0] != IGNORE_INDEX]
    return int((labels[1:] != labels[:-1]).sum()) + 1 if labels.numel() else 0


def _subject(name: str, net: nn.Module, inputs: tuple[Tensor, ...], kind: str, device) -> Subject:
    net = net.to(device).eval().requires_grad_(False)
    return Subject(name, net, tuple(t.to(device) for t in inputs), kind)


def _skeletons(batch: int, channels: int, frames: int, joints: int, persons: int) -> Tensor:
    """Smooth motion: a random pose drifting by a small random walk.

    A segmenter's cost depends on what it sees: FACT's TDU block runs its BiGRU once per predicted segment.
    On white noise an untrained FACT predicts a new segment almost every frame (192 at T = 500), which no
    segmenter does on real motion; on smooth motion it predicts one or a few
    (``benchmarks/segmenter_input_speed.py``).
    """
    g = torch.Generator().manual_seed(0)
    pose = torch.randn(batch, channels, 1, joints, persons, generator=g)
    return pose + (0.05 * torch.randn(batch, channels, frames, joints, persons, generator=g)).cumsum(2)


def _full(batch: int, frames: int) -> Tensor:
    return torch.full((batch,), frames, dtype=torch.long)
