"""Plots of the leaderboard (matplotlib, Agg): top-1 against OR, the Table III curve, Table IV/V bars and
the validation learning curves of the Table I runs trained on 100 %."""

from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import Any

from sasi_zoo.leaderboard.report import FUSION_NAMES, NAMES, TABLE5_NAMES, Table, paper_results
from sasi_zoo.leaderboard.runner import Runner, newest
from sasi_zoo.leaderboard.suites import SEGACC, TABLE1_MODELS, Run

X = [25, 50, 75, 100]
# tab20 colours: a SASI row in the dark shade of a pair, its backbone in the light one
COLOR = {
    "sasi_ctrgcn": 0, "ctrgcn": 1, "sasi_blockgcn": 2, "blockgcn": 3, "sasi_protogcn": 4, "protogcn": 5,
    "gap_ctrgcn": 6, "stgcn": 8, "agcn2s": 9, "shiftgcn": 10, "mixformer": 11, "infogcnpp": 12,
    "sasi_ctrgcn_gt": 14, "skateformer": 16, "degcn": 18,
}  # fmt: skip
SEED_STYLE = ("-", "--", ":", "-.")


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig: Any, path: Path) -> Path:
    from sasi_zoo.core.io import atomic_write

    if fig.get_layout_engine() is None:
        fig.tight_layout()
    atomic_write(path, lambda f: fig.savefig(f, format="png", dpi=110))
    _pyplot().close(fig)
    return path


def _series(cells: list[dict[str, Any]]) -> tuple[list[int], list[float], list[float]]:
    """The ratios, means and spreads of a row; a cell not run is NaN, so the line breaks there instead of
    drawing a straight segment across ratios that were never measured."""
    ys = [math.nan if c["mean"] is None else c["mean"] for c in cells]
    es = [0.0 if c["mean"] is None else c["sd"] or 0.0 for c in cells]
    return list(X[: len(cells)]), ys, es


def plot_table1(table: Table, out: Path) -> Path:
    """Top-1 against OR for every model: each OR, trained on 100 % (with its 100 % point), and cuts."""
    plt = _pyplot()
    fig, axes = plt.subplots(1, 3, figsize=(16, 6), sharey=True, layout="constrained")
    panels = (
        ("each_or", "trained and tested at each OR"),
        ("trained_100", "trained on 100 %"),
        ("cuts", "trained on random cuts in [0.2, 1]"),
    )
    cmap = plt.get_cmap("tab20")
    for ax, (key, title) in zip(axes, panels):
        for model in (*TABLE1_MODELS, "sasi_ctrgcn_gt"):
            numbers = table.numbers.get(model)
            if not numbers:
                continue
            cells = list(numbers[key])
            if key == "trained_100":
                cells.append(numbers["each_or"][3])
            xs, ys, es = _series(cells)
            if not all(math.isnan(y) for y in ys):
                style = "--" if model == "sasi_ctrgcn_gt" else ("-" if model.startswith("sasi") else ":")
                color = cmap(COLOR[model])
                ax.errorbar(
                    xs, ys, yerr=es, label=NAMES[model], linestyle=style, marker="o", color=color, capsize=2
                )
        ax.set_title(title)
        ax.set_xlabel("observation ratio (%)")
        ax.set_xticks(X)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("top-1 (%)")
    _legend_below(fig, axes)
    return _save(fig, out / "table1_or.png")


def _legend_below(fig: Any, axes: Any) -> None:
    """One legend for every line of every panel, below the panels (fifteen models do not fit inside one)."""
    labelled: dict[str, Any] = {}
    for ax in axes:
        for handle, label in zip(*ax.get_legend_handles_labels()):
            labelled.setdefault(label, handle)
    if labelled:
        fig.legend(labelled.values(), labelled.keys(), loc="outside lower center", ncol=5, fontsize=8)


