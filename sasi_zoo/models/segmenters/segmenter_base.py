"""What FACT and the ``framewise`` baseline share: the skeleton front end, the observed-prefix
handling, FACT's input augmentations, and the output API that SASI builds on
(:meth:`FrameSegmenter.predict_sub_actions`).

Sequences are processed one at a time, cropped to their observed prefix ``x[i, :, :valid_len[i]]``, as
FACT trains one video at a time: frames after ``valid_len`` (padding, or the unobserved part at an
observation ratio) cannot influence any output.
"""

from __future__ import annotations

import torch
from torch import Tensor, nn

from sasi_zoo.core.batch import IGNORE_INDEX, NONE_INDEX
from sasi_zoo.models.backbones.base import check_input
from sasi_zoo.models.segmenters.skeleton_encoder import SkeletonFrameEncoder


def temporal_mask(f: Tensor, max_len: int, max_ratio: float, num_masks: int) -> Tensor:
    """FACT's temporal masking (``TM``): up to ``num_masks`` spans of length ``randrange(0, max_len)``
    capped at ``int(max_ratio * T)``, at random starts, are zeroed. As in the official code, a drawn
    length of 0 ends the masking early."""
    t = f.size(0)
    keep = torch.ones(t, 1, dtype=f.dtype, device=f.device)
    for _ in range(num_masks):
        length = min(int(torch.randint(0, max(max_len, 1), ()).item()), int(max_ratio * t))
        if length <= 0:
            break
        start = int(torch.randint(0, t - length + 1, ()).item())
        keep[start : start + length] = 0
    return f * keep


class FrameSegmenter(nn.Module):
    """Base of the zoo's segmenters. Subclasses define ``_run(f) -> out`` on one cropped sequence of
    frame features ``(T_i, feat_dim)``, ``_probs(out) -> (T_i, C)`` and ``forward_train``."""

    def __init__(
        self,
        num_sub_actions: int,
        max_sub_actions: int,
        in_channels: int,
        num_joints: int,
        num_persons: int,
        feat_dim: int,
        enc_hidden: int,
        dropout: float,
        channel_mask: float,
        tm_len: int,
        tm_ratio: float,
        tm_num: int,
    ) -> None:
        super().__init__()
        if num_sub_actions < 2:
            raise ValueError(
                f"num_sub_actions counts 'none' plus at least one sub-action, got {num_sub_actions}"
            )
        if max_sub_actions < 1:
            raise ValueError(
                f"max_sub_actions must be >= 1 (the padded sub-action length), got {max_sub_actions}"
            )
        self.num_sub_actions = num_sub_actions
        self.max_sub_actions = max_sub_actions
        self.in_channels, self.num_joints, self.num_persons = in_channels, num_joints, num_persons
        self.encoder = SkeletonFrameEncoder(
            in_channels, num_joints, num_persons, enc_hidden, feat_dim, dropout
        )
        self.channel_mask = nn.Dropout1d(channel_mask)
        self.tm = (tm_len, tm_ratio, tm_num)

    def example_inputs(self, batch_size: int = 2, num_frames: int | None = None) -> tuple[Tensor, Tensor]:
        """``(x, valid_len)``: random skeletons, the second sample observed for 3/4 of its frames."""
        t = num_frames or 16
        valid_len = torch.tensor([t if i % 2 == 0 else max(1, (3 * t) // 4) for i in range(batch_size)])
        x = torch.randn(batch_size, self.in_channels, t, self.num_joints, self.num_persons)
        x = x * (torch.arange(t) < valid_len[:, None]).float()[:, None, :, None, None]
        return x, valid_len

    def _sequences(self, x: Tensor, valid_len: Tensor) -> list[Tensor]:
        """Frame features of each observed prefix, augmented (channel + temporal masking) in training."""
        check_input(x, self.in_channels, self.num_joints)
        n, _, t, _, _ = x.shape
        if valid_len.shape != (n,) or int(valid_len.min()) < 1 or int(valid_len.max()) > t:
            raise ValueError(
                f"valid_len must be ({n},) with values in [1, {t}] (observed frames per sample), "
                f"got {valid_len.tolist()}"
            )
        seqs = self.encoder(x, valid_len)
        if self.training:
            seqs = [temporal_mask(self.channel_mask(f.t().unsqueeze(0))[0].t(), *self.tm) for f in seqs]
        return seqs

    @staticmethod
    def _labels(frame_labels: Tensor, valid_len: Tensor) -> list[Tensor]:
        out = []
        for i, length in enumerate(valid_len.tolist()):
            labels = frame_labels[i, :length]
            if bool((labels < 0).any()):
                raise ValueError(
                    f"sample {i}: frame_labels hold IGNORE_INDEX inside the observed prefix "
                    f"(valid_len={length}); the batch format allows it only on unobserved frames"
                )
            out.append(labels)
        return out

    @staticmethod
    def _pad(probs: list[Tensor], num_frames: int) -> Tensor:
        out = probs[0].new_zeros(len(probs), num_frames, probs[0].size(-1))
        for i, p in enumerate(probs):
            out[i, : p.size(0)] = p
        return out

    def _run(self, f: Tensor):
        raise NotImplementedError

    def _probs(self, out) -> Tensor:
        raise NotImplementedError

    def forward(self, x: Tensor, valid_len: Tensor) -> Tensor:
        """Per-frame class probabilities ``(N, T, C)``; zero on frames after ``valid_len``."""
        return self._pad([self._probs(self._run(f)) for f in self._sequences(x, valid_len)], x.size(2))

    @torch.no_grad()
    def predict_sub_actions(self, x: Tensor, valid_len: Tensor) -> dict[str, Tensor]:
        """The output API for SASI; always runs in eval mode (no masking augmentation, no dropout).

        Returns ``frame_labels`` ``(N, T)`` int64 (the argmax per observed frame, ``IGNORE_INDEX`` after
        ``valid_len``), ``sub_labels`` ``(N, max_sub_actions)`` int64, the ordered sub-action sequence
        without boundaries (run-length encoding of the frame labels with ``"none"`` runs removed, the first
        ``max_sub_actions`` kept), padded with ``NONE_INDEX``, and ``sub_mask`` ``(N, max_sub_actions)``
        bool, True on real slots.
        """
        was_training = self.training
        self.eval()
        try:
            probs = self(x, valid_len)
        finally:
            self.train(was_training)
        n, t, _ = probs.shape
        observed = torch.arange(t, device=probs.device) < valid_len.to(probs.device)[:, None]
        frame_labels = probs.argmax(-1).masked_fill(~observed, IGNORE_INDEX)
        sub_labels = torch.full((n, self.max_sub_actions), NONE_INDEX, dtype=torch.long, device=probs.device)
        for i, length in enumerate(valid_len.tolist()):
            seq = torch.unique_consecutive(frame_labels[i, :length])
            seq = seq[seq != NONE_INDEX][: self.max_sub_actions]
            sub_labels[i, : seq.numel()] = seq
        sub_mask = torch.arange(self.max_sub_actions, device=probs.device) < (sub_labels != NONE_INDEX).sum(
            1, True
        )
        return {"sub_labels": sub_labels, "sub_mask": sub_mask, "frame_labels": frame_labels}
