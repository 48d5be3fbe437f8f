"""Budgets: how a recipe is turned into a run of the leaderboard.

* ``paper``: the recipe unchanged (full size, T = 500, the paper's schedule), for a user with GPUs and BABEL.
* ``cpu``: every row at one documented reduced scale, the same T, batch and epochs for every row, so that a
  table compares architectures at one budget on a 2-core CPU. Each network keeps its block types, stages
  and topology; widths are divided by 4 (rounded up to what the architecture accepts) and each stage keeps
  two blocks, as the quickstart's CTR-GCN (``CPU_SCALE``). The schedule of the recipe is kept and its epoch
  numbers (warm-up, milestones, decay) are scaled to the budget's epochs. SASI and GAP use the offline
  pretrained Sentence-BERT text encoder (all-MiniLM-L6-v2), frozen at this budget (encoding the label
  vocabulary at every step would cost more than the backbone); FACT uses the quick segmenter's size.
  One deviation from the shared schedule: InfoGCN++ at this size diverges at its second step without
  clipping (loss_recon = inf), so it trains with the gradient clipping of its official schedule (norm 1,
  ``recipes/official/infogcnpp.yaml``; ``CPU_TRAINER_BY_MODEL``); every other row trains unclipped.
* ``smoke``: a few steps of test-sized networks (``tiny_config``), to check the plumbing (CI); gradients are
  clipped to norm 1 (test-sized InfoGCN++ at the shared lr of 0.1 otherwise diverges within two steps).

A budget is a nested dict merged into the recipe (:func:`apply_budget`), so the YAML a run trains is one
file written beside its results.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field
from typing import Any

from sasi_zoo.leaderboard.suites import Run

CPU_EPOCHS = 20
CPU_FRAMES = 32
CPU_SCALE: dict[str, dict[str, Any]] = {
    "stgcn": {"base_channels": 16, "stage_blocks": [2, 2, 2]},
    "agcn2s": {"base_channels": 16, "stage_blocks": [2, 2, 2]},
    "shiftgcn": {"base_channels": 16, "stage_blocks": [2, 2, 2]},
    "ctrgcn": {"base_channels": 16, "stage_blocks": [2, 2, 2]},
    "mixformer": {"base_channels": 40, "stage_blocks": [2, 2, 2]},  # widths must be multiples of 40
    "infogcnpp": {"base_channels": 16, "depth": 2},
    "blockgcn": {"base_channels": 32, "stage_blocks": [2, 2, 2]},
    "skateformer": {"depths": [1, 1, 1, 1], "channels": [24, 48, 48, 48], "embed_dim": 24, "num_heads": 8},
    "degcn": {"base_channels": 32, "stage_blocks": [2, 2, 2]},  # grouped CTR-GC: multiples of 32
    "protogcn": {"base_channels": 24, "num_stages": 6, "inflate_stages": [3, 5], "down_stages": [3, 5]},
}
CPU_FACT = {
    "feat_dim": 64,
    "enc_hidden": 128,
    "hid_dim": 256,
    "f_dim": 64,
    "f_layers": 6,
    "a_dim": 64,
    "a_ffdim": 128,
    "a_layers": 2,
    "a_nhead": 4,
    "update_f_layers": 6,
    "channel_mask": 0.3,
}
# FACT trains one sequence at a time: at the cpu budget it keeps the quick segmenter's batch and learning rate
# (recipes/segmenter/fact_quick.yaml; FACT's own 1e-4 does not converge in CPU-sized epochs).
CPU_FACT_TRAINING = {"data": {"init_args": {"batch_size": 8}}, "model": {"init_args": {"lr": 1e-3}}}
OFFLINE_TEXT = {"text_encoder": "sbert", "freeze_text": True, "text_pretrained": None}
SMOKE_TEXT = {
    "text_encoder": "clip",
    "text_config": {"width": 16, "layers": 1, "heads": 2},
    "text_pretrained": None,
    "text_quick_gelu": False,
}
CPU_TRAINER_BY_MODEL: dict[str, dict[str, Any]] = {"infogcnpp": {"gradient_clip_val": 1.0}}
SCHEDULE_EPOCH_KEYS = ("warmup_epochs", "cosine_epochs", "lr_decay_epoch")


@dataclass(frozen=True)
class Budget:
    name: str
    epochs: int | None = None
    frames: int | None = None
    trainer: dict[str, Any] = field(default_factory=dict)
    data: dict[str, Any] = field(default_factory=dict)
    scale: str = "paper"  # "paper" (recipe sizes), "cpu" (CPU_SCALE), "tiny" (tiny_config)


BUDGETS = {
    "paper": Budget("paper"),
    "cpu": Budget("cpu", CPU_EPOCHS, CPU_FRAMES, data={"batch_size": 32, "eval_batch_size": 64}, scale="cpu"),
    "smoke": Budget(
        "smoke",
        1,
        16,
        trainer={
            "gradient_clip_val": 1.0,  # tiny nets at lr 0.1: InfoGCN++ diverges in 2 steps without clipping
            "limit_train_batches": 2,
            "limit_val_batches": 1,
            "limit_test_batches": 1,
            "log_every_n_steps": 1,
        },
        data={"batch_size": 4, "eval_batch_size": 8},
        scale="tiny",
    ),
}


def merge(base: dict[str, Any], extra: dict[str, Any]) -> dict[str, Any]:
    """Recursive dict merge; ``extra`` wins, dicts are merged key by key, everything else replaced."""
    out = copy.deepcopy(base)
    for key, value in extra.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = merge(out[key], value)
        else:
            out[key] = copy.deepcopy(value)
    return out


def _scaled_schedule(init: dict[str, Any], epochs: int, recipe_epochs: int) -> dict[str, Any]:
    """The recipe's epoch-numbered schedule entries scaled from ``recipe_epochs`` to ``epochs``."""
    factor = epochs / recipe_epochs
    out: dict[str, Any] = {}
    for key in SCHEDULE_EPOCH_KEYS:
        if init.get(key):
            out[key] = max(1, round(init[key] * factor))
    if init.get("milestones"):
        out["milestones"] = sorted({max(1, round(m * factor)) for m in init["milestones"]})
    return out


