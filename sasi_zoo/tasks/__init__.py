"""LightningModules of the zoo: thin training wrappers around registered networks."""

from sasi_zoo.tasks.gap import GAPTask
from sasi_zoo.tasks.recognition import RecognitionTask
from sasi_zoo.tasks.sasi import SASITask
from sasi_zoo.tasks.segmentation import SegmentationTask, load_segmenter

__all__ = ["GAPTask", "RecognitionTask", "SASITask", "SegmentationTask", "load_segmenter"]
