"""GAP + CTR-GCN: CTR-GCN trained with multi-part text supervision (the "Skeleton + text" peer of Table I).

Paper: W. Xiang, C. Li, Y. Zhou, B. Wang, L. Zhang, "Generative Action Description Prompts for
Skeleton-based Action Recognition", ICCV 2023 (arXiv title "Language Supervised Training for
Skeleton-based Action Recognition", LST). Official code: github.com/MartinXM/GAP
(``model/ctrgcn.py::Model_lst_4part``, ``main_multipart_ntu.py``, ``Text_Prompt.py``, ``KLLoss.py``,
``tools.py``); re-implemented from notes (``shared/research/baselines_b.md`` section 6), not copied.

Network (``GAPCTRGCN``, a ``CTRGCN`` subclass: the skeleton encoder is the zoo's CTR-GCN unchanged):

* inference: ``fc(g)`` with ``g`` the mean of the last CTR-GCN map over (T', V) then persons, i.e.
  exactly CTR-GCN (1,446,522 parameters at 60 classes, 3 channels, one person); ``forward(x)`` is
  CTR-GCN's and never touches the text branch.
* training-only heads (``TextHeads``, never run by ``forward``): the global head ``Linear(D -> E)`` on
  ``g`` (kaiming-normal fan-out weight, zero bias, as upstream's ``conv_init``) and four part heads
  ``Linear(D -> E)`` on the map averaged over the part's joints, frames and persons (PyTorch's default
  ``nn.Linear`` initialisation, as upstream, which applies ``conv_init`` to the global head only).
  0-based NTU joints of the joint model: head [2, 3, 20], hands [4-11, 21-24], hip [0, 1, 2, 12, 16]
  (neck included, as upstream), legs [12-19].
* ``logit_scale`` of shape (1, 5) initialised ln(1 / 0.07) and used **linearly** (logits = s * cos; no
  exp, unlike CLIP); column j scales text type j.
* the CLIP text encoder (``sasi_zoo.models.text``; open_clip's text tower, ViT-B-32 size for the paper
  recipe), **trained jointly** with the skeleton network (``freeze_text=True`` is an ablation).
  CTR-GCN + ``TextHeads`` = 2,104,447 parameters at 60 classes with ``E = 512`` (2,119,867 at 120),
  the official count; the text tower comes on top (63,428,096 for ViT-B-32).

Texts (``gap_descriptions``): per class ``[name, head, hands, hip, legs, *synonyms]``. Type 0 (global) is
a synonym drawn at random per sample and step (the name is one of the candidates); types 1-4 are the
part prompts ``"name,head"``, ``"name hands"``, ``"name,hip"``, ``"name,legs"``. All prompts form one
vocabulary, tokenized once; each step encodes only the distinct prompts it uses (``LabelEmbedder``),
which gives the same embeddings and gradients as upstream's encoding of B texts per type.

Loss (``multipart_kl_loss``, ActionCLIP's ``KLLoss``): for each type j, ``l = s_j cos(F_j, T_j)`` (B x B),
target ``softmax(10 G)`` row-wise with ``G_ik = [y_i == y_k]``, ``L_j = (KL(target || softmax(l)) +
KL(target || softmax(l^T))) / 2`` with ``batchmean`` reduction (upstream: ``KLDivLoss(size_average=True)``
times B). Total ``CE(fc(g), y) + alpha * mean_j L_j`` with ``alpha = 0.8`` (NTU's ``--loss-alpha``).

Deviations (none on the numerical path of the joint model):

* the InfoGCN input transform ``x <- (I - A_out^k) x`` is left out: the joint configs use k = 8, for which
  ``A_out^8 = 0`` on the NTU tree and the transform is the identity (k = 1 is the bone model, not built);
* upstream reshapes the map as ``(N, M, C, T // 4, V)`` and so needs T divisible by 4; the map is used
  as it comes here, any T works;
* the part heads are stored in the order head, hands, hip, legs (upstream: head, hand, foot, hip, paired
  with the texts by position); the texts and fields are hand-written for our label sets (see
  ``gap_descriptions``), GAP's GPT-3 texts cover NTU only;
* no AMP: the loss runs in the model's precision (upstream casts the text features to float under
  ``autocast``; use Lightning's ``precision`` for mixed precision).
"""

from __future__ import annotations

import math
from typing import Any

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from sasi_zoo.models.backbones.base import conv_init
from sasi_zoo.models.backbones.ctrgcn import CTRGCN
from sasi_zoo.models.gap_descriptions import PartDescription, global_prompts, part_prompts
from sasi_zoo.models.registry import register_model
from sasi_zoo.models.text.cache import LabelEmbedder, text_encoder_from_args

