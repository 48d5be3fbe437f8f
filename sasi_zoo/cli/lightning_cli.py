"""``SasiCLI``: the LightningCLI behind ``python -m sasi_zoo fit|validate|test|predict RECIPE.yaml``.

On top of LightningCLI (subclass mode for both the task and the DataModule):

* the DataModule's ``num_classes, in_channels, num_sub_actions, max_sub_actions, label_maps`` are linked
  into ``model.init_args`` when the classes are instantiated (a task without such a parameter is skipped);
* a checkpoint callback configurable as ``checkpoint.*`` (default: best ``val/top1``, plus ``last.ckpt``
  rewritten at every epoch end), and the callbacks of ``sasi_zoo.tasks.callbacks`` (random-number state in
  every checkpoint, a resumable stop on SIGTERM/SIGINT, the data settings stored in and checked against
  every checkpoint);
* ``--ckpt_path last`` resumes the newest ``version_<n>/checkpoints/last.ckpt`` of the run root and keeps
  logging into that ``version_<n>``; no such file is an error;
* ``test`` needs ``--ckpt_path`` (results of an untrained network are refused);
* a rich progress bar, a ``CSVLogger`` (and a ``TensorBoardLogger`` when ``tensorboard`` is installed) unless
  the recipe sets ``trainer.logger``; ``trainer.default_root_dir`` defaults to ``runs/<recipe name>``;
* the config is saved in every run's log folder;
* ``fit`` ends by testing the best checkpoint at every observation ratio (``--test_after_fit false`` to skip);
* mistakes in the command line (an unknown or abbreviated key, a missing recipe) raise :class:`CLIError`
  with one line (and a "did you mean" where a key is close to a known one).
"""

from __future__ import annotations

import csv
import difflib
import importlib
import importlib.util
import inspect
import io
import re
import warnings
from argparse import ArgumentError
from pathlib import Path
from typing import Any

from lightning.pytorch import LightningDataModule, LightningModule, Trainer
from lightning.pytorch.callbacks import BasePredictionWriter, ProgressBar, RichProgressBar
from lightning.pytorch.cli import LightningArgumentParser, LightningCLI
from lightning.pytorch.loggers import CSVLogger, Logger
from lightning.pytorch.loggers.csv_logs import ExperimentWriter
from lightning.pytorch.loggers.logger import rank_zero_experiment
from lightning.pytorch.utilities.exceptions import SIGTERMException

from sasi_zoo.core.io import atomic_write_text
from sasi_zoo.tasks.callbacks import DataSettings, LatestCheckpoint, ResumeState

LINKED_FROM_DATA = ("num_classes", "in_channels", "num_sub_actions", "max_sub_actions", "label_maps")
CHECKPOINT_DEFAULTS = {
    "checkpoint.monitor": "val/top1",
    "checkpoint.mode": "max",
    "checkpoint.save_last": True,
    "checkpoint.filename": "best-epoch{epoch:03d}",
    "checkpoint.auto_insert_metric_name": False,
}
SUBCOMMANDS = ("fit", "validate", "test", "predict")
STRICT_PARSER = {"allow_abbrev": False, "exit_on_error": False}


class CLIError(Exception):
    """A usage mistake, reported as one line (``python -m sasi_zoo`` exits with status 2)."""


class ResumedCSVLogger(CSVLogger):
    """``CSVLogger`` that appends to the ``metrics.csv`` of the version folder it resumes (``CSVLogger``
    itself deletes that file)."""

    @property
    @rank_zero_experiment
    def experiment(self) -> Any:
        if self._experiment is not None:
            return self._experiment
        path = Path(self.log_dir) / ExperimentWriter.NAME_METRICS_FILE
        previous = path.read_text() if path.is_file() else ""
        with warnings.catch_warnings():
            warnings.filterwarnings(
                "ignore", message=".*Previous log files in this directory will be deleted"
            )
            writer = super().experiment
        if previous:
            atomic_write_text(path, previous)
            writer.metrics_keys = list(csv.DictReader(io.StringIO(previous)).fieldnames or [])
        return writer


