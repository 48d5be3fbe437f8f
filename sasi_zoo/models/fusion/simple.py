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

With token-level text (SASI ``text_features="tokens"``) ``MLP_1`` is ``TokenMLP``: it stretches each slot
to the ``T'`` time steps, so ``t`` is the masked mean over the slots per time step, ``(N, T', D)``,
aligned with ``X`` instead of broadcast.
"""

from __future__ import annotations

from typing import Any

import torch
from torch import Tensor, nn

from sasi_zoo.models.fusion.cross_attention import CrossAttentionFusion, time_aligned
from sasi_zoo.models.fusion.mlp import SubActionMLP, TokenMLP, masked_mean

FUSIONS = ("add", "mul", "mul_res", "concat", "xattn", "xattn_res")
TEXT_FEATURES = ("pooled", "tokens")


class ElementwiseFusion(nn.Module):
    def __init__(
        self,
        mode: str,
        x_dim: int,
        text_dim: int,
        mlp_hidden: int | None = None,
        dropout: float = 0.1,
        mlp: TokenMLP | None = None,
    ) -> None:
        super().__init__()
        if mode not in ("add", "mul", "mul_res", "concat"):
            raise ValueError(f"unknown element-wise fusion {mode!r}")
        self.mode = mode
        self.mlp1: nn.Module = mlp or SubActionMLP(text_dim, x_dim, mlp_hidden, dropout)
        self.proj = nn.Linear(2 * x_dim, x_dim) if mode == "concat" else None
        self.norm = nn.LayerNorm(x_dim)

    def forward(
        self, x: Tensor, t_sub: Tensor, sub_mask: Tensor, token_mask: Tensor | None = None
    ) -> tuple[Tensor, None]:
        if token_mask is None:
            t = masked_mean(self.mlp1(t_sub, sub_mask), sub_mask).unsqueeze(1).expand_as(x)
        else:
            text = time_aligned(self.mlp1(t_sub, sub_mask, token_mask), x.shape[1])  # (N, L, T', D)
            t = masked_mean(text.flatten(2), sub_mask).view_as(x)
        if self.mode == "add":
            out = x + t
        elif self.mode == "mul":
            out = x * t
        elif self.mode == "mul_res":
            out = x + x * t
        else:
            out = self.proj(torch.cat([x, t], dim=-1))
        return self.norm(out), None


def build_fusion(
    name: str,
    x_dim: int,
    text_dim: int,
    text_features: str = "pooled",
    context_length: int = 77,
    seq_len: int | None = None,
    **kwargs: Any,
) -> nn.Module:
    """One of ``FUSIONS``; ``kwargs``: ``mlp_hidden``, ``dropout`` (all), ``key_dim``, ``num_heads``
    (cross-attention). ``text_features="tokens"`` takes token features of ``context_length`` positions,
    stretched to ``seq_len`` backbone time steps."""
    if text_features not in TEXT_FEATURES:
        raise ValueError(f"text_features must be one of {TEXT_FEATURES}, got {text_features!r}")
    mlp = None
    if text_features == "tokens":
        if not seq_len:
            raise ValueError("token-level text features need seq_len, the backbone's output time steps T'")
        mlp = TokenMLP(
            text_dim, x_dim, context_length, seq_len, kwargs.get("mlp_hidden"), kwargs.get("dropout", 0.1)
        )
    if name in ("xattn", "xattn_res"):
        return CrossAttentionFusion(x_dim, text_dim, residual=name == "xattn_res", mlp=mlp, **kwargs)
    if name in FUSIONS:
        kwargs = {k: v for k, v in kwargs.items() if k in ("mlp_hidden", "dropout")}
        return ElementwiseFusion(name, x_dim, text_dim, mlp=mlp, **kwargs)
    raise ValueError(f"unknown fusion {name!r}; choose one of {FUSIONS}")
