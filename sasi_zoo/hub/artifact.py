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
  paper-sized CLIP tower costs seconds per vocabulary on a CPU). In a full artifact the tower's weights
  stay in ``model.safetensors``: the model can be fine-tuned (and the cache recomputes the table from the
  tower when the module moves to another device). The file records its label texts, checked at loading.

Inference-only artifacts (``save_pretrained(..., inference=True)``): ``model.safetensors`` holds no text
tower (SASI's label embedder, GAP's training-only text branch); ``model_args`` records
``text_table={"dim", "context_length"}`` so that loading builds the network with a table-only
``LabelEmbedder`` (no Sentence-BERT or CLIP weights, no download) filled from ``text_table.safetensors``:
the same logits as the full artifact. ``config.json`` says ``"inference_only": true``; such a network
cannot be trained (it says so at the first training-mode call) and its vocabulary is fixed (an override
that changes the label texts is refused).

``dtype="float16"``: every floating weight and table is stored in half precision (``"storage_dtype"`` in
``config.json``; a value beyond the float16 range is refused) and loaded back into the float32 network
(``tests/test_hub_inference.py`` states the tolerance).

Loading is strict: a missing or unexpected weight is an error, except for the classifier when
``num_classes`` is overridden (re-initialised, every other weight loaded and checked). A damaged folder (a
cut or non-UTF-8 ``config.json``, ``model_args`` that do not build, a cut safetensors file, weights of the
wrong shape) is an ``ArtifactError`` naming the file, the original exception chained (issue 13).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import torch
from safetensors import safe_open
from safetensors.torch import load_file, save
from torch import Tensor, nn

from sasi_zoo import __version__
from sasi_zoo.core.io import atomic_write_bytes, atomic_write_json, atomic_write_text
from sasi_zoo.hub.cards import build_card
from sasi_zoo.hub.errors import ArtifactError, reason
from sasi_zoo.models.registry import create_model
from sasi_zoo.models.sasi_pipeline import SASIPipeline
from sasi_zoo.models.text.cache import LabelEmbedder

CONFIG_NAME = "config.json"
WEIGHTS_NAME = "model.safetensors"
CARD_NAME = "README.md"
SEGMENTER_DIR = "segmenter"
TEXT_TABLE_NAME = "text_table.safetensors"
FORMAT_VERSION = 1
INHERITED = ("label_maps", "preprocessing", "results", "recipe", "sub_action_source", "license")
STORAGE_DTYPES = {"float32": torch.float32, "float16": torch.float16}


def network_of(module: nn.Module) -> nn.Module:
    """The registered network inside ``module`` (the SASI network of a pipeline)."""
    net = module.sasi if isinstance(module, SASIPipeline) else module
    if not hasattr(net, "model_name") or not hasattr(net, "model_args"):
        raise ValueError(
            f"{type(net).__name__} was not made by sasi_zoo.create_model (no model_name/model_args): "
            "build it with create_model or load it with from_pretrained"
        )
    return net


def label_embedders(net: nn.Module) -> dict[str, LabelEmbedder]:
    """The text branches of a network by state-dict prefix (``labels`` for SASI, ``text`` for GAP)."""
    return {name: m for name, m in net.named_modules() if isinstance(m, LabelEmbedder)}


def inference_args(net: nn.Module) -> dict[str, Any]:
    """``net.model_args`` of its inference-only version: ``text_table`` set when it has a text branch."""
    args = dict(net.model_args)
    for emb in label_embedders(net).values():
        args["text_table"] = {"dim": emb.output_dim, "context_length": emb.context_length}
    return args


def artifact_config(
    module: nn.Module, inference: bool = False, dtype: str = "float32", **metadata: Any
) -> dict[str, Any]:
    """The ``config.json`` of ``module``. ``inference``: drop the text tower (see the module doc);
    ``dtype``: storage precision (``"float32"`` or ``"float16"``). ``metadata``: ``label_maps``,
    ``preprocessing``, ``results``, ``recipe``, ``sub_action_source``, ``license`` (and any other JSON-able
    key); what is not given (or None) is taken from the module's own metadata (a loaded model keeps its
    label maps, data settings, results)."""
    if dtype not in STORAGE_DTYPES:
        raise ValueError(f"storage dtype must be one of {sorted(STORAGE_DTYPES)}, got {dtype!r}")
    net = network_of(module)
    model_args = inference_args(net) if inference else dict(net.model_args)
    inference_only = "text_table" in model_args
    dropped = label_embedders(net).values() if inference_only else ()
    num_parameters = sum(p.numel() for p in module.parameters())
    num_parameters -= sum(p.numel() for emb in dropped for p in emb.parameters())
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
        "model_args": model_args,
        **inherited,
        **given,
        "num_parameters": num_parameters,
        "inference_only": inference_only,
        "storage_dtype": dtype,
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
    dtype = config.get("storage_dtype", "float32")
    state = _plain_state(net)
    if config.get("inference_only"):
        dropped = tuple(f"{name}." for name in label_embedders(net))
        state = {k: v for k, v in state.items() if not k.startswith(dropped)}
    atomic_write_bytes(folder / WEIGHTS_NAME, save(stored(state, dtype, folder / WEIGHTS_NAME)))
    if isinstance(module, SASIPipeline):
        seg = module.segmenter
        seg_config = artifact_config(
            seg,
            dtype=dtype,
            label_maps=config.get("label_maps"),
            preprocessing=config.get("preprocessing"),
            results={},
        )
        write_artifact(seg, folder / SEGMENTER_DIR, seg_config)
        atomic_write_text(folder / SEGMENTER_DIR / CARD_NAME, str(build_card(seg_config)))
    tables = text_tables(net)
    if tables:
        texts = {"texts": json.dumps(net.labels.texts)}
        atomic_write_bytes(
            folder / TEXT_TABLE_NAME, save(stored(tables, dtype, folder / TEXT_TABLE_NAME), texts)
        )
    atomic_write_json(folder / CONFIG_NAME, config)
    return folder


