"""Label cleansing: label level, embeddings, merging with BABEL evidence, train-only class sets."""

from __future__ import annotations

from collections import Counter

import numpy as np
import pytest

from sasi_zoo.data import label_merging as M
from sasi_zoo.data import labels as L
from sasi_zoo.data.babel import BabelLabel
from sasi_zoo.data.label_sets import SequenceTexts, class_maps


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
    ev = evidence({"a": 2, "b": 5, "c": 9, "d": 1})
    for method in M.MERGE_METHODS:
        assert M.group_texts(texts, emb, ev, 0.9, method) == {"a": "b", "b": "b", "c": "c", "d": "d"}
        # a lower threshold (distance 0.2) merges c too, named by the most frequent member
        assert set(M.group_texts(texts, emb, ev, 0.8, method).values()) == {"c", "d"}


def test_group_name_ties_shorter_then_alphabetical():
    emb = np.stack([unit(0), unit(1), unit(2)])
    texts = ["walk on", "walky", "walks"]
    assert set(M.group_texts(texts, emb, evidence(dict.fromkeys(texts, 1)), 0.9, "evidence").values()) == {
        "walks"
    }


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
    ev = evidence({"walk forward": 3, "walking forward": 1, "throw a ball": 1})
    groups = M.group_texts(texts, ours, ev, 0.8, "evidence")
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


def test_opposite_direction_rule():
    assert M.opposite_directions("turn left", "turn right")
    assert M.opposite_directions("walk forwards", "walks backwards")
    assert M.opposite_directions("raise both arms", "raise right arm")  # laterality
    assert not M.opposite_directions("turn left", "turning left")
    assert not M.opposite_directions("walk", "walk backward")  # no opposite word on the other side
    assert not M.opposite_directions("look left and right", "look right")


def evidence(counts, raws=None, cats=None, order=None) -> M.TextEvidence:
    """``counts[text]`` occurrences; raw labels cycle through ``raws[text]`` (default: the text)."""
    ev = M.TextEvidence()
    for text, n in counts.items():
        variants = (raws or {}).get(text, [text])
        for k in range(n):
            ev.add(text, variants[k % len(variants)], (cats or {}).get(text, ()))
    ev.order.update(order or {})
    return ev


def near(n: int) -> np.ndarray:
    """``n`` unit vectors with pairwise cosine 0.9999: only evidence can keep them apart."""
    emb = np.ones((n, n)) + 0.01 * np.eye(n)
    return (emb / np.linalg.norm(emb, axis=1, keepdims=True)).astype(np.float32)


def test_raw_label_evidence_merges_a_paraphrase_pair():
    # orthogonal embeddings: nothing but the shared raw label "walking forward" links the two texts
    texts = ["stroll ahead", "throw", "walk forward"]
    ev = evidence(
        {"walk forward": 3, "stroll ahead": 1, "throw": 2},
        raws={"walk forward": ["walk forward", "walking forward"], "stroll ahead": ["walking forward"]},
    )
    emb = np.eye(3, dtype=np.float32)
    assert M.group_texts(texts, emb, ev, 0.5, "evidence") == {
        "stroll ahead": "walk forward",
        "throw": "throw",
        "walk forward": "walk forward",
    }
    assert M.group_texts(texts, emb, ev, 0.5, "embedding")["stroll ahead"] == "stroll ahead"


def test_spelling_variants_are_one_class():
    texts = ["sit ups", "sit-ups", "situps", "squat"]
    ev = evidence({"sit ups": 1, "sit-ups": 4, "situps": 1, "squat": 1})
    groups = M.group_texts(texts, np.eye(4, dtype=np.float32), ev, 0.9, "evidence")
    assert groups == {"sit ups": "sit-ups", "sit-ups": "sit-ups", "situps": "sit-ups", "squat": "squat"}


@pytest.mark.parametrize("method", M.MERGE_METHODS)
def test_mirrored_actions_never_merge(method):
    texts = ["raise both arms", "raise right arm", "turn left", "turn right", "turning left"]
    cats = dict.fromkeys(texts, ("move",))
    groups = M.group_texts(texts, near(5), evidence(dict.fromkeys(texts, 1), cats=cats), 0.5, method)
    assert groups["turn left"] == groups["turning left"]
    assert groups["turn left"] != groups["turn right"]
    assert groups["raise both arms"] != groups["raise right arm"]
    # the same embeddings without opposite words: one group
    plain = ["turn around", "turning"]
    assert (
        len(set(M.group_texts(plain, near(2), evidence(dict.fromkeys(plain, 1)), 0.5, method).values())) == 1
    )


