"""Inference on one's own recordings: preprocessing from an artifact's ``preprocessing``, ``Recognizer``
(offline, at chosen observation ratios), ``EarlyRecognizer`` (streaming) and export (``export.py``)."""

from sasi_zoo.inference.early import EarlyRecognizer, benchmark_stream
from sasi_zoo.inference.recognizer import Recognizer

__all__ = ["EarlyRecognizer", "Recognizer", "benchmark_stream"]