def stored(tensors: dict[str, Tensor], dtype: str, source: Path) -> dict[str, Tensor]:
    """``tensors`` with every floating one cast to the storage ``dtype``; refuses values it cannot hold."""
    target = STORAGE_DTYPES[dtype]
    out = {}
    for key, value in tensors.items():
        if value.is_floating_point() and value.dtype != target:
            cast = value.to(target)
            if not bool(torch.isfinite(cast)[torch.isfinite(value)].all()):
                raise ValueError(
                    f"{source}: {key} has values beyond the {dtype} range; store this model as float32"
                )
            value = cast
        out[key] = value
    return out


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
        config = json.loads(path.read_text(encoding="utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError) as err:
        raise ArtifactError(
            f"{path}: config.json is not valid JSON ({reason(err)}); the file is damaged: save or download "
            "the model folder again"
        ) from err
    if not isinstance(config, dict) or "architecture" not in config or "model_args" not in config:
        raise ArtifactError(f"{path}: not a sasi_zoo config (needs 'architecture' and 'model_args')")
    if not isinstance(config["architecture"], str) or not isinstance(config["model_args"], dict):
        raise ArtifactError(
            f"{path}: 'architecture' must be a model name and 'model_args' an object, found "
            f"{type(config['architecture']).__name__} and {type(config['model_args']).__name__}"
        )
    return config


def build_network(name: str, args: dict[str, Any], source: Path) -> nn.Module:
    """``create_model(name, **args)``; any failure is an ``ArtifactError`` naming ``source``."""
    if "." in name:  # a pretrained tag would load another artifact, not build this one
        raise ArtifactError(f"{source}: architecture {name!r} is not a registered model name")
    try:
        return create_model(name, **args)
    except Exception as err:  # the builders' own checks raise anything: TypeError, ZeroDivisionError, ...
        raise ArtifactError(f"{source}: model_args do not build {name!r}: {reason(err)}") from err


def read_safetensors(path: Path, map_location: str | torch.device = "cpu") -> dict[str, Tensor]:
    """The tensors of the safetensors file ``path``; a damaged file is an ``ArtifactError`` naming it."""
    try:
        return load_file(str(path), device=str(map_location))
    except Exception as err:  # SafetensorError, or an OSError/RuntimeError from a cut file
        raise ArtifactError(
            f"{path}: {path.name} is damaged or truncated ({reason(err)}); save or download the model "
            "folder again"
        ) from err


def read_artifact(
    folder: str | Path, map_location: str | torch.device = "cpu", **overrides: Any
) -> nn.Module:
    """The eval-mode module stored in ``folder``, with ``label_maps``, ``preprocessing`` and
    ``pretrained_config`` attributes; ``overrides`` replace constructor arguments (``num_classes``)."""
    folder = Path(folder)
    config = read_config(folder)
    if config.get("storage_dtype", "float32") not in STORAGE_DTYPES:
        raise ValueError(f"{folder / CONFIG_NAME}: unknown storage_dtype {config['storage_dtype']!r}")
    net = build_network(config["architecture"], {**config["model_args"], **overrides}, folder / CONFIG_NAME)
    weights = folder / WEIGHTS_NAME
    if not weights.is_file():
        raise FileNotFoundError(f"{weights} not found: the model folder {folder} is incomplete")
    state = read_safetensors(weights, map_location)  # float16 is cast by load_state_dict
    load_weights(net, state, overrides, source=weights)
    table_file = folder / TEXT_TABLE_NAME
    table_only = getattr(getattr(net, "labels", None), "table_only", False)
    if table_only and not table_file.is_file():
        raise FileNotFoundError(
            f"{table_file} not found: the inference-only model folder {folder} has no text tower without it"
        )
    if table_file.is_file() and (table_only or not overrides):
        install_text_tables(net, table_file, map_location)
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


def install_text_tables(net: nn.Module, source: Path, map_location: str | torch.device = "cpu") -> None:
    """Put the label-embedding tables of ``source`` into SASI's label embedder (its cache, never recomputed
    in eval mode, or the fixed table of an inference-only network), in the network's precision."""
    labels = net.labels
    tables = read_safetensors(source, map_location)
    with safe_open(str(source), framework="pt") as f:
        texts = (f.metadata() or {}).get("texts")
    try:
        texts = None if texts is None else json.loads(texts)
    except json.JSONDecodeError as err:
        raise ArtifactError(f"{source}: its label texts are not valid JSON; the file is damaged") from err
    if texts is not None and texts != labels.texts:
        raise ValueError(
            f"{source}: the stored label embeddings are of other label texts than this network's "
            "(label_maps, prompt or num_classes changed); an inference-only model cannot change its labels: "
            "load the full artifact"
        )
    dtype = next(iter(net.parameters())).dtype
    tables = {k: v.to(dtype) if v.is_floating_point() else v for k, v in tables.items()}
    if "table" not in tables or tables["table"].shape[0] != labels.vocab_size:
        raise ArtifactError(
            f"{source}: {len(tables.get('table', ()))} label embeddings, vocabulary {labels.vocab_size}"
        )
    labels.set_table(tables["table"], tables.get("token_features"), tables.get("token_mask"))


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
    try:
        missing, unexpected = net.load_state_dict(state, strict=False)
    except RuntimeError as err:  # a shape that does not fit (damaged file or other model_args)
        raise ArtifactError(
            f"{source or 'weights'}: the weights do not fit the architecture: {reason(err)}"
        ) from err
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
