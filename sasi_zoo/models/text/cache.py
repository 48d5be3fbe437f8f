"""Cost control for the text branch: embed a label vocabulary by index, each distinct label once.

SASI embeds, at every step, the text of every sub-action slot of every sample (``T_sub``) and the
holistic label of every sample (``T_hol``). Most of those are repeats (the padding ``"none"`` above
all), so ``LabelEmbedder``

* tokenizes the whole vocabulary once at construction (a non-persistent buffer);
* while the encoder trains, encodes only the distinct indices of the call and gathers the result
  (gradients reach the encoder exactly as if every slot had been encoded on its own), with the
  context trimmed to the longest selected label (exact, see ``clip_text.py``);
* when the encoder is frozen, or in eval mode, looks the embeddings up in a table of the whole
  vocabulary, computed once without gradients (dropped by every training-mode call and when weights
  load). Staleness is tracked by the calls, not by ``train()``: Lightning restores module modes by
  setting ``.training`` directly, without calling ``train()``.

``token_features`` is the same for the token-level features of SASI's ``text_features="tokens"``:
``(*shape, S, D)`` features and the ``(*shape, S)`` mask of real tokens, ``S`` the longest label of the
call (the table: of the vocabulary), padded with zeros and False.

``source="onehot"`` is the "w/o text retrieval" ablation (Table V): no label text, no tokenizer; the
class index as a one-hot vector is mapped by a learned linear embedding (``nn.Embedding``, the same
map) to one input position of the encoder and encoded by its transformer and final norm.

Table-only mode (``encoder=None``, ``table_dim=D``): the inference-only artifacts' label embedder. It has
no text tower and no parameters, only the fixed tables (non-persistent buffers, so they move with the
module) that ``set_table`` installs from an artifact's ``text_table.safetensors``; it serves eval-mode
lookups only and refuses training-mode calls (there is no tower to train or to recompute the table with).
"""

from __future__ import annotations

from typing import Any

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from sasi_zoo.models.text.base import TextEncoder

TABLE_CHUNK = 256


def build_text_encoder(name: str = "clip", **kwargs: Any) -> TextEncoder:
    """``"clip"`` (``ClipTextEncoder(config, pretrained, quick_gelu, trim_context)``) or ``"sbert"``."""
    if name == "clip":
        from sasi_zoo.models.text.clip_text import ClipTextEncoder

        return ClipTextEncoder(**kwargs)
    if name == "sbert":
        from sasi_zoo.models.text.sbert_text import SbertTextEncoder

        return SbertTextEncoder(**kwargs)
    raise ValueError(f"unknown text encoder {name!r}; choose 'clip' or 'sbert'")


def text_encoder_from_args(
    name: str = "clip",
    config: str | dict[str, Any] = "ViT-B-32",
    pretrained: str | None = None,
    quick_gelu: bool = False,
    freeze: bool = False,
) -> TextEncoder:
    """The text encoder of SASI's and GAP's ``text_*`` arguments (``config``, ``pretrained`` and
    ``quick_gelu`` are CLIP's, ignored for ``"sbert"``), with ``requires_grad=False`` when ``freeze``."""
    kwargs: dict[str, Any] = {}
    if name == "clip":
        kwargs = {"config": config, "pretrained": pretrained, "quick_gelu": quick_gelu}
    encoder = build_text_encoder(name, **kwargs)
    if freeze:
        encoder.requires_grad_(False)
    return encoder


