"""SASI network: forward/backward, the semantic loss against an independent computation, the label
cache against on-the-fly encoding, every ablation switch, and the task on a ground-truth batch."""

from __future__ import annotations

import pytest
import torch
from torch import nn

from sasi_zoo.models import create_model, tiny_config
from sasi_zoo.models.backbones.base import SkeletonBackbone
from sasi_zoo.models.fusion.simple import FUSIONS
from sasi_zoo.models.sasi import SASI, TINY_LABEL_MAPS


def tiny(**kw) -> SASI:
    torch.manual_seed(0)
    return create_model("sasi_ctrgcn", **{**tiny_config("sasi_ctrgcn"), **kw})


def inputs(model: SASI):
    x, sub_labels, sub_mask = model.example_inputs(batch_size=3, num_frames=16)
    sub_mask[2] = False  # a sample with no sub-action at all
    sub_labels[2] = 0
    return x, sub_labels, sub_mask


def test_forward_backward_and_loss_terms():
    model = tiny()
    x, sub_labels, sub_mask = inputs(model)
    y = torch.tensor([0, 3, 1])
    logits, losses = model.forward_train(x, y, sub_labels, sub_mask)
    assert logits.shape == (3, 4) and set(losses) == {"recog", "semantic"}
    sum(losses.values()).backward()
    assert model.labels.encoder.tower.token_embedding.weight.grad is not None
    assert model.fusion.w_q.weight.grad is not None and model.mlp2[0].weight.grad is not None
    assert any(p.grad is not None and p.grad.abs().sum() > 0 for p in model.backbone.blocks.parameters())


def test_semantic_loss_matches_an_independent_computation():
    model = tiny(lambda_semantic=0.5, lambda_recog=2.0).eval()  # eval: no dropout in MLP_2
    x, sub_labels, sub_mask = inputs(model)
    y = torch.tensor([0, 3, 1])
    _, losses = model.forward_train(x, y, sub_labels, sub_mask)
    enc = model.labels.encoder
    texts = TINY_LABEL_MAPS["sub_actions"] + TINY_LABEL_MAPS["actions"]
    w1, b1 = model.mlp2[0].weight, model.mlp2[0].bias
    w2, b2 = model.mlp2[2].weight, model.mlp2[2].bias
    total = 0.0
    for i in range(3):
        idx = [int(s) for s, m in zip(sub_labels[i], sub_mask[i]) if m] or [0]  # empty -> "none"
        subs = [enc([texts[j]])[0] for j in idx]
        merged = sum(subs) / len(subs)
        z = (merged @ w1.T + b1) @ w2.T + b2
        hol = enc([texts[len(TINY_LABEL_MAPS["sub_actions"]) + int(y[i])]])[0]
        total += 1 - float(z @ hol) / (float(z.norm()) * float(hol.norm()))
    assert float(losses["semantic"]) == pytest.approx(0.5 * total / 3, abs=1e-5)
    logits = model(x, sub_labels, sub_mask)
    assert float(losses["recog"]) == pytest.approx(
        2.0 * float(nn.functional.cross_entropy(logits, y)), abs=1e-5
    )


def test_cached_table_gives_the_same_logits_as_encoding_every_slot_on_the_fly():
    model = tiny().eval()
    x, sub_labels, sub_mask = inputs(model)
    cached = model(x, sub_labels, sub_mask)
    assert model.labels._table is not None
    enc = model.labels.encoder
    enc.trim_context = False  # full 77-token context, one text at a time
    texts = TINY_LABEL_MAPS["sub_actions"]
    t_sub = torch.stack([torch.stack([enc([texts[int(j)]])[0] for j in row]) for row in sub_labels])
    mask = sub_mask.clone()
    mask[2, 0] = True  # the empty sample reads the single "none"
    on_the_fly, _ = model.classify(model.skeleton_tokens(x), t_sub, mask)
    torch.testing.assert_close(cached, on_the_fly, atol=1e-5, rtol=1e-5)


def test_training_path_encodes_distinct_labels_with_the_same_embeddings_as_the_table():
    model = tiny()
    sub_labels = torch.tensor([[1, 2, 0], [2, 2, 5]])
    model.train()
    train_emb, _ = model.embed_labels(sub_labels, torch.tensor([1, 0]))
    model.eval()
    eval_emb, _ = model.embed_labels(sub_labels, torch.tensor([1, 0]))
    torch.testing.assert_close(train_emb.detach(), eval_emb, atol=1e-6, rtol=1e-6)


@pytest.mark.parametrize("fusion", FUSIONS)
def test_every_fusion_ablation_builds_and_trains(fusion):
    model = tiny(fusion=fusion)
    x, sub_labels, sub_mask = inputs(model)
    logits, losses = model.forward_train(x, torch.tensor([0, 1, 2]), sub_labels, sub_mask)
    sum(losses.values()).backward()
    _, attn = model.eval().forward_with_attention(x, sub_labels, sub_mask)
    assert (attn is not None) == fusion.startswith("xattn")


