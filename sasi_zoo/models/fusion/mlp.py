"""``MLP_1`` of SASI: the transformation of the sub-action embeddings before fusion.

Paper (Cross-Modal Fusion): "MLP_1 is a multilayer perceptron with batch normalization, ReLU, and
dropout layers. We use MLP_1 to ... make its shape match the skeleton-based feature"; and (Semantic-Aware
Multi-Task Learning) "for MLP_1 ... we apply multiple ReLU activations with batch normalization".
Implemented as two blocks ``Linear -> BatchNorm1d -> ReLU -> Dropout`` mapping the text width to the
backbone's feature width ``D`` (hidden width ``D``; the paper gives no sizes).

Open choice (documented in docs/sasi.md): ``T_sub`` is one pooled embedding per sub-action slot,
``(N, L, D_text)``, and the MLP acts on the feature axis of each slot; the batch-norm statistics are
taken over the real (unmasked) slots only, so that the amount of ``"none"`` padding, which changes with
the observation ratio, does not shift them. The paper's "stretching the context length to match the
sequence length dimension of X^(N)" is met by the attention: its output has the query's sequence length
``T'`` (see ``cross_attention.py``).

``TokenMLP`` is the paper's literal reading (SASI ``text_features="tokens"``): ``T_sub`` holds the
token-level features of each slot's text ``(N, L, S, D_text)`` (context ``S <= 77``); the same two blocks
act on the feature axis of every real token (batch-norm statistics over the real tokens of the real
slots), padding tokens are set to zero, and a learned ``Linear(77 -> T')`` over the context axis
stretches each slot's 77 positions to the ``T'`` time steps of ``X^(N)``: ``(N, L, T', D)``. Texts shorter
than 77 use the first ``S`` columns of that map, which is exactly the 77-long map on zero padding.
"""

from __future__ import annotations

import torch
from torch import Tensor, nn


class SubActionMLP(nn.Module):
    def __init__(
        self, in_dim: int, out_dim: int, hidden_dim: int | None = None, dropout: float = 0.1
    ) -> None:
        super().__init__()
        hidden_dim = hidden_dim or out_dim
        self.out_dim = out_dim
        self.net = nn.Sequential(
            nn.Linear(in_dim, hidden_dim),
            nn.BatchNorm1d(hidden_dim),
            nn.ReLU(inplace=True),
            nn.Dropout(dropout),
            nn.Linear(hidden_dim, out_dim),
            nn.BatchNorm1d(out_dim),
            nn.ReLU(inplace=True),
            nn.Dropout(dropout),
        )

    def forward(self, t_sub: Tensor, sub_mask: Tensor) -> Tensor:
        """``(N, L, D_text), (N, L) bool -> (N, L, out_dim)``; masked slots are zero."""
        use = sub_mask
        if self.training and int(sub_mask.sum()) < 2:  # batch norm needs two values: use every slot
            use = sub_mask.new_ones(sub_mask.shape)
        features = self.net(t_sub[use])  # bf16 under autocast: the output takes the network's dtype
        out = features.new_zeros(*sub_mask.shape, self.out_dim)
        out[use] = features
        return out * sub_mask.unsqueeze(-1).to(out.dtype)


class TokenMLP(nn.Module):
    """``MLP_1`` on token features, then the context axis stretched to ``seq_len`` (see the module doc)."""

    def __init__(
        self,
        in_dim: int,
        out_dim: int,
        context_length: int,
        seq_len: int,
        hidden_dim: int | None = None,
        dropout: float = 0.1,
    ) -> None:
        super().__init__()
        self.features = SubActionMLP(in_dim, out_dim, hidden_dim, dropout)
        self.stretch = nn.Linear(context_length, seq_len)
        self.out_dim = out_dim

    def forward(self, t_tok: Tensor, sub_mask: Tensor, token_mask: Tensor) -> Tensor:
        """``(N, L, S, D_text), (N, L), (N, L, S) bool -> (N, L, T', out_dim)``; masked slots are zero."""
        n, l, s, _ = t_tok.shape
        context = self.stretch.in_features
        if s > context:
            raise ValueError(f"sub-action texts have {s} tokens, more than the context length {context}")
        real = token_mask & sub_mask.unsqueeze(-1)
        h = self.features(t_tok.reshape(n * l, s, -1), real.reshape(n * l, s)).reshape(n, l, s, -1)
        out = torch.einsum("nlsd,ts->nltd", h, self.stretch.weight[:, :s]) + self.stretch.bias[:, None]
        return out * sub_mask.reshape(n, l, 1, 1).to(out.dtype)

    @property
    def seq_len(self) -> int:
        return self.stretch.out_features


def masked_mean(t: Tensor, mask: Tensor) -> Tensor:
    """Mean over the slot axis of ``(N, L, D)`` using the real slots ``(N, L)`` only -> ``(N, D)``."""
    m = mask.unsqueeze(-1).to(t.dtype)
    return (t * m).sum(dim=1) / m.sum(dim=1).clamp_min(1.0)
