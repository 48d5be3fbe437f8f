"""The contract every skeleton backbone of the zoo follows.

Input ``x`` is ``(N, C, T, V, M)``: batch, channels (3 for xyz, 4 with the timestamp), frames, joints,
persons. A backbone is a plain ``nn.Module`` built from JSON-able arguments and exposes:

* ``forward_features(x) -> (N, M, D, T', V')``: the last feature map before pooling (``X^(N)`` in the
  SASI paper), persons kept apart; ``feature_dim`` is ``D``. SASI fuses text into this map.
* ``forward_head(features) -> (N, num_classes)``: the model's own pooling, dropout and classifier.
* ``forward(x)``: ``forward_head(forward_features(x))``, the logits used at inference.
* ``forward_train(x, y, label_smoothing) -> (logits, losses)``: every loss term of the model's own
  recipe, already weighted, summed by the training task. The default is the cross entropy of the
  logits; models with extra terms (InfoGCN++, ProtoGCN, DeGCN's streams) override it.
* ``example_inputs(batch_size, num_frames) -> tuple``: valid positional arguments for ``forward``
  (used by tests, ``bench`` and export). Subclasses set ``in_channels``, ``num_joints``, ``num_persons``
  and, when the architecture fixes the frame count, ``fixed_num_frames``.
"""

from __future__ import annotations

from functools import partial

import torch
import torch.nn.functional as F
from torch import Tensor, nn


class SkeletonBackbone(nn.Module):
    """Base class: subclasses set ``self.num_classes``, ``self.feature_dim``, ``self.fc`` and
    ``self.drop_out`` (or override ``forward_head``) and implement ``forward_features``."""

    num_classes: int
    feature_dim: int
    in_channels: int = 3
    num_joints: int = 25
    num_persons: int = 1
    fixed_num_frames: int | None = None

    def example_inputs(self, batch_size: int = 2, num_frames: int | None = None) -> tuple[Tensor, ...]:
        t = self.fixed_num_frames or num_frames or 16
        return (torch.randn(batch_size, self.in_channels, t, self.num_joints, self.num_persons),)

    def forward_features(self, x: Tensor) -> Tensor:
        raise NotImplementedError

    def pool_features(self, features: Tensor) -> Tensor:
        """Mean over joints and frames, then over persons: ``(N, M, D, T', V') -> (N, D)``."""
        return features.mean(dim=(3, 4)).mean(dim=1)

    def forward_head(self, features: Tensor) -> Tensor:
        return self.fc(self.drop_out(self.pool_features(features)))

    def forward(self, x: Tensor) -> Tensor:
        return self.forward_head(self.forward_features(x))

    def forward_train(
        self, x: Tensor, y: Tensor, label_smoothing: float = 0.0
    ) -> tuple[Tensor, dict[str, Tensor]]:
        logits = self(x)
        return logits, {"ce": F.cross_entropy(logits, y, label_smoothing=label_smoothing)}


def register_fixed_graph(module: nn.Module, name: str, graph: Tensor) -> None:
    """Hold a fixed (non-learnable) graph as a persistent buffer that loading checks.

    The buffer travels in every state dict, and ``load_state_dict`` refuses one whose graph differs from
    the one this code builds: weights trained on another graph would otherwise give wrong logits without
    any error (our first Skeleton-MixFormer used CTR-GCN's graph instead of its own, issue 9).
    """
    module.register_buffer(name, graph.detach().clone())
    module.register_load_state_dict_pre_hook(partial(_check_fixed_graph, name=name))


def _check_fixed_graph(
    module: nn.Module, state_dict: dict[str, Tensor], prefix: str, *_: object, name: str
) -> None:
    key = prefix + name
    if key not in state_dict:
        return  # load_state_dict reports the missing key itself
    built, given = getattr(module, name), state_dict[key]
    if given.shape != built.shape or not torch.allclose(given.float().cpu(), built.float().cpu(), atol=1e-6):
        raise ValueError(
            f"state dict entry {key!r} holds another fixed graph than the one this code builds (shape "
            f"{tuple(given.shape)} vs {tuple(built.shape)}): the weights were trained on a different graph; "
            "build the model with the graph they were trained with, or retrain them"
        )


def check_input(x: Tensor, in_channels: int, num_joints: int) -> None:
    """Raise a readable error when ``x`` is not ``(N, in_channels, T, num_joints, M)``."""
    if x.dim() != 5 or x.shape[1] != in_channels or x.shape[3] != num_joints:
        raise ValueError(
            f"expected skeletons of shape (N, C={in_channels}, T, V={num_joints}, M), got {tuple(x.shape)}"
        )


def count_parameters(module: nn.Module, trainable_only: bool = True) -> int:
    return sum(p.numel() for p in module.parameters() if p.requires_grad or not trainable_only)


def bn_init(bn: nn.BatchNorm1d | nn.BatchNorm2d, scale: float) -> None:
    nn.init.constant_(bn.weight, scale)
    nn.init.constant_(bn.bias, 0)


def conv_init(conv: nn.Conv1d | nn.Conv2d) -> None:
    """Kaiming-normal (fan_out) weights, zero bias: the CTR-GCN family's initialisation."""
    nn.init.kaiming_normal_(conv.weight, mode="fan_out")
    if conv.bias is not None:
        nn.init.constant_(conv.bias, 0)


def conv_bn(in_channels: int, out_channels: int, stride: int = 1) -> nn.Sequential:
    """A (temporally strided) 1x1 conv + BN, initialised with ``conv_init`` and BN (1, 0): the CTR-GCN
    family's ``down`` / residual projection."""
    conv = nn.Conv2d(in_channels, out_channels, 1, stride=(stride, 1))
    bn = nn.BatchNorm2d(out_channels)
    conv_init(conv)
    bn_init(bn, 1)
    return nn.Sequential(conv, bn)


def residual_branch(
    in_channels: int, out_channels: int, stride: int, enabled: bool = True
) -> nn.Module | None:
    """A block's residual: none when disabled, identity when the shape is kept, else ``conv_bn``."""
    if not enabled:
        return None
    if in_channels == out_channels and stride == 1:
        return nn.Identity()
    return conv_bn(in_channels, out_channels, stride)