def test_a_different_act_cat_is_a_cannot_link():
    texts = ["jog", "run slowly"]
    split = evidence({"jog": 2, "run slowly": 1}, cats={"jog": ("jog",), "run slowly": ("run",)})
    assert M.group_texts(texts, near(2), split, 0.5, "evidence") == {"jog": "jog", "run slowly": "run slowly"}
    assert set(M.group_texts(texts, near(2), split, 0.5, "embedding").values()) == {"jog"}
    same = evidence({"jog": 2, "run slowly": 1}, cats={"jog": ("run", "jog"), "run slowly": ("jog", "run")})
    assert set(M.group_texts(texts, near(2), same, 0.5, "evidence").values()) == {"jog"}
    unknown = evidence({"jog": 2, "run slowly": 1}, cats={"jog": ("jog",)})  # no category: no constraint
    assert set(M.group_texts(texts, near(2), unknown, 0.5, "evidence").values()) == {"jog"}


def test_one_way_temporal_order_is_a_cannot_link():
    # one-sided binomial p-values: 7-0: 1/128 = 0.0078; 6-0: 1/64; 10-2: 79/4096 = 0.019; 12-1: 14/8192
    assert M.order_asymmetric(7, 0) and M.order_asymmetric(0, 7) and M.order_asymmetric(12, 1)
    assert not M.order_asymmetric(6, 0) and not M.order_asymmetric(10, 2) and not M.order_asymmetric(5, 5)
    texts = ["sit down", "stay seated"]
    counts = {"sit down": 9, "stay seated": 8}
    one_way = evidence(counts, order={("sit down", "stay seated"): 8})
    assert len(set(M.group_texts(texts, near(2), one_way, 0.5, "evidence").values())) == 2
    both_ways = evidence(counts, order={("sit down", "stay seated"): 4, ("stay seated", "sit down"): 4})
    assert set(M.group_texts(texts, near(2), both_ways, 0.5, "evidence").values()) == {"sit down"}


@pytest.mark.parametrize("method", M.MERGE_METHODS)
def test_test_texts_map_to_the_nearest_train_group_or_are_unseen(method):
    train = {"turn left": "turn left", "walk": "walk", "wave": "wave"}
    train_emb = {"walk": unit(0), "wave": unit(90), "turn left": unit(180)}
    train_ev = evidence({"walk": 3, "wave": 2, "turn left": 1}, raws={"walk": ["walk", "walking"]})
    new = ["walking slowly", "hop", "turn right", "stroll"]
    # cosines: walking slowly -> walk 0.940; hop -> walk 0.643, wave 0.766; turn right -> turn left 1.0
    emb = np.stack([unit(20), unit(50), unit(180), unit(-90)])
    ev = evidence(dict.fromkeys(new, 1), raws={"stroll": ["walking"]})
    got = M.map_texts(new, emb, ev, train, train_emb, train_ev, 0.8, method)
    assert got["walking slowly"] == "walk" and got["hop"] is None and got["turn right"] is None
    assert got["stroll"] == ("walk" if method == "evidence" else None)  # shares the raw label "walking"
    assert M.map_texts(["hop"], emb[[1]], ev, train, train_emb, train_ev, 0.7, method) == {"hop": "wave"}


def seqs(*texts: str) -> list[SequenceTexts]:
    return [SequenceTexts((t, BabelLabel(t, t, ("x",), 0.0, 1.0))) for t in texts]


def test_train_texts_alone_decide_the_class_set(tmp_path, monkeypatch):
    # cos(a, b) = cos 50deg = 0.643; "bridge" (25deg) is 0.906 from both. Clustered together at 0.7, the
    # average distance of {a, bridge} to b is (0.357 + 0.094) / 2 = 0.226 < 0.3: the test text would join
    # the two training classes. Built from train.json only, a and b stay two classes.
    angles = {"a": 0.0, "b": 50.0, "bridge": 25.0, "far": 140.0}
    monkeypatch.setattr(L, "encode_texts", lambda texts, model: np.stack([unit(angles[t]) for t in texts]))
    ev = evidence({"a": 1, "b": 1, "bridge": 5})
    joint = M.group_texts(["a", "b", "bridge"], np.stack([unit(0), unit(50), unit(25)]), ev, 0.7, "evidence")
    assert len(set(joint.values())) == 1
    maps, summary = class_maps(
        seqs("a", "b", "a"), seqs(*["bridge"] * 5, "far", "a"), 0.7, "evidence", "fake", tmp_path
    )
    assert maps["actions"] == {"a": "a", "b": "b", "bridge": "a", "far": None}  # tie: first name
    s = summary["actions"]
    assert (s["train_texts"], s["groups"], s["test_texts"], s["test_texts_in_train"]) == (2, 2, 3, 1)
    assert (s["test_texts_mapped"], s["test_texts_unseen"], s["test_occurrences_unseen"]) == (1, 1, 1)
    assert s["texts"]["bridge"] == [0, 5, "a"] and s["texts"]["a"] == [2, 1, "a"]
    off, _ = class_maps(seqs("a", "b"), seqs("bridge"), None, "evidence", "fake", tmp_path)
    assert off["actions"] == {"a": "a", "b": "b", "bridge": None}  # no merging: every new text is unseen
