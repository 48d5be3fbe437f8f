"""How the inference commands (predict, stream, export) report a user's mistake: one line instead of a
traceback, for bad input files, bad or damaged model sources, and exports that are not supported."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable

from sasi_zoo.data.problems import BabelDataError
from sasi_zoo.hub.errors import ArtifactError
from sasi_zoo.inference.preprocess import InputError

USER_ERRORS = (FileNotFoundError, BabelDataError, InputError, ArtifactError, NotImplementedError)


def run_command(
    parse_args: Callable[[list[str]], argparse.Namespace],
    run: Callable[[argparse.Namespace], int],
    argv: list[str] | None = None,
) -> int:
    """``run(parse_args(argv))``; a ``USER_ERRORS`` error is printed as one line and exits with 2."""
    args = parse_args(list(sys.argv[1:] if argv is None else argv))
    try:
        return run(args)
    except USER_ERRORS as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
