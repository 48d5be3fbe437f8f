"""SASI: sub-action semantics fused into any skeleton backbone (the paper's Methodology section).

    X      = pool_{joints, persons}(backbone.forward_features(x))            (N, T', D)
    T_sub  = Norm(Transformer(E(Tokenizer(T_s(s)))))   per sub-action slot     (N, L, D_text)
    X_fus  = fusion(X, T_sub, sub_mask)          (cross-attention + residual + LayerNorm by default)
    y_hat  = Linear(Dropout(mean_T'(X_fus)))
    T_hol  = the same text encoder on the holistic label text T(y)             (N, D_text)
    L      = lambda_1 * CE(y_hat, y) + lambda_2 * (1 - cos(MLP_2(merge(T_sub)), T_hol))

* Sub-actions come in as indices into ``label_maps["sub_actions"]`` (index 0 = ``"none"``, the padding)
  with ``sub_mask`` True on real slots; who produces them (the frozen FACT segmenter, or ground truth
  with injected errors for Table III) is the task's business (``sasi_zoo.tasks.sasi``). A sample with no
  real slot is given the single sub-action ``"none"`` (so the attention always has a key).
* Text embeddings go through ``LabelEmbedder`` (``models/text/cache.py``): each distinct label of a step
  is encoded once, and a cached table serves a frozen encoder and inference. The vocabulary is the
  sub-action texts followed by the action texts, formatted with ``prompt`` (default ``"{}"``: the bare
  label, e.g. "walk straight forward", as the paper's example).
* ``merge`` for the semantic loss is the masked mean over the real slots; ``MLP_2`` is
  ``Linear -> Dropout -> Linear`` (the paper: "only the linear layers and dropout to avoid affecting the
  text embedding ranges"; its other sentence, "an MLP with ReLU and dropout", contradicts that: we follow
  the explicit design note). Gradients of both terms reach the text encoder unless it is frozen.
* ``lambda_recog = lambda_semantic = 1`` by default: the paper does not give its values.
  ``lambda_semantic = 0`` is Table V's "w/o semantic loss" (no ``T_hol``, no ``MLP_2``).
* ``text_source="onehot"`` is Table V's "w/o text retrieval": the class indices, as one-hot vectors, go
  through a learned linear embedding into the encoder (no label map, no tokenizer); sub-actions and
  holistic actions are separate one-hot classes.
* ``fusion``: ``xattn_res`` (the paper's), ``xattn``, ``add``, ``mul``, ``mul_res``, ``concat`` (Table IV;
  ``models/fusion/simple.py``).
* ``text_features``: the fusion's key/value side. ``"pooled"`` (default): one embedding per sub-action
  slot. ``"tokens"``: the paper's literal reading, the token-level features of each slot's text (context
  77, padding masked), which ``MLP_1`` stretches to the ``T'`` time steps of ``X^(N)``
  (``fusion/mlp.py::TokenMLP``); it needs ``num_frames``, the input length ``T`` (the data's
  ``num_frames``), to size that map, and ``text_source="text"``. The semantic loss uses the pooled
  embeddings of the same encoder call in both cases.
* ``text_table={"dim": D, "context_length": C}``: inference only, no text tower is built or loaded; the
  label embeddings are a fixed table (``LabelEmbedder``'s table-only mode) that the artifact's
  ``text_table.safetensors`` fills (``sasi_zoo.hub.artifact``, ``save_pretrained(..., inference=True)``).
  Such a network cannot be trained (it says so at the first training-mode call).
* The backbone keeps its own classifier (unused; its parameters are counted in ``count_parameters``
  of the backbone only); its extra loss terms (ProtoGCN's CSC, InfoGCN++'s) are not used: SASI reads
  ``forward_features`` only.
"""

from __future__ import annotations

from typing import Any

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from sasi_zoo.core.batch import NONE_INDEX
from sasi_zoo.models.fusion.mlp import masked_mean
from sasi_zoo.models.fusion.simple import build_fusion
from sasi_zoo.models.registry import create_model, register_model
from sasi_zoo.models.text.cache import LabelEmbedder, text_encoder_from_args

