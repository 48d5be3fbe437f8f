"""Save and load networks as Hugging Face style folders: ``config.json`` + ``model.safetensors``.

The config holds the registered model name, its JSON-able constructor arguments and the label maps, so
``from_pretrained`` rebuilds the network with ``create_model`` and loads the weights strictly (a key
mismatch is an error, never silently ignored). The source is a local folder, a Lightning checkpoint
written by ``python -m sasi_zoo fit``, or a Hub repository id (``user/name``, optionally ``@revision``).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import torch
from safetensors.torch import load_file, save
from torch import nn

from sasi_zoo import __version__
from sasi_zoo.core.io import atomic_write_bytes, atomic_write_json, atomic_write_text
from sasi_zoo.models.registry import create_model, list_models

CONFIG_NAME = "config.json"
WEIGHTS_NAME = "model.safetensors"


def save_pretrained(
    model: nn.Module,
    folder: str | Path,
    label_maps: dict[str, list[str]] | None = None,
    model_card: str | None = None,
) -> Path:
    """Write ``model`` (built by ``create_model``) to ``folder``; files are replaced atomically."""
    if not hasattr(model, "model_name"):
        raise ValueError("save_pretrained needs a network made by sasi_zoo.create_model")
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    config = {
        "architecture": model.model_name,
        "model_args": model.model_args,
        "label_maps": label_maps,
        "library_name": "sasi_zoo",
        "sasi_zoo_version": __version__,
    }
    atomic_write_json(folder / CONFIG_NAME, config)
    state = {k: v.detach().contiguous().cpu() for k, v in model.state_dict().items()}
    atomic_write_bytes(folder / WEIGHTS_NAME, save(state))
    if model_card is not None:
        atomic_write_text(folder / "README.md", model_card)
    return folder


def from_pretrained(source: str | Path, map_location: str = "cpu", **overrides: Any) -> nn.Module:
    """Rebuild a network from a folder, a ``.ckpt`` file or a Hub repo id; returns it in eval mode.

    ``overrides`` replace constructor arguments (for instance ``num_classes`` to fine-tune; the
    classifier weights are then skipped and must be trained).
    """
    path = Path(source)
    if path.suffix == ".ckpt" and path.is_file():
        return _from_lightning_checkpoint(path, map_location, overrides)
    folder = path if path.is_dir() else _download(str(source))
    config = json.loads((folder / CONFIG_NAME).read_text())
    model = create_model(config["architecture"], **{**config["model_args"], **overrides})
    state = load_file(str(folder / WEIGHTS_NAME), device=map_location)
    _load_state(model, state, overrides)
    model.label_maps = config.get("label_maps")
    return model.eval()


def _from_lightning_checkpoint(path: Path, map_location: str, overrides: dict[str, Any]) -> nn.Module:
    ckpt = torch.load(path, map_location=map_location, weights_only=False)
    hparams = ckpt.get("hyper_parameters", {})
    if "model" not in hparams:
        raise ValueError(f"{path}: not a sasi_zoo training checkpoint (no 'model' in its hyper-parameters)")
    args = {**(hparams.get("model_args") or {}), **_linked_args(hparams), **overrides}
    model = create_model(hparams["model"], **args)
    prefix = "net."
    state = {k[len(prefix) :]: v for k, v in ckpt["state_dict"].items() if k.startswith(prefix)}
    _load_state(model, state, overrides)
    model.label_maps = hparams.get("label_maps")
    return model.eval()


def _linked_args(hparams: dict[str, Any]) -> dict[str, Any]:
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


def _load_state(model: nn.Module, state: dict[str, torch.Tensor], overrides: dict[str, Any]) -> None:
    if "num_classes" in overrides:
        own = model.state_dict()
        state = {k: v for k, v in state.items() if k in own and own[k].shape == v.shape}
        model.load_state_dict(state, strict=False)
        return
    missing, unexpected = model.load_state_dict(state, strict=False)
    if missing or unexpected:
        raise RuntimeError(
            f"weights do not match the architecture: missing {sorted(missing)[:5]}, "
            f"unexpected {sorted(unexpected)[:5]}; was the checkpoint written by another sasi_zoo version?"
        )


def _download(repo: str) -> Path:
    from huggingface_hub import snapshot_download
    from huggingface_hub.errors import LocalEntryNotFoundError

    repo_id, _, revision = repo.partition("@")
    try:
        files = [CONFIG_NAME, WEIGHTS_NAME]
        return Path(snapshot_download(repo_id, revision=revision or None, allow_patterns=files))
    except LocalEntryNotFoundError as err:
        raise FileNotFoundError(
            f"{repo!r} is neither a local folder nor a cached Hub repository, and the Hub cannot be reached "
            "(HF_HUB_OFFLINE is set or there is no network). Download the folder elsewhere and pass its path."
        ) from err
