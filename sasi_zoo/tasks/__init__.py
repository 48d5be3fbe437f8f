"""LightningModules of the zoo: thin training wrappers around registered networks."""

from sasi_zoo.tasks.recognition import RecognitionTask

__all__ = ["RecognitionTask"]
