"""One trained model = one folder: ``config.json`` + ``model.safetensors`` (+ ``README.md``, the card).

``config.json`` holds everything needed to rebuild and use the network without the code that trained it:
the registered ``architecture`` and its complete constructor arguments ``model_args`` (``create_model``
records them), the ``label_maps``, the ``preprocessing`` of its training data
(``BabelDataModule.preprocessing``: layout, fps, frames, timestamp channel, centring, OR policy, label
cleansing, dataset identity), the test ``results`` when known, the ``recipe`` and the parameter count.

A SASI model is stored as the deployable :class:`~sasi_zoo.models.sasi_pipeline.SASIPipeline`:

* ``segmenter/``: the frozen segmenter it was trained with, itself a complete model folder (card included,
  loadable on its own); ``config.json`` names it under ``"segmenter": {"folder", "num_frames"}``.
* ``text_table.safetensors``: the text embedding of every label (sub-actions then actions; with
  ``text_features="tokens"`` the token features and masks too), computed once from the stored text
  tower. Loading installs it in the network's label cache, so inference never runs the text tower (the
  paper-sized CLIP tower costs seconds per vocabulary on a CPU). The tower's weights stay in
  ``model.safetensors``: loading is strict and the model can be fine-tuned; dropping them to make an
  inference-only file is possible later but not done (the cache recomputes the table from the tower when
  the module moves to another device, which needs the real weights).

Loading is strict: a missing or unexpected weight is an error, except for the classifier when
``num_classes`` is overridden (re-initialised, every other weight loaded and checked).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import torch
from safetensors.torch import load_file, save
from torch import Tensor, nn

from sasi_zoo import __version__
from sasi_zoo.core.io import atomic_write_bytes, atomic_write_json, atomic_write_text
from sasi_zoo.hub.cards import build_card
from sasi_zoo.models.registry import create_model
from sasi_zoo.models.sasi_pipeline import SASIPipeline

CONFIG_NAME = "config.json"
WEIGHTS_NAME = "model.safetensors"
CARD_NAME = "README.md"
SEGMENTER_DIR = "segmenter"
TEXT_TABLE_NAME = "text_table.safetensors"
FORMAT_VERSION = 1
INHERITED = ("label_maps", "preprocessing", "results", "recipe", "sub_action_source", "license")


def network_of(module: nn.Module) -> nn.Module:
    """The registered network inside ``module`` (the SASI network of a pipeline)."""
    net = module.sasi if isinstance(module, SASIPipeline) else module
    if not hasattr(net, "model_name") or not hasattr(net, "model_args"):
        raise ValueError(
            f"{type(net).__name__} was not made by sasi_zoo.create_model (no model_name/model_args): "
            "build it with create_model or load it with from_pretrained"
        )
    return net


def artifact_config(module: nn.Module, **metadata: Any) -> dict[str, Any]:
    """The ``config.json`` of ``module``. ``metadata``: ``label_maps``, ``preprocessing``, ``results``,
    ``recipe``, ``sub_action_source``, ``license`` (and any other JSON-able key); what is not given (or None)
    is taken from the module's own metadata (a loaded model keeps its label maps, data settings, results)."""
    net = network_of(module)
    own = {
        **(getattr(module, "pretrained_config", None) or {}),
        "label_maps": getattr(module, "label_maps", None),
        "preprocessing": getattr(module, "preprocessing", None),
    }
    inherited = {k: own.get(k) for k in INHERITED}
    given = {k: v for k, v in metadata.items() if v is not None}
    config: dict[str, Any] = {
        "library_name": "sasi_zoo",
        "format_version": FORMAT_VERSION,
        "sasi_zoo_version": __version__,
        "architecture": net.model_name,
        "model_args": dict(net.model_args),
        **inherited,
        **given,
        "num_parameters": sum(p.numel() for p in module.parameters()),
    }
    if isinstance(module, SASIPipeline):
        config["segmenter"] = {"folder": SEGMENTER_DIR, "num_frames": module.segmenter_frames}
    json.dumps(config)  # fail here, with the offending value, rather than half-way through writing
    return config


