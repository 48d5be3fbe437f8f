"""``python -m sasi_zoo COMMAND ...`` (also the ``sasi-zoo`` console script).

``fit | validate | test | predict [RECIPE.yaml] [--key value ...]`` run LightningCLI (``sasi_zoo.cli.
lightning_cli``); a recipe given positionally is read as ``--config RECIPE.yaml``. Every other command is a
module ``sasi_zoo.cli.<command>`` whose ``main(argv) -> int`` gets the remaining arguments.
"""

from __future__ import annotations

import importlib
import logging
import os
import pkgutil
import shlex
import sys
import warnings
from pathlib import Path

TRAINER_COMMANDS = ("fit", "validate", "test", "predict")
_NOT_COMMANDS = {"lightning_cli"}
# Lightning warnings that are noise for the zoo (each reviewed; an empty loader's warning is not among them:
# the CLI refuses an empty test split and the DataModule an empty training split):
_QUIET = (
    r".*does not have many workers.*",  # a speed hint; data.num_workers is a documented recipe setting
    r".*Checkpoint directory .* exists and is not empty.*",  # --ckpt_path last resumes into its own folder
    r".*The number of training batches .* is smaller than the logging interval.*",  # tiny data sets
    r".*isinstance\(treespec, LeafSpec\).*",  # a torch deprecation inside Lightning's own code
)


def _drop_tips(record: logging.LogRecord) -> bool:
    return not str(record.msg).startswith("💡 Tip")


def available_commands() -> list[str]:
    import sasi_zoo.cli

    extra = [m.name for m in pkgutil.iter_modules(sasi_zoo.cli.__path__) if not m.name.startswith("_")]
    return [*TRAINER_COMMANDS, *sorted(set(extra) - _NOT_COMMANDS - set(TRAINER_COMMANDS))]


def recipe_as_config(argv: list[str]) -> list[str]:
    """``fit recipe.yaml ...`` -> ``fit --config recipe.yaml ...`` (LightningCLI's flag is not positional)."""
    if len(argv) >= 2 and argv[0] in TRAINER_COMMANDS and argv[1].endswith((".yaml", ".yml", ".json")):
        if not argv[1].startswith("-"):
            return [argv[0], "--config", *argv[1:]]
    return list(argv)


def _usage() -> str:
    return (
        "usage: python -m sasi_zoo COMMAND [RECIPE.yaml] [--key value ...]\n"
        f"commands: {', '.join(available_commands())}\n"
        "e.g. python -m sasi_zoo fit recipes/quickstart.yaml --trainer.max_epochs 2"
    )


def _without_option(argv: list[str], option: str) -> list[str]:
    """``argv`` without ``option VALUE`` and ``option=VALUE``."""
    out, skip = [], False
    for arg in argv:
        if skip or arg.startswith(option + "="):
            skip = False
            continue
        skip = arg == option
        if not skip:
            out.append(arg)
    return out


def run_trainer_command(argv: list[str]) -> int:
    """Run LightningCLI on ``argv``; a usage mistake, a refused checkpoint, a non-finite loss or a signal ends
    with one line on stderr and a non-zero status (2: usage, 1: run failed, 128 + signal: interrupted)."""
    os.environ.setdefault("JSONARGPARSE_DEPRECATION_WARNINGS", "off")
    for pattern in _QUIET:
        warnings.filterwarnings("ignore", message=pattern)
    for name in ("lightning.pytorch.utilities.rank_zero", "lightning.fabric.utilities.rank_zero"):
        logging.getLogger(name).addFilter(_drop_tips)
    from sasi_zoo.cli.lightning_cli import CLIError, SasiCLI
    from sasi_zoo.data.problems import BabelDataError
    from sasi_zoo.tasks.callbacks import DataSettingsMismatch, Interrupted
    from sasi_zoo.tasks.recognition import NonFiniteLossError

    args = recipe_as_config(argv)
    if len(args) > 2 and args[1] == "--config" and not Path(args[2]).is_file():
        print(f"error: recipe {args[2]} not found (recipes are under recipes/, e.g. recipes/quickstart.yaml)",
              file=sys.stderr)  # fmt: skip
        return 2
    saved_argv = sys.argv
    # LightningCLI reads sys.argv, and DDP's launcher starts the other ranks with this same command line
    sys.argv = [saved_argv[0] if saved_argv else "sasi_zoo", *args]
    try:
        SasiCLI()
    except CLIError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    except Interrupted as stop:
        resume = shlex.join(
            ["python", "-m", "sasi_zoo", *_without_option(argv, "--ckpt_path"), "--ckpt_path", "last"]
        )
        print(f"interrupted by {stop}; resume with: {resume}", file=sys.stderr)
        return 128 + (2 if stop.signal_name == "SIGINT" else 15)
    except (BabelDataError, DataSettingsMismatch, NonFiniteLossError, FileNotFoundError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 1
    finally:
        sys.argv = saved_argv
    return 0


def is_file_prediction(argv: list[str]) -> bool:
    """``predict --checkpoint SRC ...`` without a recipe: ``sasi_zoo.cli.predict``, not LightningCLI."""
    rest = argv[1:]
    has_recipe = "--config" in rest or any(a.startswith("--config=") for a in rest)
    has_recipe = has_recipe or bool(rest) and rest[0].endswith((".yaml", ".yml", ".json"))
    return argv[:1] == ["predict"] and not has_recipe and any(a.split("=")[0] == "--checkpoint" for a in rest)


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help", "help"):
        print(_usage())
        return 0 if argv else 2
    command, rest = argv[0], argv[1:]
    if command in TRAINER_COMMANDS and not is_file_prediction(argv):
        return run_trainer_command(argv)
    if command not in available_commands():
        print(f"unknown command {command!r}\n{_usage()}", file=sys.stderr)
        return 2
    module = importlib.import_module(f"sasi_zoo.cli.{command}")
    return int(module.main(rest) or 0)


if __name__ == "__main__":
    sys.exit(main())
