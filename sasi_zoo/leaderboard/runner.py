"""Run a leaderboard plan: each run once, dependencies first, finished runs skipped, progress shown.

Every run lives in ``<out>/runs/<row>/seed<k>/``: ``recipe.yaml`` (the recipe with the budget merged in,
exactly what was trained), ``run.log`` (its output), the Lightning log folder (checkpoints, metrics.csv,
test_results.json), ``legs.json`` (when each start of it began and which checkpoint it resumed) and, once
it has succeeded, ``DONE.json`` with its provenance. A run without ``DONE.json`` is not finished: it is
resumed from its ``last.ckpt`` when there is one, else started again. Its recorded ``seconds`` add up the
work of every start that a later one resumed from (up to the checkpoint it resumed), not only the last one.
Runs go through ``python -m sasi_zoo fit`` in child processes, ``jobs`` side by side with one torch thread
each: forked from this process where the platform allows it (the zoo and Lightning are imported once, which
matters for many short runs such as the smoke budget), else new interpreters; ``jobs=0`` runs them one after
the other inside this process.
"""

from __future__ import annotations

import contextlib
import json
import multiprocessing
import os
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import yaml

from sasi_zoo.core.io import atomic_write_json, atomic_write_text
from sasi_zoo.core.provenance import git_commit
from sasi_zoo.leaderboard.budgets import Budget, apply_budget
from sasi_zoo.leaderboard.suites import Run

DONE = "DONE.json"
LEGS = "legs.json"
RESULTS = "test_results.json"
THREAD_ENV = ("OMP_NUM_THREADS", "MKL_NUM_THREADS")


def default_repo() -> Path:
    """The checkout the package runs from (its ``recipes/``), else the current folder."""
    here = Path(__file__).resolve().parents[2]
    return here if (here / "recipes").is_dir() else Path.cwd()


def newest(folder: Path, pattern: str) -> Path | None:
    found = sorted(folder.glob(pattern), key=lambda p: p.stat().st_mtime)
    return found[-1] if found else None


@dataclass
class Outcome:
    run: Run
    status: str  # "done" (now), "cached" (earlier), "failed", "blocked" (a needed run failed)
    seconds: float = 0.0
    message: str = ""


class _Forked:
    """A forked child with the ``poll()``/``returncode`` of ``subprocess.Popen``."""

    def __init__(self, process: multiprocessing.Process) -> None:
        self.process = process

    def poll(self) -> int | None:
        return self.process.exitcode

    @property
    def returncode(self) -> int | None:
        return self.process.exitcode


