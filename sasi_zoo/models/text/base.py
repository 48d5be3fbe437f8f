"""The interface every text encoder of the SASI text branch follows.

A text encoder maps label texts to one embedding per text, ``(K, D)``, in two steps so that the label
cache (``cache.py``) can tokenize the label maps once and encode only the distinct labels of a step:

* ``tokenize(texts) -> dict[str, Tensor]``: token tensors with a leading ``K`` axis.
* ``select(tokens, ids) -> dict[str, Tensor]``: the rows ``ids`` of a tokenized vocabulary, with the
  padding trimmed to the longest selected text where that leaves the embeddings unchanged.
* ``encode(tokens) -> (K, output_dim)``: the pooled, normalised embedding ``T = Norm(Transformer(E(t)))``.
* ``encode_embeds(embeds) -> (K, output_dim)``: the same encoder fed with input embeddings ``(K, S,
  embed_width)`` in place of ``E(t)``; the "w/o text retrieval" ablation (Table V) feeds one-hot class
  vectors through it without any tokenization.
* ``encode_tokens(tokens) -> ((K, S, output_dim), (K, S) bool)``: the token-level features before pooling
  and the mask of real (non-padding) tokens, for SASI's ``text_features="tokens"``; ``pool`` of them is
  the embedding ``encode`` gives (up to float rounding); ``num_tokens`` counts the real tokens per text.
"""

from __future__ import annotations

from torch import Tensor, nn


class TextEncoder(nn.Module):
    output_dim: int
    embed_width: int
    context_length: int = 77  # the token features' longest context (the paper: "fixed at 77")

    def tokenize(self, texts: list[str]) -> dict[str, Tensor]:
        raise NotImplementedError

    def select(self, tokens: dict[str, Tensor], ids: Tensor) -> dict[str, Tensor]:
        return {k: v[ids] for k, v in tokens.items()}

    def encode(self, tokens: dict[str, Tensor]) -> Tensor:
        raise NotImplementedError

    def encode_embeds(self, embeds: Tensor) -> Tensor:
        raise NotImplementedError

    def encode_tokens(self, tokens: dict[str, Tensor]) -> tuple[Tensor, Tensor]:
        raise NotImplementedError

    def pool(self, features: Tensor, mask: Tensor) -> Tensor:
        raise NotImplementedError

    def num_tokens(self, tokens: dict[str, Tensor]) -> Tensor:
        raise NotImplementedError

    def forward(self, texts: list[str]) -> Tensor:
        tokens = self.tokenize(texts)
        device = next(self.parameters()).device
        return self.encode({k: v.to(device) for k, v in tokens.items()})
