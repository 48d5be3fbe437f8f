"""timm-style pretrained configs: ``<model>.<tag>`` ids, each naming a weight source, recipe, data, numbers.

A source is ``hf-hub:ORG/NAME[@REV]`` (a Hub model repository) or ``folder:NAME`` (a model folder
``sasi_zoo/weights/NAME`` shipped inside the package; an absolute path works too). Adding a tag is one
``PretrainedCfg`` entry in ``SHIPPED`` plus its folder (or Hub repository); ``checkpoints.md`` is generated
from the registered entries (``sasi_zoo.hub.checkpoints_doc``). Tests register temporary tags with
``register_pretrained`` / ``unregister_pretrained``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from torch import nn

WEIGHTS_DIR = Path(__file__).resolve().parent.parent / "weights"


@dataclass(frozen=True)
class PretrainedCfg:
    """One set of pretrained weights of a registered model.

    Args:
        model: registered model name (``ctrgcn``).
        tag: weight tag (``synth_cpu``); the id is ``model.tag``.
        source: ``hf-hub:ORG/NAME[@REV]``, ``folder:NAME`` (under ``sasi_zoo/weights``) or an absolute path.
        recipe: the recipe that trained it (``recipes/quickstart.yaml``).
        data: the training data (``synthetic v2, 3000 sequences``).
        results: top-1 in % per observation ratio tag (``{"or25": 26.9, ...}``), as tested.
        num_parameters: parameter count of the loaded module.
        default: the tag ``pretrained=True`` picks (else the first registered tag of the model).
        notes: anything a user must know (protocol, deviations).
    """

    model: str
    tag: str
    source: str
    recipe: str
    data: str
    results: dict[str, float] = field(default_factory=dict)
    num_parameters: int | None = None
    default: bool = False
    notes: str = ""

    @property
    def id(self) -> str:
        return f"{self.model}.{self.tag}"


SYNTHETIC = "the synthetic benchmark (python -m sasi_zoo data synth, seed 0, 3000 sequences), test = val.json"
CPU_BUDGET = (
    "leaderboard cpu budget: widths / 4, 2 blocks per stage, T = 32, 20 epochs (sasi_zoo.leaderboard.budgets)"
)

# The shipped weights, each with its folder under sasi_zoo/weights (written by `python -m sasi_zoo push RUN
# --no-upload --local-dir sasi_zoo/weights/NAME` from a leaderboard run); results are the run's test top-1.
SHIPPED: tuple[PretrainedCfg, ...] = (
    PretrainedCfg(
        model="ctrgcn",
        tag="synth_cpu",
        source="folder:ctrgcn_synth_cpu",
        recipe="results/synth/runs/ctrgcn/or100/seed0/recipe.yaml",
        data=SYNTHETIC,
        results={"or25": 8.01, "or50": 28.38, "or75": 53.09, "or100": 89.65},
        num_parameters=72_700,
        default=True,
        notes=f"{CPU_BUDGET}; trained on 100 % of each sequence (the paper's protocol)",
    ),
    PretrainedCfg(
        model="ctrgcn",
        tag="quickstart",
        source="folder:ctrgcn_quickstart",
        recipe="recipes/quickstart.yaml",
        data=SYNTHETIC,
        results={"or25": 35.06, "or50": 54.26, "or75": 61.77, "or100": 63.61},
        num_parameters=72_700,
        notes="the README's quickstart: 10 epochs on random observation cuts in [0.2, 1], T = 32",
    ),
    PretrainedCfg(
        model="fact",
        tag="synth_cpu",
        source="folder:fact_synth_cpu",
        recipe="results/synth/runs/fact/or100/seed0/recipe.yaml",
        data=SYNTHETIC,
        results={"or25": 59.62, "or50": 59.30, "or75": 61.69, "or100": 82.49},
        num_parameters=1_943_758,
        default=True,
        notes=f"{CPU_BUDGET}, FACT at the quick segmenter's size; results are Table II's per-action accuracy "
        "(the frozen segmenter of the SASI rows)",
    ),
    PretrainedCfg(
        model="sasi_ctrgcn",
        tag="synth_cpu",
        source="folder:sasi_ctrgcn_synth_cpu",
        recipe="results/synth/runs/sasi_ctrgcn/or100/seed0/recipe.yaml",
        data=SYNTHETIC,
        results={"or25": 10.85, "or50": 24.87, "or75": 56.59, "or100": 87.15},
        default=True,
        notes=f"{CPU_BUDGET}; trained on 100 % of each sequence (the paper's protocol); frozen "
        "fact.synth_cpu segmenter included; inference-only (the Sentence-BERT label table, no text tower)",
    ),
    PretrainedCfg(
        model="sasi_ctrgcn",
        tag="synth_cpu_cuts",
        source="folder:sasi_ctrgcn_synth_cpu_cuts",
        recipe="results/synth/runs/sasi_ctrgcn/cuts/seed0/recipe.yaml",
        data=SYNTHETIC,
        results={"or25": 41.90, "or50": 63.77, "or75": 76.63, "or100": 88.65},
        notes=f"{CPU_BUDGET}; trained on random observation cuts in [0.2, 1] (the best SASI early "
        "recognizer on the synthetic benchmark); frozen fact.synth_cpu segmenter included; inference-only "
        "(label table)",
    ),
    PretrainedCfg(
        model="degcn",
        tag="synth_cpu_cuts",
        source="folder:degcn_synth_cpu_cuts",
        recipe="results/synth/runs/degcn/cuts/seed0/recipe.yaml",
        data=SYNTHETIC,
        results={"or25": 45.74, "or50": 77.80, "or75": 92.32, "or100": 96.99},
        num_parameters=250_366,
        notes=f"{CPU_BUDGET}, DeGCN at base_channels 32 (widths / 2: its grouped CTR-GC takes multiples of "
        "32), 3.4x CTR-GCN's parameters at this budget; trained on random observation cuts in [0.2, 1]; the "
        "best early recognizer measured on the synthetic benchmark (one seed)",
    ),
)

_PRETRAINED: dict[str, PretrainedCfg] = {cfg.id: cfg for cfg in SHIPPED}


def register_pretrained(cfg: PretrainedCfg, overwrite: bool = False) -> PretrainedCfg:
    """Add a tag; an id registered twice is an error unless ``overwrite``."""
    from sasi_zoo.models.registry import is_model

    if not is_model(cfg.model):
        raise KeyError(f"pretrained config {cfg.id!r}: {cfg.model!r} is not a registered model")
    if cfg.id in _PRETRAINED and not overwrite:
        raise ValueError(f"pretrained config {cfg.id!r} is registered twice")
    resolve_source(cfg)  # fail at registration on a malformed source
    _PRETRAINED[cfg.id] = cfg
    return cfg


def unregister_pretrained(pretrained_id: str) -> None:
    _PRETRAINED.pop(pretrained_id, None)


def list_pretrained() -> list[str]:
    return sorted(_PRETRAINED)


def pretrained_cfgs() -> list[PretrainedCfg]:
    return [_PRETRAINED[i] for i in list_pretrained()]


def get_pretrained_cfg(model: str, tag: str | None = None) -> PretrainedCfg:
    """The config of ``model.tag``; without a tag, the model's default (or first registered) tag."""
    if tag is not None:
        if f"{model}.{tag}" not in _PRETRAINED:
            raise KeyError(f"no pretrained weights {model}.{tag}; available: {_available(model)}")
        return _PRETRAINED[f"{model}.{tag}"]
    tags = [c for c in pretrained_cfgs() if c.model == model]
    if not tags:
        raise KeyError(f"no pretrained weights for {model!r} yet; available: {_available(model)}")
    return next((c for c in tags if c.default), tags[0])


