"""``SASIPipeline``: the deployable SASI, frozen segmenter inside: ``(x, valid_len) -> logits``.

Training keeps the segmenter in the task (``sasi_zoo.tasks.subaction_sources.SegmenterSource``); a published
SASI model is this module, so that one folder maps a skeleton prefix to logits. Both go through
:func:`segment_prefix`, so the pipeline computes exactly what the task evaluated.
"""

from __future__ import annotations

from typing import Any

import torch
from torch import Tensor, nn

from sasi_zoo.core.batch import IGNORE_INDEX


def nearest_frames(src: int, dst: int, device: torch.device | None = None) -> Tensor:
    """Indices into ``src`` frames of ``dst`` output frames by the data layer's nearest-neighbour rule
    (``sasi_zoo.data.samples.nearest_indices``: frame ``j`` is source ``floor((j + 0.5) src / dst)``)."""
    j = torch.arange(dst, device=device)
    return ((2 * j + 1) * src // (2 * dst)).clamp(max=src - 1)


def resampled_length(valid_len: Any, src: int, dst: int) -> Any:
    """How many of the ``dst`` resampled frames show only the first ``valid_len`` of ``src`` frames (at least
    one): the ``j`` with ``(2j + 1) src < 2 valid_len dst``. Works on ints and on tensors."""
    count = (2 * valid_len * dst - src - 1) // (2 * src) + 1
    return count.clamp(1, dst) if isinstance(count, Tensor) else min(max(count, 1), dst)


@torch.no_grad()
def segment_prefix(
    segmenter: nn.Module, x: Tensor, valid_len: Tensor, num_frames: int | None = None
) -> dict[str, Tensor]:
    """The segmenter's ``{sub_labels, sub_mask, frame_labels}`` on the observed prefix of ``x``.

    When the segmenter was trained on another frame count ``num_frames`` than ``x`` has, ``x`` is resampled to
    it by the data's own nearest-frame rule (:func:`nearest_frames`; only resampled frames that show observed
    input count as observed) and the frame labels are mapped back the same way; the order of the
    sub-actions is unchanged.
    """
    t = x.shape[2]
    if not num_frames or num_frames == t:
        out = segmenter.predict_sub_actions(x, valid_len)
        return {**out, "sub_mask": out["sub_mask"].bool()}
    idx = nearest_frames(t, num_frames, x.device)
    out = segmenter.predict_sub_actions(x[:, :, idx], resampled_length(valid_len, t, num_frames))
    back = nearest_frames(num_frames, t, x.device)
    observed = torch.arange(t, device=x.device) < valid_len[:, None]
    frame_labels = out["frame_labels"][:, back].masked_fill(~observed, IGNORE_INDEX)
    return {"sub_labels": out["sub_labels"], "sub_mask": out["sub_mask"].bool(), "frame_labels": frame_labels}


class SASIPipeline(nn.Module):
    """A SASI network (``sasi_zoo.models.sasi.SASI``) fed by its frozen segmenter.

    Args:
        sasi: the trained SASI network.
        segmenter: the frozen segmenter it was trained with (``FrameSegmenter``: FACT or framewise).
        segmenter_frames: the frame count the segmenter was trained on (None: the input's own).
    """

    def __init__(self, sasi: nn.Module, segmenter: nn.Module, segmenter_frames: int | None = None) -> None:
        super().__init__()
        self.sasi = sasi
        self.segmenter = segmenter.eval().requires_grad_(False)
        self.segmenter_frames = segmenter_frames

    def train(self, mode: bool = True) -> SASIPipeline:
        super().train(mode)
        self.segmenter.eval()  # frozen: never in training mode
        return self

    def sub_actions(self, x: Tensor, valid_len: Tensor) -> dict[str, Tensor]:
        """``{sub_labels, sub_mask, frame_labels}`` of the observed prefixes."""
        return segment_prefix(self.segmenter, x, valid_len, self.segmenter_frames)

    def forward_with_details(self, x: Tensor, valid_len: Tensor) -> dict[str, Tensor | None]:
        """Logits, the predicted sub-actions and the fusion's attention (None for other fusions)."""
        sub = self.sub_actions(x, valid_len)
        logits, attention = self.sasi.forward_with_attention(x, sub["sub_labels"], sub["sub_mask"])
        return {"logits": logits, "attention": attention, **sub}

    def forward(self, x: Tensor, valid_len: Tensor) -> Tensor:
        sub = self.sub_actions(x, valid_len)
        return self.sasi(x, sub["sub_labels"], sub["sub_mask"])
