"""Metrics shared by the tasks: ``recognition`` (top-1, top-5, class-balanced) and ``segmentation``."""

from sasi_zoo.metrics.recognition import ClassBalancedAccuracy, recognition_metrics
from sasi_zoo.metrics.segmentation import (
    SegmentationMetrics,
    action_accuracy,
    edit_score,
    f1_from_counts,
    frame_accuracy,
    segment_f1,
)

__all__ = [
    "ClassBalancedAccuracy",
    "SegmentationMetrics",
    "action_accuracy",
    "edit_score",
    "f1_from_counts",
    "frame_accuracy",
    "recognition_metrics",
    "segment_f1",
]
