"""What each table of the paper needs: the runs (recipe, seed, dependencies) of every suite.

A :class:`Run` is one training run of one recipe at one seed (``kind="fit"``), or the attention maps of
Fig. 4 drawn from a trained SASI run (``kind="attention"``). Runs are named ``<row>/seed<k>``; a row is
shared by every table that uses it (Table I's SASI + CTR-GCN at 100 % is also Table IV's and Table V's
full model), so a run is trained once for all suites.

Protocols of Table I (``sasi_zoo/data/datamodule.py``): "each OR" trains and tests at one observation ratio
(``recipes/or/<model>_or25.yaml`` ...; the 100 % column is ``recipes/<model>.yaml``), "trained on 100 %" tests
the 100 % run at 25/50/75 %. Our own protocol beside the paper's, "cuts": the 100 % recipe trained on random
observation cuts in [0.2, 1] (``train_min_ratio``), tested at every ratio. SASI rows with the paper's
segmenter source depend on the FACT run of the same protocol (Table II's rows).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Literal

TABLE1_MODELS = (
    "stgcn",
    "agcn2s",
    "shiftgcn",
    "ctrgcn",
    "mixformer",
    "infogcnpp",
    "blockgcn",
    "skateformer",
    "degcn",
    "protogcn",
    "gap_ctrgcn",
    "sasi_ctrgcn",
    "sasi_blockgcn",
    "sasi_protogcn",
)
EACH_OR = ("or25", "or50", "or75")
CUTS_MIN_RATIO = 0.2
SEGACC = ("20", "40", "60", "80", "100")
FUSIONS = ("fusion_add", "fusion_mul", "fusion_mul_res", "fusion_concat", "fusion_xattn", "fusion_xattn_res")
TABLE5 = {
    "full": None,
    "no_semantic_loss": "recipes/ablations/no_semantic_loss.yaml",
    "no_text_retrieval": "recipes/ablations/no_text_retrieval.yaml",
}
SUITES = ("table1", "table2", "table3", "table4", "table5", "fig4")
SEGMENTER_ROW = "fact/{protocol}"


@dataclass(frozen=True)
class Run:
    """One run of the plan. ``row`` names what is trained (``ctrgcn/or100``); ``name`` adds the seed."""

    row: str
    recipe: str
    seed: int
    kind: Literal["fit", "attention"] = "fit"
    overrides: dict[str, Any] = field(default_factory=dict, hash=False, compare=False)
    needs: tuple[str, ...] = ()
    model: str = ""

    @property
    def name(self) -> str:
        return f"{self.row}/seed{self.seed}"

    @property
    def is_sasi(self) -> bool:
        return self.model.startswith("sasi")


def _recipe(model: str, protocol: str) -> str:
    return f"recipes/{model}.yaml" if protocol in ("or100", "cuts") else f"recipes/or/{model}_{protocol}.yaml"


def _segmenter(protocol: str, seed: int) -> Run:
    """FACT for the SASI rows of ``protocol`` (the 100 % one also serves "cuts": it sees only the prefix)."""
    own = protocol if protocol in EACH_OR else "or100"
    recipe = "recipes/segmenter/fact.yaml" if own == "or100" else f"recipes/segmenter/fact_{own}.yaml"
    return Run(SEGMENTER_ROW.format(protocol=own), recipe, seed, model="fact")


def _with_segmenter(run: Run, seg: Run) -> Run:
    return Run(run.row, run.recipe, run.seed, run.kind, run.overrides, (seg.name,), run.model)


def recognition_run(model: str, protocol: str, seed: int) -> list[Run]:
    """The run of ``model`` under ``protocol`` (``or25``/``or50``/``or75``/``or100``/``cuts``), plus the
    segmenter run it needs (SASI), segmenter first."""
    overrides: dict[str, Any] = {}
    if protocol == "cuts":
        overrides = {"model": {"init_args": {"train_min_ratio": CUTS_MIN_RATIO}}}
    run = Run(f"{model}/{protocol}", _recipe(model, protocol), seed, overrides=overrides, model=model)
    if not model.startswith("sasi"):
        return [run]
    seg = _segmenter(protocol, seed)
    return [seg, _with_segmenter(run, seg)]


def table1(seeds: list[int], models: tuple[str, ...] = TABLE1_MODELS) -> list[Run]:
    """Both protocols of Table I, our "cuts" rows and the ground-truth sub-action reference arm."""
    runs: list[Run] = []
    for seed in seeds:
        for model in models:
            for protocol in (*EACH_OR, "or100", "cuts"):
                runs += recognition_run(model, protocol, seed)
        runs.append(gt_reference(seed))
    return runs


def gt_reference(seed: int) -> Run:
    """SASI + CTR-GCN on error-free ground-truth sub-actions (Table III's 100 % row), tested at every ratio
    (the recipe tests at 100 % only): Table I's early-ratio reference arm."""
    every_ratio = {"data": {"init_args": {"test_ratios": [0.25, 0.5, 0.75, 1.0]}}}
    return Run(
        "sasi_ctrgcn_gt/or100",
        "recipes/ablations/segacc_100.yaml",
        seed,
        overrides=every_ratio,
        model="sasi_ctrgcn",
    )


def segacc_row(acc: str) -> str:
    """The row of Table III at simulated segmentation accuracy ``acc``; 100 % is the reference arm's run."""
    return "sasi_ctrgcn_gt/or100" if acc == "100" else f"segacc_{acc}/or100"


def table2(seeds: list[int]) -> list[Run]:
    return [_segmenter(p, s) for s in seeds for p in (*EACH_OR, "or100")]


def table3(seeds: list[int]) -> list[Run]:
    runs = [Run("ctrgcn/or100", _recipe("ctrgcn", "or100"), s, model="ctrgcn") for s in seeds]
    for seed in seeds:
        for acc in SEGACC:
            if acc == "100":  # no errors to inject: the same training as the reference arm's
                runs.append(gt_reference(seed))
                continue
            overrides = {"model": {"init_args": {"error_seed": seed}}}
            runs.append(
                Run(
                    segacc_row(acc),
                    f"recipes/ablations/segacc_{acc}.yaml",
                    seed,
                    overrides=overrides,
                    model="sasi_ctrgcn",
                )
            )
    return runs


def _ablation(row: str, recipe: str, seed: int) -> list[Run]:
    seg = _segmenter("or100", seed)
    return [seg, Run(f"{row}/or100", recipe, seed, needs=(seg.name,), model="sasi_ctrgcn")]


def table4(seeds: list[int]) -> list[Run]:
    runs: list[Run] = []
    for seed in seeds:
        for fusion in FUSIONS:
            if fusion == "fusion_xattn_res":  # the paper's SASI: Table I's row
                runs += recognition_run("sasi_ctrgcn", "or100", seed)
            else:
                runs += _ablation(fusion, f"recipes/ablations/{fusion}.yaml", seed)
    return runs


def table5(seeds: list[int]) -> list[Run]:
    runs: list[Run] = []
    for seed in seeds:
        for row, recipe in TABLE5.items():
            runs += (
                recognition_run("sasi_ctrgcn", "or100", seed)
                if recipe is None
                else _ablation(row, recipe, seed)
            )
    return runs


def fig4(seeds: list[int]) -> list[Run]:
    """Attention maps of the full SASI, w/o semantic loss and w/o text retrieval (first seed only)."""
    seed = seeds[0]
    runs = table5([seed])
    trained = [r for r in runs if r.model == "sasi_ctrgcn"]
    return runs + [
        Run(f"fig4/{r.row.split('/')[0]}", r.recipe, seed, kind="attention", needs=(r.name,), model=r.model)
        for r in trained
    ]


BUILDERS = {
    "table1": table1,
    "table2": table2,
    "table3": table3,
    "table4": table4,
    "table5": table5,
    "fig4": fig4,
}


def plan(suites: list[str], seeds: list[int], core_seeds: list[int] | None = None) -> list[Run]:
    """Every run the suites need, each once, in dependency order (a run after the runs it needs).

    ``core_seeds`` gives the CTR-GCN and SASI + CTR-GCN rows of Table I more seeds than the rest."""
    unknown = sorted(set(suites) - set(SUITES) - {"all"})
    if unknown:
        raise ValueError(f"unknown suite(s) {unknown}; choose from {', '.join(SUITES)} or all")
    chosen = list(SUITES) if "all" in suites else suites
    runs: list[Run] = []
    for suite in chosen:
        runs += BUILDERS[suite](seeds)
        if suite == "table1" and core_seeds:
            extra = [s for s in core_seeds if s not in seeds]
            runs += table1(extra, models=("ctrgcn", "sasi_ctrgcn")) if extra else []
    unique: dict[str, Run] = {}
    for run in runs:
        unique.setdefault(run.name, run)
    return _dependency_order(list(unique.values()))


def _dependency_order(runs: list[Run]) -> list[Run]:
    by_name = {r.name: r for r in runs}
    ordered: list[Run] = []
    seen: set[str] = set()

    def visit(run: Run) -> None:
        if run.name in seen:
            return
        seen.add(run.name)
        for need in run.needs:
            visit(by_name[need])
        ordered.append(run)

    for run in sorted(runs, key=lambda r: (r.kind != "fit", r.model != "fact")):  # stable: plan order kept
        visit(run)
    return ordered
