"""``GAPTask``: ``RecognitionTask`` for GAP + CTR-GCN, with class descriptions from the label maps.

Everything but the network construction and the step is the recognition task's (metrics, per-OR test
logging, ``test_results.json``, optimiser and schedule). The network gets, per class of
``label_maps["actions"]``, the hand-written body-part description of ``sasi_zoo.models.gap_descriptions``
(or its template fallback; the classes that use it are listed in the log), unless ``model_args`` gives
``class_descriptions`` itself (e.g. texts generated elsewhere by a language model).

* training step: ``net.forward_train`` (CE + alpha * multi-part contrastive loss; the text encoder runs);
* validation / test: ``net(x)`` = ``fc(g)`` and CE only, as GAP's eval loop: the text branch is never run;
* the text encoder's parameters are in the optimiser (GAP fine-tunes its CLIP text tower with the same SGD
  and schedule); ``text_lr_ratio`` scales their learning rate. Upstream's ``te_lr_ratio`` (default 1) is
  overwritten every epoch by its LR schedule and so never takes effect: the default 1 is what GAP trains.
"""

from __future__ import annotations

from typing import Any

import torch.nn.functional as F
from lightning.pytorch.utilities import rank_zero_info
from torch import Tensor, nn

from sasi_zoo.models.gap_descriptions import class_descriptions, coverage
from sasi_zoo.models.registry import create_model
from sasi_zoo.tasks.recognition import RecognitionTask, lr_ratio_groups


class GAPTask(RecognitionTask):
    """Args (besides ``RecognitionTask``'s): ``text_lr_ratio``, the learning-rate multiplier of the text
    encoder's parameters (1 = GAP)."""

    def __init__(
        self,
        model: str = "gap_ctrgcn",
        model_args: dict[str, Any] | None = None,
        text_lr_ratio: float = 1.0,
        **kwargs: Any,
    ) -> None:
        super().__init__(model=model, model_args=model_args, **kwargs)

    def build_net(self) -> nn.Module:
        hp = self.hparams
        args = dict(hp.model_args or {})
        if "class_descriptions" not in args:
            if hp.label_maps is None:
                raise ValueError(
                    "GAPTask needs label_maps (the class texts) or model_args.class_descriptions: run it "
                    "through the CLI, which links data.label_maps"
                )
            actions = list(hp.label_maps["actions"])
            if len(actions) != hp.num_classes:
                raise ValueError(f"label_maps has {len(actions)} action texts, num_classes={hp.num_classes}")
            templated = coverage(actions)
            if templated:
                rank_zero_info(
                    f"GAP: {len(templated)} of {len(actions)} classes have no hand-written description, "
                    f"so they use the template (docs/gap.md): {templated}"
                )
            args["class_descriptions"] = class_descriptions(actions)
        return create_model(hp.model, num_classes=hp.num_classes, in_channels=hp.in_channels, **args)

    def shared_step(self, batch: dict[str, Tensor]) -> tuple[Tensor, dict[str, Tensor]]:
        if self.training:
            return self.net.forward_train(batch["x"], batch["y"], self.hparams.label_smoothing)
        logits = self.net(batch["x"])
        return logits, {"ce": F.cross_entropy(logits, batch["y"])}

    def param_groups(self) -> list[dict[str, Any]]:
        if self.hparams.text_lr_ratio == 1.0:
            return super().param_groups()
        return lr_ratio_groups(self, self.net.text, self.hparams.text_lr_ratio)
