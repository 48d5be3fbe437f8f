"""Tables of the leaderboard: markdown in the paper's layout (ours beside the paper's), CSV and JSON.

Numbers are top-1 in percent at each observation ratio (per-action segmentation accuracy for Table II), the
mean over the seeds that finished, ``mean ± sd`` when there are several. A cell whose runs have not
finished is ``-``. Every table's JSON lists the runs behind it with their provenance (``DONE.json``).
"""

from __future__ import annotations

import csv
import io
import json
import math
import statistics
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

from sasi_zoo.core.io import atomic_write_json, atomic_write_text
from sasi_zoo.leaderboard.runner import DONE, Runner
from sasi_zoo.leaderboard.suites import EACH_OR, SEGACC, TABLE1_MODELS, Run, segacc_row

RATIOS = ("or25", "or50", "or75", "or100")
NAMES = {
    "stgcn": "ST-GCN",
    "agcn2s": "2s-AGCN",
    "shiftgcn": "Shift-GCN",
    "ctrgcn": "CTR-GCN",
    "mixformer": "Mixformer",
    "infogcnpp": "InfoGCN++",
    "blockgcn": "BlockGCN",
    "skateformer": "Skateformer",
    "degcn": "DeGCN",
    "protogcn": "ProtoGCN",
    "gap_ctrgcn": "GAP + CTR-GCN",
    "sasi_ctrgcn": "SASI + CTR-GCN",
    "sasi_blockgcn": "SASI + BlockGCN",
    "sasi_protogcn": "SASI + ProtoGCN",
    "sasi_ctrgcn_gt": "SASI + CTR-GCN, ground-truth sub-actions (reference)",
}
FUSION_NAMES = {
    "fusion_add": "Element-wise Addition",
    "fusion_mul": "Element-wise Multiplication w/o residual",
    "fusion_mul_res": "Element-wise Multiplication w/ residual",
    "fusion_concat": "Concatenation",
    "fusion_xattn": "Cross-Attention w/o residual",
    "fusion_xattn_res": "Cross-Attention w/ residual",
}
TABLE5_NAMES = {
    "full": "w/ semantic loss function & text retrieval",
    "no_semantic_loss": "w/o semantic loss function",
    "no_text_retrieval": "w/o text retrieval",
}


def paper_results() -> dict[str, Any]:
    return json.loads(resources.files("sasi_zoo.leaderboard").joinpath("paper_results.json").read_text())


@dataclass
class Cell:
    """The values of one table cell over seeds (fractions in [0, 1]), formatted in percent."""

    values: list[float] = field(default_factory=list)

    @property
    def mean(self) -> float | None:
        return 100 * statistics.fmean(self.values) if self.values else None

    @property
    def sd(self) -> float | None:
        return 100 * statistics.stdev(self.values) if len(self.values) > 1 else None

    def text(self) -> str:
        if not self.values:
            return "-"
        return f"{self.mean:.2f} ± {self.sd:.2f}" if self.sd is not None else f"{self.mean:.2f}"

    def json(self) -> dict[str, Any]:
        return {"mean": self.mean, "sd": self.sd, "n": len(self.values)}


class Collector:
    """Reads the finished runs of a plan: metric values by (row, tag) over seeds, and provenance."""

    def __init__(self, runner: Runner, runs: list[Run]) -> None:
        self.runner = runner
        self.rows: dict[str, list[Run]] = {}
        for run in runs:
            if run.kind == "fit":
                self.rows.setdefault(run.row, []).append(run)

    def cell(self, row: str, tag: str, metric: str = "top1") -> Cell:
        values = []
        for run in self.rows.get(row, []):
            results = self.runner.results(run) if self.runner.is_done(run) else None
            value = ((results or {}).get("metrics") or {}).get(tag, {}).get(metric)
            if value is not None:
                values.append(float(value))
        return Cell(values)

    def params(self, row: str) -> int | None:
        for run in self.rows.get(row, []):
            results = self.runner.results(run) if self.runner.is_done(run) else None
            if results and results.get("num_parameters"):
                return int(results["num_parameters"])
        return None

    def provenance(self, rows: list[str]) -> list[dict[str, Any]]:
        out = []
        for row in rows:
            for run in self.rows.get(row, []):
                done = self.runner.folder(run) / DONE
                out.append(
                    json.loads(done.read_text()) if done.is_file() else {"run": run.name, "status": "not run"}
                )
        return out