# 0-based NTU-25 joints of GAP's joint model (Model_lst_4part), in the order of text types 1-4.
PART_JOINTS: dict[str, tuple[int, ...]] = {
    "head": (2, 3, 20),
    "hands": (4, 5, 6, 7, 8, 9, 10, 11, 21, 22, 23, 24),
    "hip": (0, 1, 2, 12, 16),
    "legs": (12, 13, 14, 15, 16, 17, 18, 19),
}
NUM_TEXT_TYPES = 1 + len(PART_JOINTS)  # global + parts
TARGET_SCALE = 10.0  # ActionCLIP / GAP: target distribution softmax(10 * G)
INIT_LOGIT_SCALE = math.log(1 / 0.07)


def multipart_kl_loss(
    features: Tensor, texts: Tensor, labels: Tensor, scale: Tensor | float, target_scale: float = TARGET_SCALE
) -> Tensor:
    """GAP's loss for one text type: ``features, texts (B, E)``, ``labels (B,)``, a scalar ``scale``."""
    f = F.normalize(features.float(), dim=-1)
    t = F.normalize(texts.float(), dim=-1)
    logits = scale * f @ t.t()
    same = (labels[:, None] == labels[None, :]).to(logits.dtype)
    target = F.softmax(target_scale * same, dim=1)
    loss_skeleton = F.kl_div(F.log_softmax(logits, dim=1), target, reduction="batchmean")
    loss_text = F.kl_div(F.log_softmax(logits.t(), dim=1), target, reduction="batchmean")
    return (loss_skeleton + loss_text) / 2


class PromptVocabulary(nn.Module):
    """Every prompt of every class in one deduplicated text list, with index buffers: the global
    candidates of class c are ``global_ids[global_start[c] : global_start[c] + global_count[c]]``, its part
    prompts ``part_ids[c]`` (4,)."""

    def __init__(self, descriptions: list[PartDescription]) -> None:
        super().__init__()
        texts: dict[str, int] = {}

        def index(text: str) -> int:
            return texts.setdefault(text, len(texts))

        starts, counts, flat, parts = [], [], [], []
        for desc in descriptions:
            candidates = global_prompts(desc)
            starts.append(len(flat))
            counts.append(len(candidates))
            flat.extend(index(t) for t in candidates)
            parts.append([index(t) for t in part_prompts(desc)])
        self.texts = list(texts)
        self.register_buffer("global_ids", torch.tensor(flat, dtype=torch.long), persistent=False)
        self.register_buffer("global_start", torch.tensor(starts, dtype=torch.long), persistent=False)
        self.register_buffer("global_count", torch.tensor(counts, dtype=torch.long), persistent=False)
        self.register_buffer("part_ids", torch.tensor(parts, dtype=torch.long), persistent=False)

    def sample(self, labels: Tensor) -> Tensor:
        """``(B, 5)`` vocabulary indices: a random global candidate of each sample's class, then its parts."""
        count = self.global_count[labels]
        pick = (torch.rand(labels.shape, device=labels.device) * count).long().clamp_max(count - 1)
        glob = self.global_ids[self.global_start[labels] + pick]
        return torch.cat([glob[:, None], self.part_ids[labels]], dim=1)


class TextHeads(nn.Module):
    """GAP's training-only heads: ``logit_scale`` (1, 5), the global head on ``g`` and the four part heads.

    ``forward(features (N, M, D, T', V)) -> (N, 5, E)``: the global head on the mean over (T', V) then
    persons, and each part head on the mean over the part's joints and frames, then persons."""

    def __init__(self, feature_dim: int, text_dim: int) -> None:
        super().__init__()
        self.logit_scale = nn.Parameter(torch.full((1, NUM_TEXT_TYPES), INIT_LOGIT_SCALE))
        self.global_head = nn.Linear(feature_dim, text_dim)
        conv_init(self.global_head)  # type: ignore[arg-type]  # kaiming fan-out on a Linear, as upstream
        self.parts = nn.ModuleList(nn.Linear(feature_dim, text_dim) for _ in PART_JOINTS)
        for name, joints in PART_JOINTS.items():
            self.register_buffer(f"joints_{name}", torch.tensor(joints, dtype=torch.long), persistent=False)

    def forward(self, features: Tensor) -> Tensor:
        out = [self.global_head(features.mean(dim=(3, 4)).mean(dim=1))]
        for name, head in zip(PART_JOINTS, self.parts):
            joints = getattr(self, f"joints_{name}")
            out.append(head(features[..., joints].mean(dim=(3, 4)).mean(dim=1)))
        return torch.stack(out, dim=1)