TINY_LABEL_MAPS = {
    "actions": ["walk", "sit", "wave", "throw"],
    "sub_actions": ["none", "walk forward", "turn around", "sit down", "raise right arm", "throw ball"],
}
TINY_TEXT = {"text_config": {"width": 16, "layers": 1, "heads": 2}}
TINY_BACKBONES: dict[str, dict[str, Any]] = {
    "ctrgcn": {"base_channels": 8, "stage_blocks": [1, 1, 1]},
    "blockgcn": {"base_channels": 16, "stage_blocks": [1, 1, 1], "num_topo_elements": 8},
    "protogcn": {
        "base_channels": 16,
        "num_stages": 3,
        "inflate_stages": [3],
        "down_stages": [3],
        "num_prototypes": 8,
    },
}


class SASI(nn.Module):
    """See the module docstring; ``forward(x, sub_labels, sub_mask) -> logits``."""

    def __init__(
        self,
        backbone: str = "ctrgcn",
        backbone_args: dict[str, Any] | None = None,
        num_classes: int = 60,
        in_channels: int = 3,
        label_maps: dict[str, list[str]] | None = None,
        text_encoder: str = "clip",
        text_config: str | dict[str, Any] = "ViT-B-32",
        text_pretrained: str | None = None,
        text_quick_gelu: bool = False,
        freeze_text: bool = False,
        prompt: str = "{}",
        text_source: str = "text",
        fusion: str = "xattn_res",
        text_features: str = "pooled",
        num_frames: int | None = None,
        num_heads: int = 1,
        mlp_hidden: int | None = None,
        fusion_dropout: float = 0.1,
        semantic_hidden: int | None = None,
        semantic_dropout: float = 0.1,
        lambda_recog: float = 1.0,
        lambda_semantic: float = 1.0,
        drop_out: float = 0.0,
        text_table: dict[str, int] | None = None,
    ) -> None:
        super().__init__()
        if label_maps is None:
            raise ValueError(
                "SASI needs label_maps ({'actions': [...], 'sub_actions': ['none', ...]}); the CLI links "
                "them from the DataModule (data.label_maps)"
            )
        actions, subs = list(label_maps["actions"]), list(label_maps["sub_actions"])
        if len(actions) != num_classes:
            raise ValueError(f"label_maps has {len(actions)} action texts but num_classes={num_classes}")
        if not subs or subs[NONE_INDEX] != "none":
            raise ValueError(f"label_maps['sub_actions'][0] must be 'none', got {subs[:1]}")
        self.num_classes = num_classes
        self.num_sub_actions = len(subs)
        self.lambda_recog = lambda_recog
        self.lambda_semantic = lambda_semantic
        self.freeze_text = freeze_text
        self.text_features = text_features

        self.backbone = create_model(
            backbone, num_classes=num_classes, in_channels=in_channels, **(backbone_args or {})
        )
        d = self.backbone.feature_dim
        texts = [prompt.format(t) for t in subs + actions]
        if text_table is None:
            encoder = text_encoder_from_args(
                text_encoder, text_config, text_pretrained, text_quick_gelu, freeze_text
            )
            self.labels = LabelEmbedder(encoder, texts, source=text_source)
        else:
            self.labels = LabelEmbedder(
                None, texts, text_source, text_table["dim"], text_table["context_length"]
            )
        d_text = self.labels.output_dim
        token_args: dict[str, Any] = {}
        if text_features == "tokens":
            if text_source != "text":
                raise ValueError(
                    "text_features='tokens' needs text_source='text' (one-hot classes have no tokens)"
                )
            if not num_frames:
                raise ValueError(
                    "text_features='tokens' needs num_frames, the input length T (data.num_frames), to "
                    "stretch the text context to the backbone's T' time steps; set model_args.num_frames"
                )
            steps = self.output_steps(num_frames)
            token_args = {"context_length": self.labels.context_length, "seq_len": steps}
        self.fusion = build_fusion(
            fusion,
            d,
            d_text,
            text_features=text_features,
            num_heads=num_heads,
            mlp_hidden=mlp_hidden,
            dropout=fusion_dropout,
            **token_args,
        )
        self.drop_out = nn.Dropout(drop_out) if drop_out else nn.Identity()
        self.fc = nn.Linear(d, num_classes)
        self.mlp2 = None
        if lambda_semantic > 0:
            h = semantic_hidden or d_text
            self.mlp2 = nn.Sequential(
                nn.Linear(d_text, h), nn.Dropout(semantic_dropout), nn.Linear(h, d_text)
            )

    # --- parts ---------------------------------------------------------------------------------------------
    def skeleton_tokens(self, x: Tensor) -> Tensor:
        """``X^(N)`` averaged over persons and joints: ``(N, T', D)`` query tokens."""
        return self.backbone.forward_features(x).mean(dim=(1, 4)).transpose(1, 2)

    @torch.no_grad()
    def output_steps(self, num_frames: int) -> int:
        """``T'`` of ``X^(N)`` for inputs of ``num_frames`` frames (one eval-mode pass of the backbone)."""
        was_training = self.backbone.training
        self.backbone.eval()
        try:
            net = self.backbone  # zeros, not example_inputs: drawing random numbers would shift the init
            x = torch.zeros(
                1, net.in_channels, net.fixed_num_frames or num_frames, net.num_joints, net.num_persons
            )
            return self.skeleton_tokens(x).shape[1]
        finally:
            self.backbone.train(was_training)

    @staticmethod
    def fill_empty(sub_labels: Tensor, sub_mask: Tensor) -> tuple[Tensor, Tensor]:
        """Give samples without any real slot the single sub-action ``"none"`` in slot 0."""
        empty = ~sub_mask.any(dim=1)
        if not bool(empty.any()):
            return sub_labels, sub_mask
        sub_labels, sub_mask = sub_labels.clone(), sub_mask.clone()
        sub_labels[empty, 0] = NONE_INDEX
        sub_mask[empty, 0] = True
        return sub_labels, sub_mask

    def embed_labels(self, sub_labels: Tensor, y: Tensor | None = None) -> tuple[Tensor, Tensor | None]:
        """``T_sub (N, L, D_text)`` and, with ``y``, ``T_hol (N, D_text)`` in one encoder call."""
        n, l = sub_labels.shape
        ids = sub_labels.reshape(-1)
        if y is not None:
            ids = torch.cat([ids, y + self.num_sub_actions])
        emb = self.labels(ids)
        t_hol = emb[n * l :] if y is not None else None
        return emb[: n * l].reshape(n, l, -1), t_hol

    def embed_label_tokens(
        self, sub_labels: Tensor, y: Tensor | None = None
    ) -> tuple[Tensor, Tensor, Tensor, Tensor | None]:
        """Token features ``(N, L, S, D_text)``, their mask ``(N, L, S)``, the pooled ``T_sub (N, L,
        D_text)`` and, with ``y``, ``T_hol (N, D_text)``, in one encoder call."""
        n, l = sub_labels.shape
        ids = sub_labels.reshape(-1)
        if y is not None:
            ids = torch.cat([ids, y + self.num_sub_actions])
        feats, mask = self.labels.token_features(ids)
        pooled = self.labels.encoder.pool(feats, mask)
        t_hol = pooled[n * l :] if y is not None else None
        per_slot = [t[: n * l].unflatten(0, (n, l)) for t in (feats, mask, pooled)]
        return per_slot[0], per_slot[1], per_slot[2], t_hol

    def classify(
        self, tokens: Tensor, t_sub: Tensor, sub_mask: Tensor, token_mask: Tensor | None = None
    ) -> tuple[Tensor, Tensor | None]:
        """Fusion, average pooling and the linear classifier: ``(logits, attention or None)``; token-level
        text comes with its ``token_mask``."""
        if token_mask is None:
            fused, attn = self.fusion(tokens, t_sub, sub_mask)
        else:
            fused, attn = self.fusion(tokens, t_sub, sub_mask, token_mask)
        return self.fc(self.drop_out(fused.mean(dim=1))), attn

    def semantic_loss(self, t_sub: Tensor, sub_mask: Tensor, t_hol: Tensor) -> Tensor:
        """``mean_n (1 - cos(MLP_2(masked_mean(T_sub)), T_hol))``."""
        merged = self.mlp2(masked_mean(t_sub, sub_mask))
        return (1 - F.cosine_similarity(merged, t_hol, dim=-1)).mean()

    # --- entry points --------------------------------------------------------------------------------------
    def forward_with_attention(
        self, x: Tensor, sub_labels: Tensor, sub_mask: Tensor
    ) -> tuple[Tensor, Tensor | None]:
        sub_labels, sub_mask = self.fill_empty(sub_labels, sub_mask)
        if self.text_features == "tokens":
            feats, token_mask = self.labels.token_features(sub_labels)  # (N, L, S, D), (N, L, S)
            return self.classify(self.skeleton_tokens(x), feats, sub_mask, token_mask)
        t_sub, _ = self.embed_labels(sub_labels)
        return self.classify(self.skeleton_tokens(x), t_sub, sub_mask)

    def forward(self, x: Tensor, sub_labels: Tensor, sub_mask: Tensor) -> Tensor:
        return self.forward_with_attention(x, sub_labels, sub_mask)[0]

    def forward_train(
        self, x: Tensor, y: Tensor, sub_labels: Tensor, sub_mask: Tensor, label_smoothing: float = 0.0
    ) -> tuple[Tensor, dict[str, Tensor]]:
        """Logits and the weighted terms ``{"recog": l1 * CE, "semantic": l2 * L_sem}``."""
        sub_labels, sub_mask = self.fill_empty(sub_labels, sub_mask)
        y_text = y if self.mlp2 is not None else None
        if self.text_features == "tokens":
            feats, token_mask, t_sub, t_hol = self.embed_label_tokens(sub_labels, y_text)
            logits, _ = self.classify(self.skeleton_tokens(x), feats, sub_mask, token_mask)
        else:
            t_sub, t_hol = self.embed_labels(sub_labels, y_text)
            logits, _ = self.classify(self.skeleton_tokens(x), t_sub, sub_mask)
        losses = {"recog": self.lambda_recog * F.cross_entropy(logits, y, label_smoothing=label_smoothing)}
        if self.mlp2 is not None:
            losses["semantic"] = self.lambda_semantic * self.semantic_loss(t_sub, sub_mask, t_hol)
        return logits, losses

    def example_inputs(self, batch_size: int = 2, num_frames: int | None = None) -> tuple[Tensor, ...]:
        (x,) = self.backbone.example_inputs(batch_size, num_frames)
        g = torch.Generator().manual_seed(0)
        sub_labels = torch.randint(1, self.num_sub_actions, (batch_size, 3), generator=g)
        sub_mask = torch.ones(batch_size, 3, dtype=torch.bool)
        sub_mask[1::2, 2] = False
        sub_labels[~sub_mask] = NONE_INDEX
        return x, sub_labels, sub_mask