def plot_table3(table: Table, out: Path) -> Path:
    plt = _pyplot()
    paper = paper_results()["table3"]
    fig, ax = plt.subplots(figsize=(6, 4))
    xs = [int(a) for a in SEGACC]
    ours = [table.numbers[a] for a in SEGACC]
    pts = [(x, c["mean"], c["sd"] or 0.0) for x, c in zip(xs, ours) if c["mean"] is not None]
    if pts:
        ax.errorbar(
            [p[0] for p in pts],
            [p[1] for p in pts],
            yerr=[p[2] for p in pts],
            marker="o",
            label="ours",
            capsize=3,
        )
    ax.plot(xs, [paper["rows"][a][0] for a in SEGACC], "s--", label="paper (BABEL)")
    base = table.numbers["baseline"]["mean"]
    if base is not None:
        ax.axhline(base, color="grey", linestyle=":", label="CTR-GCN (ours)")
    ax.axhline(paper["baseline"], color="black", linestyle=":", linewidth=0.8, label="CTR-GCN (paper)")
    ax.set_xlabel("simulated segmentation accuracy (%)")
    ax.set_ylabel("top-1 at OR 100 % (%)")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    return _save(fig, out / "table3_curve.png")


def plot_bars(table: Table, out: Path, names: dict[str, str], paper_key: str) -> Path:
    plt = _pyplot()
    paper = paper_results()[paper_key]["rows"]
    keys = list(names)
    fig, ax = plt.subplots(figsize=(8, 4))
    idx = range(len(keys))
    ours = [table.numbers[k]["mean"] or 0.0 for k in keys]
    errs = [table.numbers[k]["sd"] or 0.0 for k in keys]
    ax.bar([i - 0.2 for i in idx], ours, width=0.4, yerr=errs, label="ours", capsize=3)
    ax.bar([i + 0.2 for i in idx], [paper[k] for k in keys], width=0.4, label="paper (BABEL)")
    ax.set_xticks(list(idx))
    ax.set_xticklabels([names[k] for k in keys], rotation=20, ha="right", fontsize=8)
    ax.set_ylabel("top-1 at OR 100 % (%)")
    ax.legend(fontsize=8)
    return _save(fig, out / f"{table.name}_bars.png")


def learning_curves(runner: Runner, runs: list[Run], out: Path) -> Path | None:
    """``val/top1`` per epoch of every finished Table I run trained on 100 % (from its metrics.csv): has each
    model's validation accuracy levelled off within the budget?"""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(9, 6), layout="constrained")
    cmap = plt.get_cmap("tab20")
    drawn = False
    for run in runs:
        model = run.row.removesuffix("/or100")
        if run.kind != "fit" or model not in TABLE1_MODELS or not runner.is_done(run):
            continue
        path = newest(runner.folder(run), "**/metrics.csv")
        if path is None:
            continue
        epochs, values = [], []
        with path.open() as f:
            for rec in csv.DictReader(f):
                if rec.get("val/top1"):
                    epochs.append(int(rec["epoch"]) + 1)
                    values.append(100 * float(rec["val/top1"]))
        if epochs:
            style = SEED_STYLE[run.seed % len(SEED_STYLE)]
            label = f"{NAMES[model]}, seed {run.seed}"
            ax.plot(epochs, values, style, label=label, color=cmap(COLOR[model]), linewidth=1.2)
            drawn = True
    if not drawn:
        _pyplot().close(fig)
        return None
    ax.set_xlabel("epoch")
    ax.set_ylabel("validation top-1 at OR 100 % (%)")
    fig.legend(fontsize=7, ncol=3, loc="outside lower center")
    ax.grid(alpha=0.3)
    return _save(fig, out / "learning_curves.png")


def plot_all(tables: dict[str, Table], runner: Runner, runs: list[Run], out: Path) -> list[Path]:
    paths: list[Path | None] = []
    if "table1" in tables:
        paths.append(plot_table1(tables["table1"], out))
        paths.append(learning_curves(runner, runs, out))
    if "table3" in tables:
        paths.append(plot_table3(tables["table3"], out))
    if "table4" in tables:
        paths.append(plot_bars(tables["table4"], out, FUSION_NAMES, "table4"))
    if "table5" in tables:
        paths.append(plot_bars(tables["table5"], out, TABLE5_NAMES, "table5"))
    return [p for p in paths if p is not None]