class GAPCTRGCN(CTRGCN):
    """CTR-GCN with GAP's training-only multi-part text supervision (see the module docstring)."""

    def __init__(
        self,
        class_descriptions: list[list[str]] | None = None,
        text_encoder: str = "clip",
        text_config: str | dict[str, Any] = "ViT-B-32",
        text_pretrained: str | None = None,
        text_quick_gelu: bool = False,
        freeze_text: bool = False,
        alpha: float = 0.8,
        text_table: dict[str, int] | None = None,
        **ctrgcn_args: Any,
    ) -> None:
        super().__init__(**ctrgcn_args)
        if self.num_joints != 25:
            raise ValueError(
                f"GAP's body parts are defined on the NTU-25 joints, got num_joints={self.num_joints}"
            )
        if class_descriptions is None:
            class_descriptions = [_placeholder(c) for c in range(self.num_classes)]
        if len(class_descriptions) != self.num_classes:
            raise ValueError(
                f"class_descriptions has {len(class_descriptions)} entries but num_classes={self.num_classes}"
            )
        self.alpha = alpha
        descriptions = [PartDescription.from_list(list(d)) for d in class_descriptions]
        self.prompts = PromptVocabulary(descriptions)

        if text_table is None:
            encoder = text_encoder_from_args(
                text_encoder, text_config, text_pretrained, text_quick_gelu, freeze_text
            )
            self.text = LabelEmbedder(encoder, self.prompts.texts)
        else:  # inference-only artifact: no text tower (forward never uses it; the text loss refuses)
            self.text = LabelEmbedder(None, self.prompts.texts, table_dim=text_table["dim"])

        self.heads = TextHeads(self.feature_dim, self.text.output_dim)

    def contrastive_loss(self, features: Tensor, y: Tensor) -> Tensor:
        """``mean_j L_j`` over the five text types (unweighted)."""
        skeleton = self.heads(features)
        texts = self.text(self.prompts.sample(y))  # (N, 5, E), each distinct prompt encoded once
        losses = [
            multipart_kl_loss(skeleton[:, j], texts[:, j], y, self.heads.logit_scale[0, j])
            for j in range(NUM_TEXT_TYPES)
        ]
        return torch.stack(losses).mean()

    def forward_train(
        self, x: Tensor, y: Tensor, label_smoothing: float = 0.0
    ) -> tuple[Tensor, dict[str, Tensor]]:
        features = self.forward_features(x)
        logits = self.forward_head(features)
        losses = {"ce": F.cross_entropy(logits, y, label_smoothing=label_smoothing)}
        if self.alpha > 0:
            losses["gap_contrastive"] = self.alpha * self.contrastive_loss(features, y)
        return logits, losses


def _placeholder(c: int) -> list[str]:
    """Texts of class ``c`` when no descriptions are given (model counting and tests only)."""
    return [f"action {c}", *(f"{part} of action {c}" for part in PART_JOINTS)]


@register_model(
    tiny={
        "base_channels": 8,
        "stage_blocks": [1, 1, 1],
        "text_config": {"width": 16, "layers": 1, "heads": 2},
    }
)
def gap_ctrgcn(
    num_classes: int = 60,
    in_channels: int = 3,
    class_descriptions: list[list[str]] | None = None,
    text_encoder: str = "clip",
    text_config: str | dict[str, Any] = "ViT-B-32",
    text_pretrained: str | None = None,
    text_quick_gelu: bool = False,
    freeze_text: bool = False,
    alpha: float = 0.8,
    num_joints: int = 25,
    num_persons: int = 1,
    graph: str = "ntu25",
    base_channels: int = 64,
    stage_blocks: list[int] | None = None,
    drop_out: float = 0.0,
    text_table: dict[str, int] | None = None,
) -> GAPCTRGCN:
    """GAP + CTR-GCN (ICCV 2023). ``class_descriptions``: per class ``[name, head, hands/arms, hip,
    legs/feet, *synonyms]`` (``GAPTask`` builds them from the label maps with ``gap_descriptions``);
    ``text_*``: the CLIP text tower (``sasi_zoo.models.text``); ``text_table={"dim": E}``: none (an
    inference-only artifact, which cannot be trained); the rest is CTR-GCN's."""
    return GAPCTRGCN(
        class_descriptions=class_descriptions,
        text_encoder=text_encoder,
        text_config=text_config,
        text_pretrained=text_pretrained,
        text_quick_gelu=text_quick_gelu,
        freeze_text=freeze_text,
        alpha=alpha,
        text_table=text_table,
        num_classes=num_classes,
        in_channels=in_channels,
        num_joints=num_joints,
        num_persons=num_persons,
        graph=graph,
        base_channels=base_channels,
        stage_blocks=tuple(stage_blocks) if stage_blocks is not None else (4, 3, 3),
        drop_out=drop_out,
    )