def _model_size(model: str, model_args: dict[str, Any], scale: str) -> dict[str, Any]:
    """``model_args`` overrides that give ``model`` the budget's size."""
    from sasi_zoo.models.registry import tiny_config

    if scale == "paper":
        return {}
    if model == "fact":
        return CPU_FACT if scale == "cpu" else _drop_linked(tiny_config("fact"))
    if model.startswith("sasi"):
        backbone = model_args.get("backbone") or model.removeprefix("sasi_")
        size = CPU_SCALE[backbone] if scale == "cpu" else tiny_config(model)["backbone_args"]
        return {"backbone_args": size, **(OFFLINE_TEXT if scale == "cpu" else SMOKE_TEXT)}
    if model == "gap_ctrgcn":
        if scale == "cpu":
            return {**CPU_SCALE["ctrgcn"], **OFFLINE_TEXT}
        return {**_drop_linked(tiny_config(model)), **SMOKE_TEXT}
    return CPU_SCALE[model] if scale == "cpu" else _drop_linked(tiny_config(model))


def _drop_linked(args: dict[str, Any]) -> dict[str, Any]:
    """Tiny configs may name what the DataModule links (class counts, label maps): leave those to the data."""
    linked = {"num_classes", "in_channels", "num_sub_actions", "max_sub_actions", "label_maps"}
    return {k: v for k, v in args.items() if k not in linked}


def apply_budget(recipe: dict[str, Any], run: Run, budget: Budget, data_root: str) -> dict[str, Any]:
    """The configuration ``run`` trains under ``budget``: the recipe with the budget, the data root and
    the seed merged in (``trainer.default_root_dir`` and the segmenter path are the runner's)."""
    init = recipe.get("model", {}).get("init_args", {})
    model = init.get("model", run.model)
    extra: dict[str, Any] = {
        "seed_everything": run.seed,
        "data": {"init_args": {"root": data_root, **budget.data}},
        "trainer": dict(budget.trainer),
    }
    if budget.frames:
        extra["data"]["init_args"]["num_frames"] = budget.frames
    if budget.scale == "cpu":
        extra["trainer"].update(CPU_TRAINER_BY_MODEL.get(model, {}))
    model_init: dict[str, Any] = {}
    if budget.epochs:
        extra["trainer"]["max_epochs"] = budget.epochs
        recipe_epochs = int(recipe.get("trainer", {}).get("max_epochs") or budget.epochs)
        model_init.update(_scaled_schedule(init, budget.epochs, recipe_epochs))
    size = _model_size(model, init.get("model_args") or {}, budget.scale)
    if size:
        model_init["model_args"] = size
    if model_init:
        extra["model"] = {"init_args": model_init}
    config = merge(recipe, extra)
    if model == "fact" and budget.scale == "cpu":
        config = merge(config, CPU_FACT_TRAINING)
    return merge(config, run.overrides)
