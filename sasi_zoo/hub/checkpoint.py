"""The network of a training checkpoint (``.ckpt`` written by ``python -m sasi_zoo fit``), safely.

The checkpoint is read with ``weights_only=True`` (``safe_load``); the network is rebuilt from the task's
hyper-parameters (``model``, ``model_args`` and the arguments linked from the data) and its ``net.*``
weights are loaded strictly. A SASI checkpoint whose sub-actions came from a segmenter gives the
deployable ``SASIPipeline``: the segmenter's weights (``sub_actions.segmenter.*``) and its architecture
(``sub_actions._extra_state``, written by ``SegmenterSource``) travel inside the checkpoint, so no file
outside it is read (a moved run folder still loads).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import torch
from torch import nn

from sasi_zoo.hub.artifact import artifact_config, attach_metadata, build_network, load_weights
from sasi_zoo.hub.errors import ArtifactError
from sasi_zoo.hub.safe_load import load_checkpoint
from sasi_zoo.models.registry import list_models
from sasi_zoo.models.sasi_pipeline import SASIPipeline

SEGMENTER_SPEC_KEY = "sub_actions._extra_state"
SEGMENTER_PREFIX = "sub_actions.segmenter."
PREPROCESSING_KEY = "preprocessing"  # written by sasi_zoo.tasks.callbacks.DataSettings


def checkpoint_hparams(ckpt: dict[str, Any], path: Path) -> dict[str, Any]:
    hparams = ckpt.get("hyper_parameters") or {}
    if (
        not isinstance(hparams, dict)
        or "model" not in hparams
        or not isinstance(ckpt.get("state_dict"), dict)
    ):
        raise ArtifactError(
            f"{path}: not a sasi_zoo training checkpoint (no 'model' in its hyper-parameters)"
        )
    if not isinstance(hparams.get("model_args") or {}, dict):
        raise ArtifactError(f"{path}: its hyper-parameter 'model_args' is not a mapping; the file is damaged")
    return dict(hparams)


def checkpoint_preprocessing(ckpt: dict[str, Any]) -> dict[str, Any] | None:
    """The data settings (``BabelDataModule.preprocessing``) stored with the checkpoint, if any."""
    value = ckpt.get(PREPROCESSING_KEY)
    return value if isinstance(value, dict) else None


def sub_action_source(hparams: dict[str, Any], state: dict[str, Any]) -> dict[str, Any] | None:
    """Where a SASI checkpoint's sub-actions came from (None for other tasks)."""
    if hparams["model"] not in list_models(module="sasi"):
        return None
    if hparams.get("sub_action_source", "segmenter") == "ground_truth":
        return {"kind": "ground_truth", "segmentation_accuracy": hparams.get("segmentation_accuracy", 1.0)}
    spec = state.get(SEGMENTER_SPEC_KEY) or {}
    name = Path(spec["source"]).name if spec.get("source") else None  # the file, not a local path
    return {"kind": "segmenter", "architecture": spec.get("architecture"), "checkpoint": name}


def module_from_checkpoint(
    path: str | Path, map_location: str | torch.device = "cpu", **overrides: Any
) -> nn.Module:
    """The eval-mode network (a ``SASIPipeline`` for SASI with a segmenter) of a training checkpoint."""
    path = Path(path)
    ckpt = load_checkpoint(path, map_location)
    hparams = checkpoint_hparams(ckpt, path)
    state = ckpt["state_dict"]
    args = {**(hparams.get("model_args") or {}), **linked_args(hparams), **overrides}
    net = build_network(str(hparams["model"]), args, path)
    prefix = "net."
    load_weights(
        net, {k[len(prefix) :]: v for k, v in state.items() if k.startswith(prefix)}, overrides, path
    )
    module: nn.Module = net
    source = sub_action_source(hparams, state)
    if source is not None and source["kind"] == "segmenter":
        module = SASIPipeline(
            net, segmenter_from_state(state, path), state[SEGMENTER_SPEC_KEY].get("num_frames")
        )
    config = artifact_config(
        module,
        label_maps=hparams.get("label_maps"),
        preprocessing=checkpoint_preprocessing(ckpt),
        sub_action_source=source,
        checkpoint=str(path),
    )
    return attach_metadata(module, config)


def segmenter_from_state(state: dict[str, Any], path: Path) -> nn.Module:
    """The frozen segmenter stored in a SASI task's state dict."""
    spec = state.get(SEGMENTER_SPEC_KEY)
    if not isinstance(spec, dict) or "architecture" not in spec:
        raise ValueError(
            f"{path}: this SASI checkpoint holds the segmenter's weights but not its architecture "
            f"({SEGMENTER_SPEC_KEY}); it was written by an older sasi_zoo: re-run `test` with the segmenter "
            "checkpoint in place and save it again"
        )
    seg = build_network(str(spec["architecture"]), dict(spec.get("model_args") or {}), path)
    weights = {k[len(SEGMENTER_PREFIX) :]: v for k, v in state.items() if k.startswith(SEGMENTER_PREFIX)}
    load_weights(seg, weights, None, f"{path} (segmenter)")
    return seg.eval().requires_grad_(False)


def linked_args(hparams: dict[str, Any]) -> dict[str, Any]:
    """The constructor arguments a task links from the data rather than storing in ``model_args``: the
    segmenters' ``num_sub_actions``/``max_sub_actions``/``in_channels`` (``SegmentationTask``), the
    recognition networks' ``num_classes``/``in_channels``, plus the label maps for SASI (``SASITask``)
    and the class descriptions made from them for GAP (``GAPTask``)."""
    name = hparams["model"]
    if name in list_models(module="segmenters"):
        keys: tuple[str, ...] = ("num_sub_actions", "max_sub_actions", "in_channels")
    else:
        keys = ("num_classes", "in_channels")
        if name in list_models(module="sasi"):
            keys += ("label_maps",)
    args = {k: hparams[k] for k in keys if k in hparams}
    label_maps = hparams.get("label_maps")
    model_args = hparams.get("model_args") or {}
    if name in list_models(module="gap") and label_maps and "class_descriptions" not in model_args:
        from sasi_zoo.models.gap_descriptions import class_descriptions

        args["class_descriptions"] = class_descriptions(list(label_maps["actions"]))
    return args
