"""Token-level text features (SASI ``text_features="tokens"``): CLIP and Sentence-BERT token features, their
masks, their pooling back to the embedding, padding invariance, and the label cache's token table."""

from __future__ import annotations

import pytest
import torch

from sasi_zoo.models.text.cache import LabelEmbedder
from sasi_zoo.models.text.clip_text import ClipTextEncoder
from sasi_zoo.models.text.sbert_text import SbertTextEncoder

TEXTS = ["none", "walk", "sit down on a chair very slowly", "raise the right arm"]


def tiny_clip(**kw) -> ClipTextEncoder:
    torch.manual_seed(0)
    return ClipTextEncoder(config={"width": 16, "layers": 2, "heads": 2}, **kw).eval()


@pytest.fixture(scope="module")
def sbert() -> SbertTextEncoder:
    return SbertTextEncoder().eval()


def test_clip_token_features_end_at_the_eot_whose_feature_is_the_embedding():
    enc = tiny_clip()
    tokens = enc.tokenize(TEXTS)
    with torch.no_grad():
        feats, mask = enc.encode_tokens(tokens)
        pooled = enc.encode(tokens)
    ids = tokens["tokens"]
    assert feats.shape == (4, ids.shape[1], 16) and mask.dtype == torch.bool
    for i in range(4):  # real = SOT .. EOT (49407), nothing after
        eot = ids[i].tolist().index(49407)
        assert mask[i].tolist() == [True] * (eot + 1) + [False] * (ids.shape[1] - eot - 1)
        torch.testing.assert_close(feats[i, eot], pooled[i], atol=1e-6, rtol=1e-5)
    torch.testing.assert_close(enc.pool(feats, mask), pooled, atol=1e-6, rtol=1e-5)


def test_clip_real_token_features_do_not_depend_on_padding():
    enc = tiny_clip()
    full = tiny_clip(trim_context=False)  # the same weights, padded to 77
    with torch.no_grad():
        short, mask = enc.encode_tokens(enc.tokenize(TEXTS))
        long, long_mask = full.encode_tokens(full.tokenize(TEXTS))
    assert long.shape[1] == 77 and long_mask[:, short.shape[1] :].sum() == 0
    torch.testing.assert_close(long[:, : short.shape[1]][mask], short[mask], atol=1e-6, rtol=1e-5)


def test_sbert_token_features_pool_to_the_embedding_and_ignore_padding(sbert):
    tokens = sbert.tokenize(TEXTS)
    with torch.no_grad():
        feats, mask = sbert.encode_tokens(tokens)
        alone, alone_mask = sbert.encode_tokens(sbert.tokenize(["walk"]))
        pooled = sbert.encode(tokens)
    assert feats.shape[-1] == 384 and mask.tolist()[1][:4] == [True, True, True, False]  # [CLS] walk [SEP]
    torch.testing.assert_close(sbert.pool(feats, mask), pooled)
    torch.testing.assert_close(feats[1][mask[1]], alone[0][alone_mask[0]], atol=1e-5, rtol=1e-5)


@pytest.mark.parametrize("kind", ["clip", "sbert"])
def test_token_table_equals_the_training_path(kind, sbert):
    enc = tiny_clip() if kind == "clip" else sbert
    bank = LabelEmbedder(enc, TEXTS)
    labels = torch.tensor([[1, 3], [0, 1]])
    bank.eval()
    feats, mask = bank.token_features(labels)
    s = feats.shape[-2]
    assert feats.shape[:2] == (2, 2) and mask.shape == (2, 2, s)
    bank.train()  # sbert: dropout; compare on the mask only, in eval mode of the encoder itself
    enc.eval()
    train_feats, train_mask = bank.token_features(labels)
    assert bank._token_table is None  # a training call drops the table
    k = train_feats.shape[-2]  # the longest label of the call (<= the vocabulary's)
    assert torch.equal(train_mask, mask[..., :k]) and not mask[..., k:].any()
    torch.testing.assert_close(train_feats.detach(), feats[..., :k, :], atol=1e-5, rtol=1e-5)
    with pytest.raises(IndexError, match="out of range"):
        bank.token_features(torch.tensor([4]))


def test_a_label_longer_than_the_context_is_refused_by_name(sbert, monkeypatch):
    monkeypatch.setattr(sbert, "context_length", 4)  # CLIP's tokenizer cuts at its context; BERT's does not
    bank = LabelEmbedder(sbert, TEXTS).eval()
    with pytest.raises(ValueError, match="'sit down on a chair very slowly' has 9 tokens, more than the"):
        bank.token_features(torch.tensor([0]))
    with pytest.raises(ValueError, match="text_source='text'"):
        LabelEmbedder(tiny_clip(), TEXTS, source="onehot").token_features(torch.tensor([0]))