def test_no_semantic_loss_and_no_text_retrieval_switches():
    no_sem = tiny(lambda_semantic=0.0)
    x, sub_labels, sub_mask = inputs(no_sem)
    _, losses = no_sem.forward_train(x, torch.tensor([0, 1, 2]), sub_labels, sub_mask)
    assert set(losses) == {"recog"} and no_sem.mlp2 is None
    onehot = tiny(text_source="onehot")
    assert onehot.labels.onehot.num_embeddings == len(TINY_LABEL_MAPS["sub_actions"]) + 4
    _, losses = onehot.forward_train(x, torch.tensor([0, 1, 2]), sub_labels, sub_mask)
    sum(losses.values()).backward()
    assert onehot.labels.onehot.weight.grad is not None


def test_frozen_text_encoder_and_sbert_choice():
    frozen = tiny(freeze_text=True)
    x, sub_labels, sub_mask = inputs(frozen)
    _, losses = frozen.forward_train(x, torch.tensor([0, 1, 2]), sub_labels, sub_mask)
    sum(losses.values()).backward()
    assert all(p.grad is None for p in frozen.labels.encoder.parameters())
    sbert = tiny(text_encoder="sbert")
    assert sbert.labels.output_dim == 384
    assert sbert(x, sub_labels, sub_mask).shape == (3, 4)


class TinyBackbone(SkeletonBackbone):
    """A local backbone: any SkeletonBackbone plugs into SASI through forward_features."""

    def __init__(self, num_classes: int = 4, in_channels: int = 3) -> None:
        super().__init__()
        self.num_classes, self.in_channels, self.feature_dim = num_classes, in_channels, 8
        self.conv = nn.Conv2d(in_channels, 8, kernel_size=1, stride=(2, 1))
        self.fc = nn.Linear(8, num_classes)

    def forward_features(self, x):
        n, c, t, v, m = x.shape
        f = self.conv(x.permute(0, 4, 1, 2, 3).reshape(n * m, c, t, v))
        return f.reshape(n, m, *f.shape[1:])


def test_any_backbone_plugs_in(monkeypatch):
    from sasi_zoo.models import registry

    monkeypatch.setitem(registry._MODEL_BUILDERS, "tiny_local", lambda **kw: TinyBackbone(**kw))
    model = create_model(
        "sasi",
        backbone="tiny_local",
        **{k: v for k, v in tiny_config("sasi").items() if k not in ("backbone", "backbone_args")},
    )
    x, sub_labels, sub_mask = model.example_inputs(2, 16)
    assert model(x, sub_labels, sub_mask).shape == (2, 4)


def test_bad_label_maps_are_explained():
    with pytest.raises(ValueError, match="needs label_maps"):
        tiny(label_maps=None)
    with pytest.raises(ValueError, match="num_classes"):
        tiny(num_classes=5)


def test_task_step_with_ground_truth_sub_actions():
    from sasi_zoo.tasks.sasi import SASITask

    cfg = tiny_config("sasi_ctrgcn")
    task = SASITask(
        model="sasi_ctrgcn",
        model_args={k: v for k, v in cfg.items() if k not in ("num_classes", "label_maps")},
        num_classes=4,
        in_channels=3,
        num_sub_actions=len(TINY_LABEL_MAPS["sub_actions"]),
        max_sub_actions=3,
        label_maps=TINY_LABEL_MAPS,
        sub_action_source="ground_truth",
        segmentation_accuracy=0.5,
    )
    x, sub_labels, sub_mask = task.net.example_inputs(2, 16)
    batch = {
        "x": x,
        "y": torch.tensor([0, 1]),
        "sub_labels": sub_labels,
        "sub_mask": sub_mask,
        "frame_labels": torch.zeros(2, 16, dtype=torch.long),
        "valid_len": torch.tensor([16, 16]),
        "sid": torch.tensor([5, 6]),
        "ratio": torch.ones(2),
    }
    logits, losses = task.shared_step(batch)
    assert logits.shape == (2, 4) and set(losses) == {"recog", "semantic"}
    # a missing segmenter may still come with a moved run's checkpoint (tests/test_hub.py): a warning, and
    # without such a checkpoint the first batch fails
    with pytest.warns(UserWarning, match="recipes/segmenter/fact.yaml"):
        missing = SASITask(
            model="sasi_ctrgcn",
            model_args=task.hparams.model_args,
            num_classes=4,
            num_sub_actions=6,
            label_maps=TINY_LABEL_MAPS,
            segmenter_checkpoint="nowhere.ckpt",
        )
    with pytest.raises(FileNotFoundError, match="recipes/segmenter/fact.yaml"):
        missing.shared_step(batch)
    with pytest.raises(ValueError, match="train_min_ratio"):  # uncut sub_labels would leak the future
        SASITask(
            model="sasi_ctrgcn",
            model_args=task.hparams.model_args,
            num_classes=4,
            num_sub_actions=6,
            label_maps=TINY_LABEL_MAPS,
            sub_action_source="ground_truth",
            train_min_ratio=0.5,
        )