def default_loggers(root: str | Path, version: int | None = None) -> list[Logger]:
    """A CSV logger in ``<root>/version_<n>`` (the next free ``n``, or ``version``, whose ``metrics.csv`` is
    then continued), and TensorBoard in the same folder when it is installed."""
    logger_class = CSVLogger if version is None else ResumedCSVLogger
    csv_logger = logger_class(save_dir=str(root), name="", version=version)
    loggers: list[Logger] = [csv_logger]
    if importlib.util.find_spec("tensorboard") is not None:
        from lightning.pytorch.loggers import TensorBoardLogger

        loggers.append(TensorBoardLogger(save_dir=str(root), name="", version=csv_logger.version))
    return loggers


def newest_last_checkpoint(root: str | Path) -> tuple[Path, int]:
    """``(<root>/version_<n>/checkpoints/last.ckpt, n)`` for the largest ``n`` that has one."""
    found = []
    for folder in Path(root).glob("version_*"):
        match = re.fullmatch(r"version_(\d+)", folder.name)
        if match and (folder / "checkpoints" / "last.ckpt").is_file():
            found.append((int(match.group(1)), folder / "checkpoints" / "last.ckpt"))
    if not found:
        raise CLIError(
            f"--ckpt_path last: no {root}/version_*/checkpoints/last.ckpt to resume (start the run without "
            "--ckpt_path, or give a checkpoint file)"
        )
    version, path = max(found)
    return path, version


def _option_names(parser: Any) -> list[str]:
    return [s for action in parser._actions for s in action.option_strings if s.startswith("--")]


def _init_parameters(class_path: str) -> list[str]:
    """Constructor parameters of ``class_path`` and of the classes it forwards ``**kwargs`` to."""
    module, _, name = class_path.rpartition(".")
    try:
        cls = getattr(importlib.import_module(module), name)
    except (ImportError, AttributeError, ValueError):
        return []
    names: list[str] = []
    for klass in cls.__mro__:
        init = klass.__dict__.get("__init__")
        if init is not None:
            names += [p for p in inspect.signature(init).parameters if p not in ("self", "args", "kwargs")]
    return names


def explain_parse_error(message: str, options: list[str]) -> str:
    """One line for a jsonargparse error: its first line, plus "did you mean" for an unrecognised key."""
    lines = [line.strip() for line in message.strip().splitlines() if line.strip()]
    first = lines[0] if lines else "invalid arguments"
    hints = []
    if "nrecognized arguments" in first:
        for key in re.findall(r"(--[\w.\-]+)", first):
            hints += difflib.get_close_matches(key.split("=")[0], options, n=1, cutoff=0.75)
    nested = re.search(r"Option '([\w.\-]+)' is not accepted", message)
    group = re.match(r'Parser key "([\w.]+)"', first)
    if nested:
        first = f"{first.rstrip(':')}: key {nested.group(1)!r} is not an argument of that class"
        class_path = re.search(r"given class_path '([\w.]+)'", message)
        if group and class_path:
            close = difflib.get_close_matches(nested.group(1), _init_parameters(class_path.group(1)), n=1)
            hints += [f"--{group.group(1)}.{name}" for name in close]
    tail = "; did you mean " + " or ".join(hints) + "?" if hints else ""
    return f"{first}{tail} (see --help)"


