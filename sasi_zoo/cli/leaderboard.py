"""``python -m sasi_zoo leaderboard --suite table1|...|all --data ROOT [--budget smoke|cpu|paper] ...``.

Runs every recipe the chosen tables need (segmenters before SASI), skipping runs that are already done, so
an interrupted command resumes where it stopped; then writes, under ``--out``: one markdown, CSV and JSON
file per table (ours beside the paper's numbers; the JSON lists every run's provenance), the plots, the
attention maps of Fig. 4 (``fig4/``) and ``summary.md``. ``--dry-run`` prints the plan and the command
of every run without running anything. See ``sasi_zoo/leaderboard/budgets.py`` for the budgets.
"""

from __future__ import annotations

import argparse
import shutil
import sys
import time
from pathlib import Path

from sasi_zoo.core.io import atomic_write_text
from sasi_zoo.leaderboard.budgets import BUDGETS
from sasi_zoo.leaderboard.runner import Outcome, Runner
from sasi_zoo.leaderboard.suites import SUITES, Run, plan


def parse_args(argv: list[str]) -> argparse.Namespace:
    p = argparse.ArgumentParser(
        prog="python -m sasi_zoo leaderboard", description=__doc__.split("\n\n")[1], allow_abbrev=False
    )
    p.add_argument("--suite", nargs="+", default=["all"], choices=[*SUITES, "all"])
    p.add_argument("--data", required=True, help="BABEL-format root (e.g. data/synthetic)")
    p.add_argument("--budget", default="cpu", choices=sorted(BUDGETS))
    p.add_argument("--seeds", type=int, nargs="+", default=[0])
    p.add_argument(
        "--core-seeds",
        type=int,
        nargs="*",
        default=None,
        help="more seeds for Table I's CTR-GCN and SASI + CTR-GCN rows (e.g. 0 1 2)",
    )
    p.add_argument("--out", default=None, help="results folder (default results/<data folder name>)")
    p.add_argument(
        "--jobs",
        type=int,
        default=2,
        help="runs side by side, one torch thread each (0: one after the other in this process)",
    )
    p.add_argument(
        "--only",
        nargs="*",
        default=None,
        help="run only these rows (ctrgcn/or100) or models (ctrgcn), and what they need",
    )
    p.add_argument("--dry-run", action="store_true", help="print the plan and the commands, run nothing")
    p.add_argument("--report-only", action="store_true", help="write the tables of the runs already done")
    return p.parse_args(argv)


def _select(runs: list[Run], only: list[str] | None) -> list[Run]:
    if not only:
        return runs
    keep = {r.name for r in runs if any(r.row == o or r.row.startswith(f"{o}/") for o in only)}
    by_name = {r.name: r for r in runs}
    stack = list(keep)
    while stack:  # keep what the selected runs need
        for need in by_name[stack.pop()].needs:
            if need not in keep:
                keep.add(need)
                stack.append(need)
    return [r for r in runs if r.name in keep]


def dry_run(runner: Runner) -> None:
    for i, run in enumerate(runner.runs, 1):
        state = "done" if runner.is_done(run) else "to run"
        needs = f"  (needs {', '.join(run.needs)})" if run.needs else ""
        print(f"{i:3d}. [{state}] {run.name}: {run.recipe}{needs}")
        if run.kind == "fit":
            print(f"      python -m sasi_zoo fit {runner.folder(run) / 'recipe.yaml'}")
    todo = sum(not runner.is_done(r) for r in runner.runs)
    print(f"{len(runner.runs)} runs, {todo} to run, budget {runner.budget.name}, results in {runner.out}")