def _forked_run(argv: list[str], log: Path, cwd: Path) -> None:
    """Body of a forked child: output to ``log``, one torch thread, ``python -m sasi_zoo ARGV``, exit."""
    import traceback

    import torch

    sys.stdout.flush()
    sys.stderr.flush()
    fd = os.open(log, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
    os.dup2(fd, 1)
    os.dup2(fd, 2)
    os.chdir(cwd)
    torch.set_num_threads(1)
    code = 1
    try:
        from sasi_zoo.__main__ import main

        code = int(main(argv) or 0)
    except SystemExit as err:
        code = err.code if isinstance(err.code, int) else 1
    except BaseException:  # reported in the run's log; the plan goes on
        traceback.print_exc()
    finally:
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(code)


class Runner:
    """Executes ``runs`` (in plan order) under ``budget`` on ``data_root``, writing under ``out``."""

    def __init__(
        self,
        runs: list[Run],
        budget: Budget,
        data_root: str,
        out: str | Path,
        jobs: int = 2,
        repo: str | Path | None = None,
    ) -> None:
        self.runs = runs
        self.budget = budget
        self.data_root = str(data_root)
        self.out = Path(out)
        self.jobs = jobs
        self.repo = Path(repo) if repo is not None else default_repo()
        self.by_name = {r.name: r for r in runs}
        self.commit_at_start: dict[str, str | None] = {}  # the code a run trained with, not at its end

    # --- where things are ------------------------------------------------------------------------
    def folder(self, run: Run) -> Path:
        return self.out / "runs" / run.row / f"seed{run.seed}"

    def is_done(self, run: Run) -> bool:
        return (self.folder(run) / DONE).is_file()

    def results(self, run: Run) -> dict[str, Any] | None:
        """The run's ``test_results.json`` (the newest, after a resume), or None."""
        path = newest(self.folder(run), f"**/{RESULTS}")
        return json.loads(path.read_text()) if path else None

    # --- what a run executes ---------------------------------------------------------------------
    def config(self, run: Run) -> dict[str, Any]:
        recipe = yaml.safe_load((self.repo / run.recipe).read_text())
        config = apply_budget(recipe, run, self.budget, self.data_root)
        trainer = config.setdefault("trainer", {})
        trainer["default_root_dir"] = str(self.folder(run))
        trainer["enable_progress_bar"] = False
        for need in run.needs:
            if self.by_name[need].model == "fact":
                config["model"]["init_args"]["segmenter_checkpoint"] = str(self.segmenter(self.by_name[need]))
        return config

    def segmenter(self, run: Run) -> Path:
        """Where the SASI runs load the segmenter trained by ``run``: its folder, or, where its checkpoints
        are gone (committed results are kept without them, so in a fresh clone), the shipped model folder
        whose pretrained config names that run's ``recipe.yaml`` as its recipe."""
        from sasi_zoo.hub.pretrained_cfgs import pretrained_cfgs, resolve_source
        from sasi_zoo.tasks.subaction_sources import resolve_segmenter_checkpoint

        folder = self.folder(run)
        with contextlib.suppress(FileNotFoundError):
            resolve_segmenter_checkpoint(str(folder))
            return folder
        recipe = (folder / "recipe.yaml").resolve()
        for cfg in pretrained_cfgs():
            shipped = Path(resolve_source(cfg))
            if (self.repo / cfg.recipe).resolve() == recipe and (shipped / "config.json").is_file():
                return shipped
        return folder

    def argv(self, run: Run) -> list[str]:
        """``python -m sasi_zoo`` arguments of ``run`` (writes its ``recipe.yaml``)."""
        folder = self.folder(run)
        if run.kind == "attention":
            trained = self.by_name[run.needs[0]]
            ckpt = newest(self.folder(trained), "**/checkpoints/best*.ckpt")
            if ckpt is None:
                raise FileNotFoundError(f"{run.name}: no best checkpoint under {self.folder(trained)}")
            return [
                "attention",
                "--checkpoint",
                str(ckpt),
                "--out",
                str(folder / "maps"),
                "--samples",
                "0",
                "1",
                "2",
                "3",
            ]
        recipe = atomic_write_text(folder / "recipe.yaml", yaml.safe_dump(self.config(run), sort_keys=False))
        argv = ["fit", str(recipe)]
        last = newest(folder, "**/checkpoints/last.ckpt")
        return argv + ["--ckpt_path", str(last)] if last else argv

    def _begin_leg(self, run: Run, argv: list[str]) -> None:
        """Record in ``legs.json`` that a start of ``run`` begins now, and the checkpoint time it resumes."""
        legs = self.legs(run)
        resumed = Path(argv[argv.index("--ckpt_path") + 1]).stat().st_mtime if "--ckpt_path" in argv else None
        legs.append({"started": time.time(), "resumed_checkpoint_time": resumed})
        atomic_write_json(self.folder(run) / LEGS, legs)

    def legs(self, run: Run) -> list[dict[str, float | None]]:
        """The starts recorded in the run's ``legs.json`` (none yet: an empty list)."""
        path = self.folder(run) / LEGS
        return json.loads(path.read_text()) if path.is_file() else []

    def worked_seconds(self, run: Run, seconds: float) -> tuple[float, int]:
        """``seconds`` of the last start plus, for each start that resumed, the time the start before it had
        worked up to the checkpoint it resumed (work after that checkpoint was lost and done again).
        Returns the total and the number of starts that count."""
        legs = self.legs(run)
        total, counted = seconds, 1
        for before, leg in reversed(list(zip(legs, legs[1:]))):
            if leg["resumed_checkpoint_time"] is None:
                break  # started afresh: nothing earlier went into this run
            total += max(0.0, leg["resumed_checkpoint_time"] - before["started"])
            counted += 1
        return total, counted

    # --- execution -------------------------------------------------------------------------------
    def execute(self, progress: Callable[[str, Run, Outcome | None], None] | None = None) -> list[Outcome]:
        """Run everything not done yet; a run whose dependency failed is ``blocked``. Returns the outcomes
        in plan order. ``progress(event, run, outcome)`` is told ``"start"`` and ``"end"`` of each run."""
        notify = progress or (lambda *_: None)
        outcomes: dict[str, Outcome] = {}
        pending = list(self.runs)
        active: dict[str, tuple[Any, float]] = {}
        while pending or active:
            for run in list(pending):
                if self.is_done(run):
                    outcomes[run.name] = Outcome(run, "cached")
                    pending.remove(run)
                    notify("end", run, outcomes[run.name])
                elif any(outcomes.get(n) and outcomes[n].status in ("failed", "blocked") for n in run.needs):
                    outcomes[run.name] = Outcome(run, "blocked", message=f"needs {', '.join(run.needs)}")
                    pending.remove(run)
                    notify("end", run, outcomes[run.name])
            ready = _ready(pending, outcomes)
            if self.jobs <= 0 and ready:
                run = ready[0]
                pending.remove(run)
                notify("start", run, None)
                outcomes[run.name] = self._run_here(run)
                notify("end", run, outcomes[run.name])
                continue
            while ready and len(active) < self.jobs:
                run = ready.pop(0)
                pending.remove(run)
                notify("start", run, None)
                try:
                    active[run.name] = (self._spawn(run), time.time())
                except (OSError, FileNotFoundError) as err:
                    outcomes[run.name] = Outcome(run, "failed", message=str(err))
                    notify("end", run, outcomes[run.name])
            for name, (proc, started) in list(active.items()):
                if proc.poll() is None:
                    continue
                del active[name]
                run = self.by_name[name]
                outcomes[name] = self._finish(run, proc.returncode, time.time() - started)
                notify("end", run, outcomes[name])
            if active:
                time.sleep(1.0)
            elif pending and not _ready(pending, outcomes):  # asked again: a run may just have finished
                break  # unreachable dependencies (not in the plan): nothing more can run
        return [outcomes.get(r.name, Outcome(r, "blocked", message="not reachable")) for r in self.runs]

    def _spawn(self, run: Run) -> Any:
        """Start ``run`` in a child process: forked from this one where the platform allows it (the zoo and
        Lightning are imported once, here), else a new interpreter. Either has ``poll()``/``returncode``."""
        folder = self.folder(run)
        folder.mkdir(parents=True, exist_ok=True)
        argv = self.argv(run)
        self._begin_leg(run, argv)
        self.commit_at_start[run.name] = git_commit(self.repo)
        if "fork" in multiprocessing.get_all_start_methods():
            import sasi_zoo.cli.lightning_cli  # noqa: F401 - imported before the fork, shared by every child

            child = multiprocessing.get_context("fork").Process(
                target=_forked_run, args=(argv, folder / "run.log", self.repo), daemon=False
            )
            child.start()
            return _Forked(child)
        env = {**os.environ, **{k: "1" for k in THREAD_ENV}}
        with open(folder / "run.log", "ab") as log:  # the child keeps its own copy of the descriptor
            return subprocess.Popen(
                [sys.executable, "-m", "sasi_zoo", *argv],
                stdout=log,
                stderr=subprocess.STDOUT,
                env=env,
                cwd=self.repo,
            )

    def _run_here(self, run: Run) -> Outcome:
        from sasi_zoo.__main__ import main

        folder = self.folder(run)
        folder.mkdir(parents=True, exist_ok=True)
        started = time.time()
        code = 1
        self.commit_at_start[run.name] = git_commit(self.repo)
        try:
            argv = self.argv(run)
            self._begin_leg(run, argv)
            with (
                open(folder / "run.log", "a") as log,
                contextlib.redirect_stdout(log),
                contextlib.redirect_stderr(log),
            ):
                code = int(main(argv) or 0)
        except SystemExit as err:
            code = err.code if isinstance(err.code, int) else 1
        except Exception as err:  # a failed run is reported and the plan goes on
            with open(folder / "run.log", "a") as log:
                log.write(f"\n{type(err).__name__}: {err}\n")
        return self._finish(run, code, time.time() - started)

    def _finish(self, run: Run, code: int, seconds: float) -> Outcome:
        folder = self.folder(run)
        if code != 0:
            return Outcome(run, "failed", seconds, f"exit {code}, see {folder / 'run.log'}")
        if run.kind == "fit" and self.results(run) is None:
            return Outcome(run, "failed", seconds, f"no {RESULTS} under {folder} (see run.log)")
        atomic_write_json(folder / DONE, self.provenance(run, seconds))
        return Outcome(run, "done", seconds)

    def provenance(self, run: Run, seconds: float) -> dict[str, Any]:
        """What produced a run: recipe, budget, overrides, seed, commit, time, data and sub-action source."""
        results = self.results(run) or {}
        seconds, starts = self.worked_seconds(run, seconds)
        return {
            "run": run.name,
            "recipe": run.recipe,
            "budget": self.budget.name,
            "overrides": run.overrides,
            "needs": list(run.needs),
            "seed": run.seed,
            "config": str(self.folder(run) / "recipe.yaml"),
            "commit": self.commit_at_start.get(run.name),
            "finished": datetime.now(timezone.utc).isoformat(timespec="seconds"),
            "seconds": round(seconds, 1),
            "starts": starts,
            "data_root": self.data_root,
            "data": results.get("data"),
            "sub_action_source": results.get("sub_action_source"),
        }


def _ready(pending: list[Run], outcomes: dict[str, Outcome]) -> list[Run]:
    """The pending runs whose dependencies are all done."""
    ok = ("done", "cached")
    return [r for r in pending if all(n in outcomes and outcomes[n].status in ok for n in r.needs)]