def write_artifact(module: nn.Module, folder: str | Path, config: dict[str, Any]) -> Path:
    """Write ``module``'s weights (and a SASI pipeline's segmenter and text table) and ``config``."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    net = network_of(module)
    atomic_write_bytes(folder / WEIGHTS_NAME, save(_plain_state(net)))
    if isinstance(module, SASIPipeline):
        seg = module.segmenter
        seg_config = artifact_config(
            seg, label_maps=config.get("label_maps"), preprocessing=config.get("preprocessing"), results={}
        )
        write_artifact(seg, folder / SEGMENTER_DIR, seg_config)
        atomic_write_text(folder / SEGMENTER_DIR / CARD_NAME, str(build_card(seg_config)))
    tables = text_tables(net)
    if tables:
        atomic_write_bytes(folder / TEXT_TABLE_NAME, save(tables))
    atomic_write_json(folder / CONFIG_NAME, config)
    return folder


def text_tables(net: nn.Module) -> dict[str, Tensor]:
    """The label-embedding tables of a network with a text branch (SASI; empty for the others):
    ``table`` (pooled, ``(K, D)``) and, for ``text_features="tokens"``, ``token_features`` and
    ``token_mask``."""
    labels = getattr(net, "labels", None)
    if labels is None or not hasattr(labels, "table") or getattr(net, "model_name", "").startswith("gap"):
        return {}
    was_training = labels.training
    labels.eval()
    try:
        tables = {"table": labels.table()}
        if getattr(net, "text_features", "pooled") == "tokens":
            tables["token_features"], tables["token_mask"] = labels.token_table()
    finally:
        labels.train(was_training)
    return {k: v.detach().contiguous().cpu() for k, v in tables.items()}


def read_config(folder: str | Path) -> dict[str, Any]:
    path = Path(folder) / CONFIG_NAME
    if not path.is_file():
        raise FileNotFoundError(f"{path} not found: {folder} is not a sasi_zoo model folder")
    try:
        config = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as err:
        raise ValueError(f"{path}: not valid JSON ({err})") from err
    if not isinstance(config, dict) or "architecture" not in config or "model_args" not in config:
        raise ValueError(f"{path}: not a sasi_zoo config (needs 'architecture' and 'model_args')")
    return config


def read_artifact(
    folder: str | Path, map_location: str | torch.device = "cpu", **overrides: Any
) -> nn.Module:
    """The eval-mode module stored in ``folder``, with ``label_maps``, ``preprocessing`` and
    ``pretrained_config`` attributes; ``overrides`` replace constructor arguments (``num_classes``)."""
    folder = Path(folder)
    config = read_config(folder)
    net = create_model(config["architecture"], **{**config["model_args"], **overrides})
    weights = folder / WEIGHTS_NAME
    if not weights.is_file():
        raise FileNotFoundError(f"{weights} not found: the model folder {folder} is incomplete")
    load_weights(net, load_file(str(weights), device=str(map_location)), overrides, source=weights)
    table_file = folder / TEXT_TABLE_NAME
    if table_file.is_file() and not overrides:
        install_text_tables(net, load_file(str(table_file), device=str(map_location)), table_file)
    if overrides:  # another network now: its arguments, and none of the stored results
        config = {**config, "model_args": dict(net.model_args), "results": None}
    module: nn.Module = net
    if config.get("segmenter"):
        seg = read_artifact(folder / config["segmenter"].get("folder", SEGMENTER_DIR), map_location)
        module = SASIPipeline(net, seg, config["segmenter"].get("num_frames"))
    return attach_metadata(module, config)


def attach_metadata(module: nn.Module, config: dict[str, Any]) -> nn.Module:
    """Set the contract's attributes (``label_maps``, ``preprocessing``, ``pretrained_config``); eval mode."""
    module.label_maps = config.get("label_maps")
    module.preprocessing = config.get("preprocessing")
    module.pretrained_config = config
    return module.eval()


def install_text_tables(net: nn.Module, tables: dict[str, Tensor], source: Path) -> None:
    """Put stored label-embedding tables into SASI's label cache (then never recomputed in eval mode)."""
    labels = net.labels
    if tables["table"].shape[0] != labels.vocab_size:
        raise ValueError(
            f"{source}: {tables['table'].shape[0]} label embeddings, vocabulary {labels.vocab_size}"
        )
    labels._table = tables["table"]
    if "token_features" in tables:
        labels._token_table = tables["token_features"], tables["token_mask"]


def load_weights(
    net: nn.Module, state: dict[str, Tensor], overrides: dict[str, Any] | None = None, source: Any = None
) -> list[str]:
    """Load ``state`` strictly; with a ``num_classes`` override, the weights whose shape changed (the
    classifier) keep their fresh initialisation and every other weight must load. Returns those keys."""
    own = net.state_dict()
    reinit: list[str] = []
    if overrides and "num_classes" in overrides:
        reinit = sorted(k for k, v in state.items() if k in own and own[k].shape != v.shape)
        state = {k: v for k, v in state.items() if k not in reinit}
    missing, unexpected = net.load_state_dict(state, strict=False)
    missing = sorted(set(missing) - set(reinit))
    if missing or unexpected:
        raise RuntimeError(
            f"{source or 'weights'}: the weights do not match the architecture: missing {missing[:5]}, "
            f"unexpected {sorted(unexpected)[:5]}; was it written by another sasi_zoo version?"
        )
    return reinit


def _plain_state(net: nn.Module) -> dict[str, Tensor]:
    state = net.state_dict()
    extra = [k for k, v in state.items() if not isinstance(v, Tensor)]
    if extra:
        raise ValueError(f"{net.model_name}: non-tensor state {extra[:3]} cannot be stored in safetensors")
    return {k: v.detach().contiguous().cpu() for k, v in state.items()}