@dataclass
class Table:
    """One table: a title, a header, rows of cells (str) and the JSON of its numbers."""

    name: str
    title: str
    header: list[str]
    rows: list[list[str]]
    numbers: dict[str, Any]
    runs: list[dict[str, Any]]
    notes: list[str] = field(default_factory=list)

    def markdown(self) -> str:
        lines = [f"## {self.title}", ""]
        lines.append("| " + " | ".join(self.header) + " |")
        lines.append("|" + "|".join("---" for _ in self.header) + "|")
        lines += ["| " + " | ".join(r) + " |" for r in self.rows]
        return "\n".join(lines + [""] + [f"{n}" for n in self.notes]) + "\n"

    def csv(self) -> str:
        buf = io.StringIO()
        writer = csv.writer(buf)
        writer.writerow(self.header)
        writer.writerows(self.rows)
        return buf.getvalue()

    def write(self, out: Path) -> list[Path]:
        paths = [
            atomic_write_text(out / f"{self.name}.md", self.markdown()),
            atomic_write_text(out / f"{self.name}.csv", self.csv()),
            atomic_write_json(
                out / f"{self.name}.json", {"title": self.title, "numbers": self.numbers, "runs": self.runs}
            ),
        ]
        return paths


def _both(ours: Cell, paper: float | None) -> str:
    return f"{ours.text()} ({paper:.2f})" if paper is not None else ours.text()


def _params(n: int | None) -> str:
    return f"{n / 1e6:.3f}M" if n else "-"


def table1(c: Collector) -> Table:
    paper = paper_results()["table1"]["rows"]
    header = [
        "Method",
        "Param. (ours)",
        *[f"each OR {t[2:]}%" for t in RATIOS],
        *[f"trained 100%, {t[2:]}%" for t in EACH_OR],
        *[f"cuts, {t[2:]}%" for t in RATIOS],
    ]
    rows, numbers, used = [], {}, []
    for model in (*TABLE1_MODELS, "sasi_ctrgcn_gt"):
        p = paper.get(model, {})
        each = [c.cell(f"{model}/{t}", t) for t in EACH_OR] + [c.cell(f"{model}/or100", "or100")]
        trained = [c.cell(f"{model}/or100", t) for t in EACH_OR]
        cuts = [c.cell(f"{model}/cuts", t) for t in RATIOS]
        if model == "sasi_ctrgcn_gt":
            each, cuts = [Cell()] * 3 + [each[3]], [Cell()] * 4
        row = [NAMES[model], _params(c.params(f"{model}/or100"))]
        row += [_both(cell, pv) for cell, pv in zip(each, p.get("each_or", [None] * 4))]
        row += [_both(cell, pv) for cell, pv in zip(trained, p.get("trained_100", [None] * 3))]
        row += [cell.text() for cell in cuts]
        rows.append(row)
        numbers[model] = {
            "each_or": [x.json() for x in each],
            "trained_100": [x.json() for x in trained],
            "cuts": [x.json() for x in cuts],
        }
        used += [f"{model}/{t}" for t in (*EACH_OR, "or100", "cuts")]
    notes = [
        "Top-1 %, ours (paper's BABEL number in brackets; ours are on the data named in the provenance).",
        "each OR: trained and tested at that ratio; trained 100%: the 100% run tested at 25/50/75%; "
        "cuts: our "
        "own protocol, trained on random observation cuts in [0.2, 1], tested at every ratio.",
        *findings(c),
    ]
    return Table(
        "table1", "Table I: top-1 at observation ratios", header, rows, numbers, c.provenance(used), notes
    )


BACKBONE_OF = {
    "sasi_ctrgcn": "ctrgcn",
    "sasi_blockgcn": "blockgcn",
    "sasi_protogcn": "protogcn",
    "gap_ctrgcn": "ctrgcn",
}
EARLY = ("or25", "or50")
STREAMING = ("trained 100%", "cuts")  # one model for every ratio: usable when the ratio is not known