def execute(runner: Runner) -> list[Outcome]:
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    columns = (TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn())
    with Progress(*columns, transient=False) as progress:
        overall = progress.add_task("leaderboard runs", total=len(runner.runs))
        current: dict[str, int] = {}

        def notify(event: str, run: Run, outcome: Outcome | None) -> None:
            if event == "start":
                epochs = runner.config(run)["trainer"].get("max_epochs") if run.kind == "fit" else None
                current[run.name] = progress.add_task(f"  {run.name}", total=epochs or 1)
                return
            if run.name in current:
                progress.remove_task(current.pop(run.name))
            progress.advance(overall)
            if outcome is not None and outcome.status in ("failed", "blocked"):
                progress.console.print(f"[red]{outcome.status}[/red] {run.name}: {outcome.message}")
            elif outcome is not None and outcome.status == "done":
                progress.console.print(f"done {run.name} ({outcome.seconds / 60:.1f} min)")

        def poll() -> None:  # epochs of the running runs, from their metrics.csv
            for name, task in current.items():
                progress.update(task, completed=_epochs_done(runner, runner.by_name[name]))

        return _with_polling(runner, notify, poll)


def _epochs_done(runner: Runner, run: Run) -> int:
    from sasi_zoo.leaderboard.runner import newest

    path = newest(runner.folder(run), "**/metrics.csv")
    if path is None:
        return 0
    lines = [line for line in path.read_text().splitlines()[1:] if line]
    epochs = {line.split(",")[0] for line in lines}
    return max(0, len(epochs) - 1)


def _with_polling(runner: Runner, notify, poll) -> list[Outcome]:
    import threading

    stop = threading.Event()

    def loop() -> None:
        while not stop.wait(2.0):
            try:
                poll()
            except (OSError, ValueError, RuntimeError):
                pass  # a metrics file being written: read it at the next tick

    thread = threading.Thread(target=loop, daemon=True)
    thread.start()
    try:
        return runner.execute(notify)
    finally:
        stop.set()
        thread.join()


def write_report(runner: Runner, runs: list[Run], suites: list[str]) -> list[Path]:
    from sasi_zoo.leaderboard.plots import plot_all
    from sasi_zoo.leaderboard.report import TABLES, Collector

    chosen = list(SUITES) if "all" in suites else suites
    collector = Collector(runner, runs)
    tables = {name: TABLES[name](collector) for name in chosen if name in TABLES}
    out = runner.out
    paths: list[Path] = []
    for table in tables.values():
        paths += table.write(out)
    paths += plot_all(tables, runner, runs, out)
    for run in runs:
        if run.kind == "attention" and runner.is_done(run):
            target = out / "fig4" / run.row.split("/", 1)[1]
            shutil.copytree(runner.folder(run) / "maps", target, dirs_exist_ok=True)
            paths.append(target)
    summary = "\n".join(t.markdown() for t in tables.values())
    paths.append(
        atomic_write_text(out / "summary.md", f"# Leaderboard ({runner.budget.name} budget)\n\n{summary}")
    )
    return paths


def main(argv: list[str]) -> int:
    args = parse_args(argv)
    if not Path(args.data).is_dir():
        print(
            f"leaderboard: data root {args.data!r} does not exist (python -m sasi_zoo data synth --out "
            f"{args.data} writes the synthetic benchmark)",
            file=sys.stderr,
        )
        return 2
    out = Path(args.out or Path("results") / Path(args.data).resolve().name)
    planned = plan(args.suite, args.seeds, args.core_seeds)
    runs = _select(planned, args.only)
    runner = Runner(runs, BUDGETS[args.budget], args.data, out, jobs=args.jobs)
    if args.dry_run:
        dry_run(runner)
        return 0
    outcomes: list[Outcome] = []
    if not args.report_only:
        started = time.time()
        outcomes = execute(runner)
        print(
            f"{sum(o.status == 'done' for o in outcomes)} runs trained, "
            f"{sum(o.status == 'cached' for o in outcomes)} already done, "
            f"in {(time.time() - started) / 60:.1f} min"
        )
    # the tables hold every finished run of the suites, not only the --only selection: a partial command
    # must not blank out rows that an earlier one wrote
    for path in write_report(runner, planned, args.suite):
        print(f"wrote {path}")
    failed = [o for o in outcomes if o.status in ("failed", "blocked")]
    for o in failed:
        print(f"{o.status}: {o.run.name}: {o.message}", file=sys.stderr)
    return 1 if failed else 0