class SasiCLI(LightningCLI):
    def __init__(self, args: list[str] | None = None, run: bool = True, **kwargs: Any) -> None:
        kwargs.setdefault("save_config_kwargs", {"overwrite": True})
        kwargs.setdefault("parser_kwargs", {**STRICT_PARSER, **{s: dict(STRICT_PARSER) for s in SUBCOMMANDS}})
        self._resume_version: int | None = None
        super().__init__(
            LightningModule,
            LightningDataModule,
            subclass_mode_model=True,
            subclass_mode_data=True,
            auto_configure_optimizers=False,
            args=args,
            run=run,
            **kwargs,
        )

    def add_arguments_to_parser(self, parser: LightningArgumentParser) -> None:
        for key in LINKED_FROM_DATA:
            parser.link_arguments(f"data.{key}", f"model.init_args.{key}", apply_on="instantiate")
        parser.add_lightning_class_args(LatestCheckpoint, "checkpoint")
        parser.set_defaults(CHECKPOINT_DEFAULTS)
        parser.add_argument(
            "--test_after_fit",
            type=bool,
            default=True,
            help="fit only: test the best checkpoint at every observation ratio once training ends",
        )

    def parse_arguments(self, parser: LightningArgumentParser, args: Any) -> None:
        try:
            super().parse_arguments(parser, args)
        except ArgumentError as error:
            parsers = [parser, *getattr(self, "_subcommand_parsers", {}).values()]
            options = [o for p in parsers for o in _option_names(p)]
            raise CLIError(explain_parse_error(str(error), options)) from None
        subcommand = self.config.get("subcommand")
        if subcommand and self.config[subcommand].get("ckpt_path") == "last":
            path, version = newest_last_checkpoint(self._run_root(self.config[subcommand]))
            self.config[subcommand]["ckpt_path"] = str(path)
            self._resume_version = version if subcommand == "fit" else None
        if subcommand == "test" and not self.config[subcommand].get("ckpt_path"):
            raise CLIError(
                "test needs --ckpt_path CHECKPOINT (a trained model, or 'last'): without one it would score "
                "an untrained network"
            )

    def _run_root(self, config: Any) -> str:
        root = config.get("trainer", {}).get("default_root_dir")
        if root is not None:
            return str(root)
        paths = [str(c) for c in (config.get("config") or []) if c is not None]
        return str(Path("runs") / Path(paths[0]).stem) if paths else "."

    def instantiate_trainer(self, **kwargs: Any) -> Trainer:
        trainer_cfg = self._get(self.config_init, "trainer", default={})
        subcommand_config = self.config[self.subcommand] if self.subcommand else self.config
        root = self._run_root(subcommand_config)
        if trainer_cfg.get("default_root_dir") is None:
            kwargs["default_root_dir"] = root
        if trainer_cfg.get("logger") in (None, True):
            kwargs["logger"] = default_loggers(root, self._resume_version)
        configured = trainer_cfg.get("callbacks") or []
        configured = configured if isinstance(configured, list) else [configured]
        callbacks: list[Any] = [ResumeState(), DataSettings()]
        wants_bar = trainer_cfg.get("enable_progress_bar") is not False
        if wants_bar and not any(isinstance(c, ProgressBar) for c in configured):
            callbacks.append(RichProgressBar())
        if self.subcommand == "predict" and not any(isinstance(c, BasePredictionWriter) for c in configured):
            from sasi_zoo.inference.writer import JsonlPredictionWriter

            callbacks.append(JsonlPredictionWriter())  # predictions.jsonl in the run's log folder
        self.trainer_defaults = {**self.trainer_defaults, "callbacks": callbacks}
        return super().instantiate_trainer(**kwargs)

    def _run_subcommand(self, subcommand: str) -> None:
        try:
            super()._run_subcommand(subcommand)
        except SIGTERMException:
            state = next((c for c in self.trainer.callbacks if isinstance(c, ResumeState)), None)
            if state is not None and state.interrupted is not None:
                raise state.interrupted from None
            raise

    def after_fit(self) -> None:
        if not self._get(self.config, "test_after_fit", True) or self.trainer.interrupted:
            return
        best = self.trainer.checkpoint_callback.best_model_path if self.trainer.checkpoint_callback else ""
        self.trainer.test(self.model, datamodule=self.datamodule, ckpt_path=best or None, verbose=False)