def protocol_cells(c: Collector, model: str) -> dict[tuple[str, str], Cell]:
    """Every measured Table I cell of ``model``: ``(protocol, ratio tag) -> Cell``."""
    cells = {("each OR", t): c.cell(f"{model}/{t}", t) for t in RATIOS}  # or100: the 100 % run
    cells.update({("trained 100%", t): c.cell(f"{model}/or100", t) for t in EACH_OR})
    cells.update({("cuts", t): c.cell(f"{model}/cuts", t) for t in RATIOS})
    return {k: v for k, v in cells.items() if v.mean is not None}


def standard_error(a: Cell, b: Cell) -> float | None:
    """The standard error of ``a.mean - b.mean``: from both cells' spreads when both have several seeds; a
    one-seed cell borrows the spread of the other (assumed to vary as much); ``None`` when both have one."""
    sd_a = a.sd if a.sd is not None else b.sd
    sd_b = b.sd if b.sd is not None else a.sd
    if sd_a is None or sd_b is None:
        return None
    return math.sqrt(sd_a**2 / len(a.values) + sd_b**2 / len(b.values))


def compare(a: Cell, b: Cell) -> str:
    """``"ahead"`` / ``"behind"`` when ``a`` and ``b`` differ by two standard errors or more,
    ``"within"`` when by less, ``"untested"`` when both have one seed (no spread to test against)."""
    se = standard_error(a, b)
    if se is None:
        return "untested"
    if a.mean == b.mean or abs(a.mean - b.mean) < 2 * se:  # equal means are level even at se 0
        return "within"
    return "ahead" if a.mean > b.mean else "behind"


VERDICTS = {
    "ahead": "ahead by two standard errors or more at",
    "behind": "behind by two standard errors or more at",
    "within": "within two standard errors at",
    "untested": "one seed each, untested, at",
}


def findings(c: Collector) -> list[str]:
    """Plain statements computed from the cells: how each SASI (and GAP) row compares with its backbone (two
    standard errors of the difference as the test), the best early recognizer (mean top-1 at OR 25 and 50 %
    of one model for every ratio: "each OR" needs the ratio known in advance) and its gap to the
    ground-truth sub-action reference."""
    lines = []
    for model, base in BACKBONE_OF.items():
        ours, theirs = protocol_cells(c, model), protocol_cells(c, base)
        shared = [k for k in ours if k in theirs]
        if not shared:
            continue
        groups: dict[str, list[str]] = {verdict: [] for verdict in VERDICTS}
        for protocol, tag in shared:
            a, b = ours[(protocol, tag)], theirs[(protocol, tag)]
            groups[compare(a, b)].append(f"{protocol} {tag[2:]}% ({a.mean - b.mean:+.1f})")
        parts = [f"{VERDICTS[v]} {', '.join(cells)}" for v, cells in groups.items() if cells]
        lines.append(f"{NAMES[model]} against {NAMES[base]}, top-1 points: {'; '.join(parts)}.")
    early: list[tuple[float, str, str, list[float]]] = []
    for model in TABLE1_MODELS:
        cells = protocol_cells(c, model)
        for protocol in STREAMING:
            values = [cells[(protocol, t)].mean for t in EARLY if (protocol, t) in cells]
            if len(values) == len(EARLY):
                early.append((sum(values) / len(values), model, protocol, values))
    if early:
        _, model, protocol, values = max(early)
        line = (
            f"Best early recognizer measured: {NAMES[model]} ({protocol}), top-1 "
            f"{' / '.join(f'{v:.1f}' for v in values)} at OR {' / '.join(t[2:] for t in EARLY)} %"
        )
        ref = protocol_cells(c, "sasi_ctrgcn_gt")  # trained on 100 %, tested at every ratio
        ref_values = [ref[("trained 100%", t)].mean for t in EARLY if ("trained 100%", t) in ref]
        if len(ref_values) == len(EARLY):
            gaps = " / ".join(f"{r - v:+.1f}" for r, v in zip(ref_values, values))
            line += (
                f"; the ground-truth sub-action reference gets {' / '.join(f'{v:.1f}' for v in ref_values)} "
                f"(gap {gaps} points)"
            )
        lines.append(line + ".")
    return lines


