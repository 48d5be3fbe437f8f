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
import sys
import warnings

TRAINER_COMMANDS = ("fit", "validate", "test", "predict")
_NOT_COMMANDS = {"lightning_cli"}
_QUIET = (
    r".*does not have many workers.*",
    r".*Checkpoint directory .* exists and is not empty.*",
    r".*Total length of .* across ranks is zero.*",
    r".*The number of training batches .* is smaller than the logging interval.*",
    r".*isinstance\(treespec, LeafSpec\).*",
)


def _drop_tips(record: logging.LogRecord) -> bool:
    return not str(record.msg).startswith("💡 Tip")


def available_commands() -> list[str]:
    import sasi_zoo.cli

    extra = [m.name for m in pkgutil.iter_modules(sasi_zoo.cli.__path__) if not m.name.startswith("_")]
    return [*TRAINER_COMMANDS, *sorted(set(extra) - _NOT_COMMANDS)]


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


def run_trainer_command(argv: list[str]) -> int:
    os.environ.setdefault("JSONARGPARSE_DEPRECATION_WARNINGS", "off")
    for pattern in _QUIET:
        warnings.filterwarnings("ignore", message=pattern)
    for name in ("lightning.pytorch.utilities.rank_zero", "lightning.fabric.utilities.rank_zero"):
        logging.getLogger(name).addFilter(_drop_tips)
    from sasi_zoo.cli.lightning_cli import SasiCLI

    saved_argv = sys.argv
    sys.argv = [saved_argv[0] if saved_argv else "sasi_zoo"]  # so LightningCLI reads only ``args``
    try:
        SasiCLI(args=recipe_as_config(argv))
    finally:
        sys.argv = saved_argv
    return 0


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help", "help"):
        print(_usage())
        return 0 if argv else 2
    command, rest = argv[0], argv[1:]
    if command in TRAINER_COMMANDS:
        return run_trainer_command(argv)
    if command not in available_commands():
        print(f"unknown command {command!r}\n{_usage()}", file=sys.stderr)
        return 2
    module = importlib.import_module(f"sasi_zoo.cli.{command}")
    return int(module.main(rest) or 0)


if __name__ == "__main__":
    sys.exit(main())
