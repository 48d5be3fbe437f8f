"""The errors the inference commands (predict, stream, export) report in one line instead of a traceback:
bad input files, bad or damaged model sources, and exports that are not supported."""

from __future__ import annotations

from sasi_zoo.data.problems import BabelDataError
from sasi_zoo.hub.errors import ArtifactError
from sasi_zoo.inference.preprocess import InputError

USER_ERRORS = (FileNotFoundError, BabelDataError, InputError, ArtifactError, NotImplementedError)
