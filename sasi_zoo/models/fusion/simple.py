"""The fusion alternatives of the paper's Table IV, and ``build_fusion`` for all of them.

Without sub-action boundaries (the paper uses "the sub-action label outputs without action
boundaries") a sub-action cannot be aligned to a time step, so the element-wise fusions combine every
time step of ``X`` ``(N, T', D)`` with one text vector per sample: the masked mean over the slots of
``MLP_1(T_sub)`` (the same ``MLP_1`` as the cross-attention), broadcast over ``T'``. All end in the same
LayerNorm as the cross-attention so that only the fusion operator differs:

=============  ==========================================  ======================================
name           operation                                   Table IV row
=============  ==========================================  ======================================
``add``        ``Norm(X + t)``                             element-wise addition
``mul``        ``Norm(X * t)``                             element-wise multiplication w/o residual
``mul_res``    ``Norm(X + X * t)``                         element-wise multiplication w/ residual
``concat``     ``Norm(Linear_{2D->D}([X, t]))``            concatenation
``xattn``      ``Norm(softmax(QK^T/sqrt(d_k)) V)``         cross-attention w/o residual
``xattn_res``  ``Norm(X + softmax(QK^T/sqrt(d_k)) V)``     cross-attention w/ residual (SASI)
=============  ==========================================  ======================================
"""

from __future__ import annotations

from typing import Any

import torch
from torch import Tensor, nn

from sasi_zoo.models.fusion.cross_attention import CrossAttentionFusion
from sasi_zoo.models.fusion.mlp import SubActionMLP, masked_mean

FUSIONS = ("add", "mul", "mul_res", "concat", "xattn", "xattn_res")


class ElementwiseFusion(nn.Module):
    def __init__(
        self, mode: str, x_dim: int, text_dim: int, mlp_hidden: int | None = None, dropout: float = 0.1
    ) -> None:
        super().__init__()
        if mode not in ("add", "mul", "mul_res", "concat"):
            raise ValueError(f"unknown element-wise fusion {mode!r}")
        self.mode = mode
        self.mlp1 = SubActionMLP(text_dim, x_dim, mlp_hidden, dropout)
        self.proj = nn.Linear(2 * x_dim, x_dim) if mode == "concat" else None
        self.norm = nn.LayerNorm(x_dim)

    def forward(self, x: Tensor, t_sub: Tensor, sub_mask: Tensor) -> tuple[Tensor, None]:
        t = masked_mean(self.mlp1(t_sub, sub_mask), sub_mask).unsqueeze(1).expand_as(x)
        if self.mode == "add":
            out = x + t
        elif self.mode == "mul":
            out = x * t
        elif self.mode == "mul_res":
            out = x + x * t
        else:
            out = self.proj(torch.cat([x, t], dim=-1))
        return self.norm(out), None


def build_fusion(name: str, x_dim: int, text_dim: int, **kwargs: Any) -> nn.Module:
    """One of ``FUSIONS``; ``kwargs``: ``mlp_hidden``, ``dropout`` (all), ``key_dim``, ``num_heads``
    (cross-attention)."""
    if name in ("xattn", "xattn_res"):
        return CrossAttentionFusion(x_dim, text_dim, residual=name == "xattn_res", **kwargs)
    if name in FUSIONS:
        kwargs = {k: v for k, v in kwargs.items() if k in ("mlp_hidden", "dropout")}
        return ElementwiseFusion(name, x_dim, text_dim, **kwargs)
    raise ValueError(f"unknown fusion {name!r}; choose one of {FUSIONS}")