def resolve_source(cfg: PretrainedCfg) -> str:
    """The local folder or Hub repository id (``org/name[@rev]``) of a config's source."""
    kind, sep, where = cfg.source.partition(":")
    if sep and kind == "hf-hub" and where.count("/") == 1:
        return where
    if sep and kind == "folder" and where:
        return str(Path(where) if Path(where).is_absolute() else WEIGHTS_DIR / where)
    if Path(cfg.source).is_absolute():
        return cfg.source
    raise ValueError(
        f"pretrained config {cfg.id!r}: source {cfg.source!r} must be hf-hub:ORG/NAME[@REV], folder:NAME "
        "or an absolute path"
    )


def load_pretrained(model: str, tag: str | None = None, **overrides: Any) -> nn.Module:
    """The eval-mode module of ``model.tag`` (``sasi_zoo.from_pretrained`` of its source)."""
    from sasi_zoo.hub.sources import from_pretrained

    cfg = get_pretrained_cfg(model, tag)
    module = from_pretrained(resolve_source(cfg), **overrides)
    found = (getattr(module, "pretrained_config", None) or {}).get("architecture")
    if found != model:
        raise ValueError(f"pretrained config {cfg.id!r}: its source {cfg.source!r} holds a {found!r} model")
    module.pretrained_cfg = cfg
    return module


def _available(model: str) -> str:
    ids = [i for i in list_pretrained() if i.startswith(f"{model}.")] or list_pretrained()
    return ", ".join(ids) if ids else "none (no weights are shipped yet; see checkpoints.md)"
