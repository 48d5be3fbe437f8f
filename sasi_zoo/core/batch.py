"""The one batch format of the zoo: what the shared DataModule yields and every task consumes.

A batch is a ``dict`` with these keys (``N`` samples, ``T`` frames, ``L`` sub-action slots):

=================  =======================  ==========================================================
key                shape, dtype             meaning
=================  =======================  ==========================================================
``x``              (N, C, T, V, M) float32  joints (C=3 xyz, or 4 with the timestamp channel); frames
                                            after the observed prefix are zero
``y``              (N,) int64               holistic action index; ``IGNORE_INDEX`` when unlabelled
``sub_labels``     (N, L) int64             observed sub-actions in temporal order, padded with
                                            ``NONE_INDEX`` (the sub-action text ``"none"``)
``sub_mask``       (N, L) bool              True on real (non-padding) sub-action slots
``frame_labels``   (N, T) int64             per-frame sub-action index; ``NONE_INDEX`` on frames no
                                            label covers, ``IGNORE_INDEX`` on frames not observed
``valid_len``      (N,) int64               number of observed frames at the start of ``x``
``sid``            (N,) int64               BABEL sequence id
``ratio``          (N,) float32             observation ratio of the sample (0 < r <= 1)
=================  =======================  ==========================================================

Label maps (index -> text) come with the DataModule as ``datamodule.label_maps``:
``{"actions": [...], "sub_actions": ["none", ...]}``; sub-action index 0 is always ``"none"``.
"""

from __future__ import annotations

from typing import TypedDict

from torch import Tensor

IGNORE_INDEX = -100
NONE_INDEX = 0
NONE_TEXT = "none"

BATCH_KEYS = ("x", "y", "sub_labels", "sub_mask", "frame_labels", "valid_len", "sid", "ratio")


class Batch(TypedDict):
    x: Tensor
    y: Tensor
    sub_labels: Tensor
    sub_mask: Tensor
    frame_labels: Tensor
    valid_len: Tensor
    sid: Tensor
    ratio: Tensor