def _tiny(backbone: str | None = None) -> dict[str, Any]:
    tiny: dict[str, Any] = {"num_classes": 4, "label_maps": TINY_LABEL_MAPS, **TINY_TEXT}
    if backbone is not None:
        tiny["backbone_args"] = TINY_BACKBONES[backbone]
    return tiny


@register_model(tiny={"backbone": "ctrgcn", **_tiny("ctrgcn")})
def sasi(backbone: str = "ctrgcn", **kwargs: Any) -> SASI:
    """SASI on any registered backbone (``backbone_args`` are its builder's keyword arguments)."""
    return SASI(backbone=backbone, **kwargs)


@register_model(tiny=_tiny("ctrgcn"))
def sasi_ctrgcn(**kwargs: Any) -> SASI:
    """SASI + CTR-GCN (Table I; the backbone of every ablation)."""
    return SASI(backbone="ctrgcn", **kwargs)


@register_model(tiny=_tiny("blockgcn"))
def sasi_blockgcn(**kwargs: Any) -> SASI:
    """SASI + BlockGCN (Table I)."""
    return SASI(backbone="blockgcn", **kwargs)


@register_model(tiny=_tiny("protogcn"))
def sasi_protogcn(**kwargs: Any) -> SASI:
    """SASI + ProtoGCN (Table I)."""
    return SASI(backbone="protogcn", **kwargs)