def table2(c: Collector) -> Table:
    paper = paper_results()["table2"]
    header = ["Metric", *[f"each OR {t[2:]}%" for t in RATIOS], *[f"trained 100%, {t[2:]}%" for t in EACH_OR]]
    rows, numbers = [], {}
    for metric, label in (
        ("action_acc", "Action"),
        ("edit", "Edit"),
        ("f1_50", "F1@50"),
        ("frame_acc", "Frame"),
    ):
        each = [c.cell(f"fact/{t}", t, metric) for t in EACH_OR] + [c.cell("fact/or100", "or100", metric)]
        trained = [c.cell("fact/or100", t, metric) for t in EACH_OR]
        if metric in ("edit", "f1_50"):  # already in [0, 100]
            each = [Cell([v / 100 for v in x.values]) for x in each]
            trained = [Cell([v / 100 for v in x.values]) for x in trained]
        ref_each = paper["each_or"] if metric == "action_acc" else [None] * 4
        ref_trained = paper["trained_100"] if metric == "action_acc" else [None] * 3
        rows.append(
            [
                label,
                *[_both(x, r) for x, r in zip(each, ref_each)],
                *[_both(x, r) for x, r in zip(trained, ref_trained)],
            ]
        )
        numbers[metric] = {"each_or": [x.json() for x in each], "trained_100": [x.json() for x in trained]}
    rows_used = [f"fact/{t}" for t in (*EACH_OR, "or100")]
    notes = [
        "Per-action accuracy (the paper's metric), Edit, F1@50 and frame accuracy of the frozen FACT, %."
    ]
    return Table(
        "table2",
        "Table II: the segmenter at the action level",
        header,
        rows,
        numbers,
        c.provenance(rows_used),
        notes,
    )


def table3(c: Collector) -> Table:
    paper = paper_results()["table3"]
    header = ["Segmentation Acc. (%)", "Mean Acc. (%) ours", "SD (%) ours", "paper mean", "paper SD"]
    base = c.cell("ctrgcn/or100", "or100")
    rows = [
        [
            "Baseline (CTR-GCN)",
            f"{base.mean:.2f}" if base.mean is not None else "-",
            f"{base.sd:.2f}" if base.sd is not None else "-",
            f"{paper['baseline']:.2f}",
            "-",
        ]
    ]
    numbers: dict[str, Any] = {"baseline": base.json()}
    for acc in SEGACC:
        cell = c.cell(segacc_row(acc), "or100")
        pm, psd = paper["rows"][acc]
        rows.append(
            [
                acc,
                f"{cell.mean:.2f}" if cell.mean is not None else "-",
                f"{cell.sd:.2f}" if cell.sd is not None else "-",
                f"{pm:.2f}",
                f"{psd:.2f}" if psd is not None else "-",
            ]
        )
        numbers[acc] = cell.json()
    used = ["ctrgcn/or100", *[segacc_row(a) for a in SEGACC]]
    notes = [
        "Top-1 at OR 100 %: SASI + CTR-GCN on ground-truth sub-actions with injected action-level errors."
    ]
    return Table(
        "table3",
        "Table III: simulated segmentation accuracy",
        header,
        rows,
        numbers,
        c.provenance(used),
        notes,
    )


def _ablation_table(
    c: Collector, name: str, title: str, header: list[str], names: dict[str, str], full: str
) -> Table:
    """Tables IV and V: one row per ablation recipe, top-1 at OR 100 %; the row ``full`` is Table I's SASI."""
    paper = paper_results()[name]["rows"]
    rows, numbers, used = [], {}, []
    for key in names:
        row = "sasi_ctrgcn/or100" if key == full else f"{key}/or100"
        cell = c.cell(row, "or100")
        rows.append([names[key], cell.text(), f"{paper[key]:.2f}"])
        numbers[key] = cell.json()
        used.append(row)
    return Table(name, title, header, rows, numbers, c.provenance(used))


def table4(c: Collector) -> Table:
    return _ablation_table(
        c,
        "table4",
        "Table IV: fusion strategies (top-1 at OR 100 %)",
        ["Fusion Method", "Acc. (%) ours", "paper"],
        FUSION_NAMES,
        "fusion_xattn_res",
    )


def table5(c: Collector) -> Table:
    return _ablation_table(
        c,
        "table5",
        "Table V: semantic loss and text retrieval (top-1 at OR 100 %)",
        ["Method", "Recognition Acc. (%) ours", "paper"],
        TABLE5_NAMES,
        "full",
    )


TABLES = {"table1": table1, "table2": table2, "table3": table3, "table4": table4, "table5": table5}