def test_text_lr_ratio_puts_the_text_encoder_in_its_own_group():
    from sasi_zoo.tasks.sasi import SASITask

    cfg = tiny_config("sasi_ctrgcn")
    task = SASITask(
        model="sasi_ctrgcn",
        model_args={k: v for k, v in cfg.items() if k not in ("num_classes", "label_maps")},
        num_classes=4,
        num_sub_actions=len(TINY_LABEL_MAPS["sub_actions"]),
        label_maps=TINY_LABEL_MAPS,
        sub_action_source="ground_truth",
        lr=0.1,
        text_lr_ratio=0.5,
    )
    rest, text = task.param_groups()
    assert {id(p) for p in text["params"]} == {id(p) for p in task.net.labels.parameters()}
    assert text["lr"] == pytest.approx(0.05) and "lr" not in rest
    assert len(rest["params"]) + len(text["params"]) == len(list(task.parameters()))


# --- text_features: "pooled" (default) | "tokens" -----------------------------------------------------------


def test_pooled_default_is_unchanged():
    """Golden values computed with the code before ``text_features`` existed (commit d0a9262, same seeds);
    building with ``text_features="pooled"`` gives the same weights."""
    torch.manual_seed(0)
    explicit = create_model("sasi_ctrgcn", **tiny_config("sasi_ctrgcn"), text_features="pooled").state_dict()
    torch.manual_seed(0)
    model = create_model("sasi_ctrgcn", **tiny_config("sasi_ctrgcn"))
    state = model.state_dict()
    assert list(state) == list(explicit) and all(torch.equal(state[k], explicit[k]) for k in state)
    x, sub_labels, sub_mask = model.example_inputs(3, 16)
    torch.manual_seed(1)
    logits, losses = model.forward_train(x, torch.tensor([0, 1, 3]), sub_labels, sub_mask)
    expected = [-0.425951, 0.368678, -0.688581, 0.442486, -0.016251, 0.20015]
    assert logits.flatten()[:6].tolist() == pytest.approx(expected, abs=2e-5)
    assert float(losses["recog"]) == pytest.approx(1.443753, abs=2e-5)
    assert float(losses["semantic"]) == pytest.approx(0.793011, abs=2e-5)


@pytest.mark.parametrize("fusion", ["xattn_res", "mul_res"])
def test_token_features_train_and_mask_the_none_slots(fusion):
    model = tiny(text_features="tokens", num_frames=16, fusion=fusion)
    assert model.fusion.mlp1.stretch.weight.shape == (4, 77)  # context 77 -> T' = 16 / 4
    x, sub_labels, sub_mask = inputs(model)
    logits, losses = model.forward_train(x, torch.tensor([0, 3, 1]), sub_labels, sub_mask)
    assert logits.shape == (3, 4) and all(torch.isfinite(v) for v in losses.values())
    sum(losses.values()).backward()
    assert model.labels.encoder.tower.token_embedding.weight.grad.abs().sum() > 0
    assert model.fusion.mlp1.stretch.weight.grad.abs().sum() > 0 and model.mlp2[0].weight.grad is not None
    model.eval()
    other = sub_labels.clone()
    other[~sub_mask] = 3  # what a masked slot holds cannot matter
    with torch.no_grad():
        torch.testing.assert_close(model(x, other, sub_mask), model(x, sub_labels, sub_mask))
        _, attn = model.forward_with_attention(x, sub_labels, sub_mask)
    if fusion == "xattn_res":
        _, filled = model.fill_empty(sub_labels, sub_mask)  # the empty sample attends to "none"
        assert attn.shape == (3, 1, 4, 3) and attn[~filled[:, None, None, :].expand_as(attn)].sum() == 0


def test_token_features_with_sentence_bert():
    model = tiny(text_encoder="sbert", text_features="tokens", num_frames=16)
    x, sub_labels, sub_mask = inputs(model)
    _, losses = model.forward_train(x, torch.tensor([0, 3, 1]), sub_labels, sub_mask)
    sum(losses.values()).backward()
    assert model.labels.encoder.model.embeddings.word_embeddings.weight.grad.abs().sum() > 0
    with torch.no_grad():
        assert model.eval()(x, sub_labels, sub_mask).shape == (3, 4)


def test_token_features_need_num_frames_text_and_the_built_length():
    with pytest.raises(ValueError, match="needs num_frames"):
        tiny(text_features="tokens")
    with pytest.raises(ValueError, match="needs text_source='text'"):
        tiny(text_features="tokens", num_frames=16, text_source="onehot")
    with pytest.raises(ValueError, match="text_features must be one of"):
        tiny(text_features="words")
    model = tiny(text_features="tokens", num_frames=16).eval()
    x, sub_labels, sub_mask = model.example_inputs(batch_size=2, num_frames=32)
    with pytest.raises(ValueError, match="built for T'=4 backbone time steps but X\\^\\(N\\) has 8"):
        with torch.no_grad():
            model(x, sub_labels, sub_mask)