class LabelEmbedder(nn.Module):
    """Embeddings ``(*shape, D)`` for label indices ``(*shape)`` into ``texts`` (see the module doc)."""

    def __init__(
        self,
        encoder: TextEncoder | None,
        texts: list[str],
        source: str = "text",
        table_dim: int | None = None,
        context_length: int = TextEncoder.context_length,
    ) -> None:
        super().__init__()
        if source not in ("text", "onehot"):
            raise ValueError(f"text_source must be 'text' or 'onehot', got {source!r}")
        if not texts:
            raise ValueError("the label vocabulary is empty: label_maps gave no texts")
        if (encoder is None) == (table_dim is None):
            raise ValueError("LabelEmbedder needs exactly one of a text encoder and table_dim (table-only)")
        self.encoder = encoder
        self.source = source
        self.vocab_size = len(texts)
        self.table_only = encoder is None
        self.output_dim = table_dim if encoder is None else encoder.output_dim
        self.context_length = context_length if encoder is None else encoder.context_length
        self.texts = list(texts)
        self._token_keys: list[str] = []
        self._table: Tensor | None = None
        self._token_table: tuple[Tensor, Tensor] | None = None
        self._context_checked = False
        if self.table_only:
            for name in ("fixed_table", "fixed_token_features", "fixed_token_mask"):
                self.register_buffer(name, None, persistent=False)
            return
        if source == "text":
            for key, value in encoder.tokenize(list(texts)).items():
                self.register_buffer(f"tokens_{key}", value, persistent=False)
                self._token_keys.append(key)
        else:
            self.onehot = nn.Embedding(len(texts), encoder.embed_width)

    @property
    def frozen(self) -> bool:
        return not any(p.requires_grad for p in self.parameters())

    def set_table(
        self, table: Tensor, token_features: Tensor | None = None, token_mask: Tensor | None = None
    ) -> None:
        """Install precomputed tables (``(K, D)``; token-level ``(K, S, D)`` and ``(K, S)``): a table-only
        embedder's fixed buffers, else the cache (recomputed from the encoder when stale)."""
        if table.shape != (self.vocab_size, self.output_dim):
            raise ValueError(
                f"text table of shape {tuple(table.shape)} for a vocabulary of {self.vocab_size} labels of "
                f"width {self.output_dim}"
            )
        tokens = None if token_features is None else (token_features, token_mask.bool())
        if self.table_only:
            self.fixed_table = table
            self.fixed_token_features, self.fixed_token_mask = tokens or (None, None)
        else:
            self._table, self._token_table = table, tokens

    def _refuse_training(self) -> None:
        raise RuntimeError(
            "this network has no text tower (an inference-only artifact: its label embeddings are a fixed "
            "table), so it cannot be trained; fine-tune the full artifact (saved without inference=True)"
        )

    def _fixed(self, name: str) -> Tensor:
        value = getattr(self, name)
        if value is None:
            raise RuntimeError(
                "this table-only label embedder has no table installed: load the model with "
                "sasi_zoo.from_pretrained (it reads text_table.safetensors)"
            )
        return value

    def encode_ids(self, ids: Tensor) -> Tensor:
        """Encode the (distinct) vocabulary indices ``ids`` ``(U,) -> (U, D)``."""
        if self.source == "onehot":
            return self.encoder.encode_embeds(self.onehot(ids).unsqueeze(1))
        tokens = {k: getattr(self, f"tokens_{k}") for k in self._token_keys}
        return self.encoder.encode(self.encoder.select(tokens, ids))

    def table(self) -> Tensor:
        """The embeddings of the whole vocabulary, computed once without gradients, encoder in eval mode."""
        if self.table_only:
            return self._fixed("fixed_table")
        device = self.encoder_device()
        if self._table is None or self._table.device != device:
            ids = torch.arange(self.vocab_size, device=device)
            was_training = self.encoder.training
            self.encoder.eval()
            try:
                with torch.no_grad():
                    self._table = torch.cat([self.encode_ids(c) for c in ids.split(TABLE_CHUNK)])
            finally:
                self.encoder.train(was_training)
        return self._table

    def _vocab_tokens(self, ids: Tensor) -> tuple[Tensor, Tensor]:
        tokens = {k: getattr(self, f"tokens_{k}") for k in self._token_keys}
        return self.encoder.encode_tokens(self.encoder.select(tokens, ids))

    def token_table(self) -> tuple[Tensor, Tensor]:
        """Token features and masks of the whole vocabulary (as ``table``), padded to its longest label."""
        if self.table_only:
            return self._fixed("fixed_token_features"), self._fixed("fixed_token_mask")
        device = self.encoder_device()
        if self._token_table is None or self._token_table[0].device != device:
            ids = torch.arange(self.vocab_size, device=device)
            was_training = self.encoder.training
            self.encoder.eval()
            try:
                with torch.no_grad():
                    chunks = [self._vocab_tokens(c) for c in ids.split(TABLE_CHUNK)]
            finally:
                self.encoder.train(was_training)
            s = max(f.shape[1] for f, _ in chunks)
            feats = torch.cat([F.pad(f, (0, 0, 0, s - f.shape[1])) for f, _ in chunks])
            masks = torch.cat([F.pad(m, (0, s - m.shape[1])) for _, m in chunks])
            self._token_table = feats, masks
        return self._token_table

    def token_features(self, labels: Tensor) -> tuple[Tensor, Tensor]:
        """Token-level features ``(*shape, S, D)`` and real-token mask ``(*shape, S)`` of ``labels``."""
        if self.source != "text":
            raise ValueError(
                "token-level text features need text_source='text' (one-hot classes have no tokens)"
            )
        self._check_range(labels)
        if self.table_only and self.training:
            self._refuse_training()
        if not self._context_checked and not self.table_only:
            self._check_context()
            self._context_checked = True
        if not self.training or self.frozen:
            feats, masks = self.token_table()
            return feats[labels], masks[labels]
        self._table = self._token_table = None  # a training step changes the weights
        uniq, inverse = labels.unique(return_inverse=True)
        feats, masks = self._vocab_tokens(uniq)
        return feats[inverse], masks[inverse]

    def _check_context(self) -> None:
        tokens = {k: getattr(self, f"tokens_{k}") for k in self._token_keys}
        lengths = self.encoder.num_tokens(tokens)
        limit = self.encoder.context_length
        if int(lengths.max()) > limit:
            i = int(lengths.argmax())
            raise ValueError(
                f"label text {self.texts[i]!r} has {int(lengths[i])} tokens, more than the context length "
                f"{limit} of token-level text features; shorten the label or use text_features='pooled'"
            )

    def _check_range(self, labels: Tensor) -> None:
        if labels.numel() and (int(labels.min()) < 0 or int(labels.max()) >= self.vocab_size):
            low, high = int(labels.min()), int(labels.max())
            raise IndexError(f"label index out of range [0, {self.vocab_size}): got {low}..{high}")

    def encoder_device(self) -> torch.device:
        return next(self.parameters()).device

    def forward(self, labels: Tensor) -> Tensor:
        self._check_range(labels)
        if self.table_only and self.training:
            self._refuse_training()
        if not self.training or self.frozen:
            return self.table()[labels]
        self._table = self._token_table = None  # a training step changes the weights: the tables are stale
        uniq, inverse = labels.unique(return_inverse=True)
        return self.encode_ids(uniq)[inverse]

    def _load_from_state_dict(self, *args: Any, **kwargs: Any) -> None:
        self._table = self._token_table = None
        super()._load_from_state_dict(*args, **kwargs)
