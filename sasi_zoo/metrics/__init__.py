"""Metrics shared by the tasks: ``recognition`` (top-1, top-5, class-balanced) and ``segmentation``."""

from sasi_zoo.metrics.recognition import ClassBalancedAccuracy, recognition_metrics

__all__ = ["ClassBalancedAccuracy", "recognition_metrics"]
