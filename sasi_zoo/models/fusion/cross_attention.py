"""SASI's cross-modal fusion (paper, Cross-Modal Fusion, eqs. for Q, K, V and X_fused):

    Q = X W_Q,   K = MLP_1(T_sub) W_K,   V = MLP_1(T_sub) W_V,
    X_fused = Norm(X + softmax(Q K^T / sqrt(d_k)) V).

Shapes as implemented (the paper leaves them open; docs/sasi.md):

* queries ``X``: the backbone map ``X^(N)`` ``(N, M, D, T', V')`` averaged over joints and persons,
  ``(N, T', D)``: one query per output time step, so the attention relates moments of the motion to
  sub-actions (what Fig. 4 shows on the timeline);
* keys/values: one per sub-action slot, ``MLP_1(T_sub)`` ``(N, L, D)``; padded slots (``sub_mask``
  False) are masked out of the softmax and receive exactly zero attention;
* ``W_Q, W_K: D -> d_k`` and ``W_V: D -> D`` without bias, ``d_k = D`` by default; ``Norm`` is a
  LayerNorm over ``D``; one head by default (the equation); ``num_heads > 1`` splits ``d_k`` and ``D``
  into heads and concatenates them (no output projection: the paper has none).
* ``residual=False`` is Table IV's "cross-attention w/o residual": ``Norm(softmax(...) V)``.

The output has the query's length ``T'``: the attention "stretches" the ``L`` sub-action embeddings to
the sequence length of ``X^(N)``. ``forward`` returns the attention weights ``(N, heads, T', L)`` for the
attention maps of Fig. 4 (``python -m sasi_zoo attention``).

Token-level keys/values (SASI ``text_features="tokens"``, the paper's literal reading): ``MLP_1`` is
``TokenMLP`` and turns each slot's token features into ``T'`` positions, ``(N, L, T', D)``, so every
time step ``t`` has its own key and value per sub-action: ``softmax_l(Q_t K_{l,t}^T / sqrt(d_k)) V_{l,t}``.
The attention is still over the ``L`` slots (``"none"`` slots masked), with the same ``(N, heads, T', L)``
weights; padding tokens are zero before the stretch, so they cannot change anything.
"""

from __future__ import annotations

import math

import torch
from torch import Tensor, nn

from sasi_zoo.models.fusion.mlp import SubActionMLP, TokenMLP


class CrossAttentionFusion(nn.Module):
    def __init__(
        self,
        x_dim: int,
        text_dim: int,
        key_dim: int | None = None,
        num_heads: int = 1,
        mlp_hidden: int | None = None,
        dropout: float = 0.1,
        residual: bool = True,
        mlp: TokenMLP | None = None,
    ) -> None:
        super().__init__()
        key_dim = key_dim or x_dim
        if key_dim % num_heads or x_dim % num_heads:
            raise ValueError(
                f"key_dim={key_dim} and x_dim={x_dim} must be divisible by num_heads={num_heads}"
            )
        self.num_heads = num_heads
        self.residual = residual
        self.mlp1: nn.Module = mlp or SubActionMLP(text_dim, x_dim, mlp_hidden, dropout)
        self.w_q = nn.Linear(x_dim, key_dim, bias=False)
        self.w_k = nn.Linear(x_dim, key_dim, bias=False)
        self.w_v = nn.Linear(x_dim, x_dim, bias=False)
        self.norm = nn.LayerNorm(x_dim)

    def forward(
        self, x: Tensor, t_sub: Tensor, sub_mask: Tensor, token_mask: Tensor | None = None
    ) -> tuple[Tensor, Tensor]:
        """``x (N, T', D)``, ``t_sub (N, L, D_text)`` (tokens: ``(N, L, S, D_text)`` with ``token_mask
        (N, L, S)``), ``sub_mask (N, L)`` (each row with a True) -> ``(X_fused (N, T', D), attention
        (N, heads, T', L))``."""
        n, t, _ = x.shape
        h = self.num_heads
        q = self.w_q(x).view(n, t, h, -1).transpose(1, 2)
        if token_mask is None:
            text = self.mlp1(t_sub, sub_mask)
            k = self.w_k(text).view(n, text.shape[1], h, -1).transpose(1, 2)
            v = self.w_v(text).view(n, text.shape[1], h, -1).transpose(1, 2)
            scores = q @ k.transpose(-1, -2) / math.sqrt(q.shape[-1])
        else:
            text = time_aligned(self.mlp1(t_sub, sub_mask, token_mask), t)  # (N, L, T', D)
            k = self.w_k(text).view(n, -1, t, h, q.shape[-1]).permute(0, 3, 2, 1, 4)  # (N, h, T', L, d)
            v = self.w_v(text).view(n, -1, t, h, x.shape[-1] // h).permute(0, 3, 2, 1, 4)
            scores = torch.einsum("nhtd,nhtld->nhtl", q, k) / math.sqrt(q.shape[-1])
        scores = scores.masked_fill(~sub_mask[:, None, None, :], float("-inf"))
        attn = scores.softmax(dim=-1)
        if token_mask is None:
            out = (attn @ v).transpose(1, 2).reshape(n, t, -1)
        else:
            out = torch.einsum("nhtl,nhtld->nthd", attn, v).reshape(n, t, -1)
        return self.norm(x + out if self.residual else out), attn


def time_aligned(text: Tensor, seq_len: int) -> Tensor:
    """Check that stretched token features ``(N, L, T', D)`` have the queries' length ``T'``."""
    if text.shape[2] != seq_len:
        raise ValueError(
            f"the token-level fusion was built for T'={text.shape[2]} backbone time steps but X^(N) has "
            f"{seq_len}: build SASI with num_frames equal to the data's num_frames"
        )
    return text
