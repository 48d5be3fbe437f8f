"""``SASITask``: ``RecognitionTask`` for SASI networks, with the sub-action source of the recipe.

Everything but the step is the recognition task's (metrics, per-OR test logging, ``test_results.json``,
optimiser and schedule). The step asks the sub-action source for the sub-action sequence of the batch
and calls ``net.forward_train(x, y, sub_labels, sub_mask)``:

* ``sub_action_source="segmenter"`` (the paper): the FACT checkpoint ``segmenter_checkpoint``, loaded and
  frozen (``subaction_sources.SegmenterSource``); it travels inside SASI checkpoints.
* ``sub_action_source="ground_truth"``: the data's sub-actions, with action-level errors for a simulated
  ``segmentation_accuracy`` (Table III), seeded by ``error_seed``.

``text_lr_ratio`` scales the learning rate of the text encoder (1 = the paper's "same set of
hyperparameters" for every part).
"""

from __future__ import annotations

from typing import Any, Literal

from torch import Tensor, nn

from sasi_zoo.models.registry import create_model
from sasi_zoo.tasks.recognition import RecognitionTask, format_results, lr_ratio_groups, write_test_results
from sasi_zoo.tasks.subaction_sources import GroundTruthSource, SegmenterSource

DEFAULT_SEGMENTER = "runs/segmenter/fact"


class SASITask(RecognitionTask):
    """Args (besides ``RecognitionTask``'s):
    sub_action_source: ``"segmenter"`` or ``"ground_truth"``.
    segmenter_checkpoint: FACT checkpoint file, or a run folder whose newest best checkpoint is used
        (default ``runs/segmenter/fact``, where ``recipes/segmenter/fact.yaml`` trains).
    segmenter_num_frames: frame count the segmenter was trained on; the input is resampled to it (None: read
        from the segmenter run's config.yaml; no resampling when absent or equal).
    segmentation_accuracy: simulated accuracy of the ground-truth source, in [0, 1] (1 = no errors).
    error_seed: seed of the injected errors.
    text_lr_ratio: learning-rate multiplier of the text encoder's parameters.
    """

    def __init__(
        self,
        model: str = "sasi_ctrgcn",
        model_args: dict[str, Any] | None = None,
        sub_action_source: Literal["segmenter", "ground_truth"] = "segmenter",
        segmenter_checkpoint: str | None = DEFAULT_SEGMENTER,
        segmenter_num_frames: int | None = None,
        segmentation_accuracy: float = 1.0,
        error_seed: int = 0,
        text_lr_ratio: float = 1.0,
        **kwargs: Any,
    ) -> None:
        super().__init__(model=model, model_args=model_args, **kwargs)
        hp = self.hparams
        if sub_action_source == "segmenter":
            self.sub_actions: nn.Module = SegmenterSource(
                segmenter_checkpoint, hp.num_sub_actions, segmenter_num_frames
            )
        elif sub_action_source == "ground_truth":
            if hp.train_min_ratio < 1.0:
                raise ValueError(
                    "train_min_ratio < 1 cuts x but not the batch's sub_labels, so the ground-truth source "
                    "would hand SASI the sub-actions of the cut-off frames; keep train_min_ratio at 1"
                )
            self.sub_actions = GroundTruthSource(hp.num_sub_actions, segmentation_accuracy, error_seed)
        else:
            raise ValueError(
                f"sub_action_source must be 'segmenter' or 'ground_truth', got {sub_action_source!r}"
            )

    def build_net(self) -> nn.Module:
        hp = self.hparams
        args = dict(hp.model_args or {})
        if hp.label_maps is None:
            raise ValueError("SASITask needs label_maps: run it through the CLI (linked from the DataModule)")
        if len(hp.label_maps["sub_actions"]) != hp.num_sub_actions:
            raise ValueError(
                f"label_maps has {len(hp.label_maps['sub_actions'])} sub-action texts, "
                f"num_sub_actions={hp.num_sub_actions}"
            )
        return create_model(
            hp.model, num_classes=hp.num_classes, in_channels=hp.in_channels, label_maps=hp.label_maps, **args
        )

    def sub_action_inputs(self, batch: dict[str, Tensor]) -> dict[str, Tensor]:
        """``{sub_labels, sub_mask, frame_labels}`` of the batch from the configured source."""
        return self.sub_actions(batch)

    def shared_step(self, batch: dict[str, Tensor]) -> tuple[Tensor, dict[str, Tensor]]:
        sub = self.sub_action_inputs(batch)
        return self.net.forward_train(
            batch["x"], batch["y"], sub["sub_labels"], sub["sub_mask"], self.hparams.label_smoothing
        )

    def forward(self, x: Tensor, sub_labels: Tensor, sub_mask: Tensor) -> Tensor:
        return self.net(x, sub_labels, sub_mask)

    def predict_step(
        self, batch: dict[str, Tensor], batch_idx: int, dataloader_idx: int = 0
    ) -> dict[str, Tensor]:
        sub = self.sub_action_inputs(batch)
        logits = self.net(batch["x"], sub["sub_labels"], sub["sub_mask"])
        return {"sid": batch["sid"], "ratio": batch["ratio"], "logits": logits, "pred": logits.argmax(dim=1)}

    def sub_action_provenance(self) -> dict[str, Any]:
        """Where the sub-actions of a result came from: the segmenter checkpoint, or the ground truth with
        its simulated accuracy (an oracle run, Table III)."""
        if isinstance(self.sub_actions, SegmenterSource):
            return {"kind": "segmenter", "checkpoint": self.sub_actions.checkpoint}
        return {
            "kind": "ground_truth",
            "oracle": True,
            "segmentation_accuracy": self.sub_actions.accuracy,
            "error_seed": self.sub_actions.seed,
        }

    def _write_results(self, results: dict[str, dict[str, float]]) -> None:
        source = self.sub_action_provenance()
        summary = format_results(results)
        if source["kind"] == "ground_truth":
            summary = (
                "ORACLE RUN: sub-actions from the ground truth at simulated segmentation accuracy "
                f"{source['segmentation_accuracy']}, not from a segmenter\n{summary}"
            )
        write_test_results(
            self, results, summary, num_classes=self.hparams.num_classes, sub_action_source=source
        )

    def param_groups(self) -> list[dict[str, Any]]:
        if self.hparams.text_lr_ratio == 1.0:
            return super().param_groups()
        return lr_ratio_groups(self, self.net.labels, self.hparams.text_lr_ratio)
