"""Label cleansing: label level, Sentence-BERT embeddings, average-linkage grouping, vocabularies."""

from __future__ import annotations

from collections import Counter

import numpy as np
import pytest

from sasi_zoo.data import labels as L
from sasi_zoo.data.babel import BabelLabel


def unit(deg: float) -> np.ndarray:
    return np.array([np.cos(np.radians(deg)), np.sin(np.radians(deg))], dtype=np.float32)


def test_normalize_and_label_level():
    assert L.normalize_label("  Walk   Forward ") == "walk forward"
    lab = BabelLabel("Walking Fwd", None, ("walk", "forward movement"), 0.0, 1.0)
    assert L.label_text(lab, "proc_label") == "walking fwd"  # raw_label when proc_label is null
    assert L.label_text(lab, "act_cat") == "walk"
    assert L.label_text(BabelLabel("x", "x", (), 0.0, 1.0), "act_cat") is None
    with pytest.raises(ValueError, match="label_level"):
        L.label_text(lab, "raw")


def test_average_linkage_does_not_chain():
    # cos(a,b)=cos 15deg=0.966, cos(b,c)=cos 20deg=0.940, cos(a,c)=cos 35deg=0.819, d orthogonal.
    # Threshold 0.9: a+b merge (distance 0.034); {a,b}-c average distance (0.181+0.060)/2 = 0.12 > 0.1,
    # so c stays alone (connected components would chain a-b-c).
    texts = ["a", "b", "c", "d"]
    emb = np.stack([unit(0), unit(15), unit(35), unit(90)])
    groups = L.group_labels(texts, emb, 0.9, Counter({"a": 2, "b": 5, "c": 9}))
    assert groups == {"a": "b", "b": "b", "c": "c", "d": "d"}
    # a lower threshold (distance 0.2) merges c too, named by the most frequent member
    assert set(L.group_labels(texts, emb, 0.8, Counter({"a": 2, "b": 5, "c": 9})).values()) == {"c", "d"}


def test_group_name_ties_shorter_then_alphabetical():
    emb = np.stack([unit(0), unit(1), unit(2)])
    assert set(L.group_labels(["walk on", "walky", "walks"], emb, 0.9).values()) == {"walks"}


def test_frequency_vocab():
    counts = Counter({"walk": 5, "run": 5, "jump": 2, "sit": 1, "transition": 9})
    assert L.frequency_vocab(counts, exclude=["transition"]) == ["run", "walk", "jump", "sit"]
    assert L.frequency_vocab(counts, num_classes=2, exclude=["transition"]) == ["run", "walk"]
    assert L.frequency_vocab(counts, min_count=2, exclude=["transition"]) == ["run", "walk", "jump"]


def test_sentence_embeddings_match_sentence_transformers():
    texts = ["walk forward", "walking forward", "throw a ball"]
    ours = L.encode_texts(texts)
    assert ours.shape == (3, 384) and ours.dtype == np.float32
    np.testing.assert_allclose(np.linalg.norm(ours, axis=1), 1.0, atol=1e-5)
    from sentence_transformers import SentenceTransformer

    ref = SentenceTransformer(L.resolve_text_model(L.DEFAULT_TEXT_MODEL), device="cpu").encode(
        texts, normalize_embeddings=True
    )
    np.testing.assert_allclose(ours, ref, atol=1e-4)
    groups = L.group_labels(texts, ours, 0.8, Counter({"walk forward": 3, "walking forward": 1}))
    assert groups["walking forward"] == "walk forward" and groups["throw a ball"] == "throw a ball"


def test_embedding_cache_is_reused(tmp_path, monkeypatch):
    calls = []

    def fake_encode(texts, model):
        calls.append(list(texts))
        return np.stack([unit(10.0 * len(t)) for t in texts])

    monkeypatch.setattr(L, "encode_texts", fake_encode)
    cache = tmp_path / "emb.npz"
    first = L.cached_embeddings(["walk", "run"], "m", cache)
    again = L.cached_embeddings(["run", "walk", "hop"], "m", cache)
    assert calls == [["run", "walk"], ["hop"]]
    np.testing.assert_array_equal(again[:2], first[::-1])
    assert L.cached_embeddings(["hop"], "m", cache).shape == (1, 2) and len(calls) == 2


def test_resolve_text_model(tmp_path):
    assert L.resolve_text_model("all-MiniLM-L6-v2").endswith("model")
    assert L.resolve_text_model("all-mpnet-base-v2") == "sentence-transformers/all-mpnet-base-v2"
    assert L.resolve_text_model(str(tmp_path)) == str(tmp_path)


def test_opposite_directions_are_never_merged():
    # Hand-made embeddings: all four texts are nearly identical (cosine ~0.99), so only the
    # cannot-link rule can keep the mirrored actions apart.
    texts = ["turn left", "turn right", "turning left", "turn around"]
    base = np.ones(4) / 2.0
    emb = np.stack([base + 0.01 * np.eye(4)[i] for i in range(4)])
    emb /= np.linalg.norm(emb, axis=1, keepdims=True)
    groups = L.group_labels(texts, emb, threshold=0.8)
    assert groups["turn left"] == groups["turning left"]
    assert groups["turn left"] != groups["turn right"]
    # Without the rule, the same embeddings put all four texts in one group.
    assert len(set(L.group_labels(["turn around", "turning left"], emb[[3, 2]], threshold=0.8).values())) == 1


def test_opposite_direction_rule():
    assert L.opposite_directions("turn left", "turn right")
    assert L.opposite_directions("walk forwards", "walks backwards")
    assert not L.opposite_directions("turn left", "turning left")
    assert not L.opposite_directions("walk", "walk backward")  # no opposite word on the other side
    assert not L.opposite_directions("look left and right", "look right")
