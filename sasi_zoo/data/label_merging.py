"""Label merging: the class set of one vocabulary from the training texts, and test texts mapped onto it.

The SASI paper ("Dataset Cleansing") merges BABEL's redundant labels "following TEMOS" by the cosine
similarity of Sentence-BERT embeddings and gives no threshold nor grouping rule
(``shared/research/fact_babel.md`` D). Our documented rules (``docs/data.md``, "Label processing"):

* The class set is built from the **training split only**, separately for holistic and for sub-action
  texts. Test texts never shape it: each is mapped onto it (:func:`map_texts`) or reported unseen.
* ``merge_method="evidence"`` (default) uses what BABEL itself says besides embeddings:

  - must-link: texts that share a raw label (``raw_label`` -> ``proc_label``: all raw labels of one
    ``proc_label`` are one class, and a raw label written under two ``proc_label`` s joins them), and
    spelling variants (equal once everything but letters is removed: "sit-ups" / "sit ups");
  - cannot-link: mirrored actions (opposite direction or laterality words, :data:`OPPOSITE_WORDS`);
    texts whose ``act_cat`` sets differ (BABEL's curated categories; texts without a category are not
    constrained); and, for sub-actions, pairs that follow each other in the training sequences in one
    order much more often than in the other (one-sided binomial test, p < :data:`ORDER_ALPHA`): an
    annotator who labels "sit down" and then "stay seated" marks two different actions, while two
    paraphrases of one action that meet in a sequence (a repeated action) come in either order.
    Cannot-links only ever split;
  - the remaining pairs merge by **average-linkage** clustering on cosine distance cut at
    ``1 - threshold`` (every merged pair of groups has mean cosine >= threshold; unlike connected
    components it does not chain "walk" -> "walk back" -> "run back").

* ``merge_method="embedding"``: the embedding-only rule of the founding code (average linkage at the
  threshold and the mirrored-action cannot-link only), kept for comparison.

A group is named by its most frequent training member (ties: the shorter, then alphabetical text).
Sentence embeddings barely see direction (all-MiniLM-L6-v2: "turn left" vs "turn right" 0.886, "raise
both arms" vs "raise right arm" 0.831, above true paraphrases such as "run" vs "sprint" 0.368), which is
why no threshold alone keeps mirrored actions apart.
"""

from __future__ import annotations

import math
import re
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

MERGE_METHODS = ("evidence", "embedding")
ORDER_ALPHA = 0.01
OPPOSITE_WORDS: tuple[tuple[str, str], ...] = (
    ("left", "right"),
    ("left", "both"),
    ("right", "both"),
    ("forward", "backward"),
    ("forwards", "backwards"),
    ("front", "back"),
    ("up", "down"),
    ("clockwise", "counterclockwise"),
    ("clockwise", "anticlockwise"),
)
_CANNOT_LINK = 1e6  # a distance no average over fewer than ~10^5 pairs can bring below a threshold
_WORD = re.compile(r"[a-z]+")
_NOT_LETTER = re.compile(r"[^a-z]+")


@dataclass
class TextEvidence:
    """What the annotations of one vocabulary say about its texts (one instance per split and level)."""

    counts: Counter = field(default_factory=Counter)  # text -> occurrences
    raws: dict[str, set[str]] = field(default_factory=dict)  # text -> lower-cased raw labels
    cats: dict[str, Counter] = field(default_factory=dict)  # text -> Counter of act_cat sets
    order: Counter = field(default_factory=Counter)  # (a, b) -> times a directly precedes b

    def add(self, text: str, raw: str | None, act_cat: Sequence[str]) -> None:
        self.counts[text] += 1
        self.raws.setdefault(text, set()).add(" ".join((raw or text).lower().split()))
        self.cats.setdefault(text, Counter())[frozenset(act_cat)] += 1

    def add_order(self, texts: Sequence[str]) -> None:
        """The texts of one sequence in temporal order."""
        self.order.update((a, b) for a, b in zip(texts, texts[1:]) if a != b)

    def category(self, text: str) -> frozenset[str]:
        """The most frequent ``act_cat`` set of ``text`` (empty when unknown)."""
        cats = self.cats.get(text)
        return min(cats, key=lambda c: (-cats[c], sorted(c))) if cats else frozenset()


def opposite_matrix(texts: Sequence[str]) -> np.ndarray:
    """``(n, n)`` bool: texts ``i`` and ``j`` use opposite direction or laterality words."""
    words = [set(_WORD.findall(t.lower())) for t in texts]
    out = np.zeros((len(texts), len(texts)), dtype=bool)
    for x, y in OPPOSITE_WORDS:
        has_x = np.array([x in w for w in words])
        has_y = np.array([y in w for w in words])
        only_x, only_y = has_x & ~has_y, has_y & ~has_x
        out |= (only_x[:, None] & only_y[None, :]) | (only_y[:, None] & only_x[None, :])
    return out


def opposite_directions(a: str, b: str) -> bool:
    """True when one text has a direction word whose opposite only the other text has."""
    return bool(opposite_matrix([a, b])[0, 1])


def order_asymmetric(ab: int, ba: int, alpha: float = ORDER_ALPHA) -> bool:
    """One-sided binomial test that ``a -> b`` and ``b -> a`` are not equally likely (p < ``alpha``)."""
    n, k = ab + ba, max(ab, ba)
    return n > 0 and sum(math.comb(n, i) for i in range(k, n + 1)) / 2.0**n < alpha


def cannot_link(texts: Sequence[str], evidence: TextEvidence, method: str) -> np.ndarray:
    """``(n, n)`` bool matrix of the pairs that must stay apart (see the module docstring)."""
    out = opposite_matrix(texts)
    if method == "embedding":
        return out
    cats = [evidence.category(t) for t in texts]
    ids = {c: k for k, c in enumerate(sorted(set(cats), key=sorted))}
    cid = np.array([ids[c] for c in cats])
    known = np.array([bool(c) for c in cats])
    out |= (cid[:, None] != cid[None, :]) & known[:, None] & known[None, :]
    index = {t: i for i, t in enumerate(texts)}
    for (a, b), ab in evidence.order.items():
        if a in index and b in index and order_asymmetric(ab, evidence.order[(b, a)]):
            out[index[a], index[b]] = out[index[b], index[a]] = True
    return out


def _link_keys(text: str, evidence: TextEvidence) -> set[str]:
    """Must-link keys of a text: its spelling key (letters only) and its raw labels."""
    return {f"spell:{_NOT_LETTER.sub('', text.lower())}", *(f"raw:{r}" for r in evidence.raws.get(text, ()))}


def must_link_components(texts: Sequence[str], evidence: TextEvidence) -> list[int]:
    """Component index of each text under the must-links (shared raw label, spelling variant)."""
    parent = list(range(len(texts)))

    def find(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    first: dict[str, int] = {}
    for i, text in enumerate(texts):
        for key in _link_keys(text, evidence):
            if key in first:
                parent[find(i)] = find(first[key])
            else:
                first[key] = i
    return [find(i) for i in range(len(texts))]


def _check_method(method: str) -> None:
    if method not in MERGE_METHODS:
        raise ValueError(f"merge_method must be one of {MERGE_METHODS}, got {method!r}")


def _name(members: list[str], counts: Counter) -> str:
    return min(members, key=lambda t: (-counts.get(t, 0), len(t), t))


def group_texts(
    texts: Sequence[str], embeddings: np.ndarray, evidence: TextEvidence, threshold: float, method: str
) -> dict[str, str]:
    """Map every training text to its group name (``embeddings``: L2-normalised rows of ``texts``)."""
    _check_method(method)
    texts = list(texts)
    if not texts:
        return {}
    comp = must_link_components(texts, evidence) if method == "evidence" else list(range(len(texts)))
    nodes = sorted(set(comp))
    node_of = {c: k for k, c in enumerate(nodes)}
    node = np.array([node_of[c] for c in comp])
    groups = np.arange(len(nodes)) + 1
    if len(nodes) > 1:
        from scipy.cluster.hierarchy import fcluster, linkage
        from scipy.spatial.distance import squareform

        order = np.argsort(node, kind="stable")  # texts of one node contiguous, nodes in order
        starts = np.searchsorted(node[order], np.arange(len(nodes)))
        vec = np.add.reduceat(embeddings.astype(np.float64)[order], starts, axis=0)
        vec /= np.linalg.norm(vec, axis=1, keepdims=True).clip(1e-12)
        dist = np.clip(1.0 - vec @ vec.T, 0.0, 2.0)
        blocked = cannot_link([texts[i] for i in order], evidence, method)
        blocked = np.logical_or.reduceat(np.logical_or.reduceat(blocked, starts, axis=0), starts, axis=1)
        dist[blocked] = _CANNOT_LINK
        np.fill_diagonal(dist, 0.0)
        z = linkage(squareform(dist, checks=False), method="average")
        groups = fcluster(z, t=1.0 - threshold, criterion="distance")
    by_group: dict[int, list[str]] = {}
    for text, c in zip(texts, comp):
        by_group.setdefault(int(groups[node_of[c]]), []).append(text)
    return {t: _name(members, evidence.counts) for members in by_group.values() for t in members}


def map_texts(
    texts: Sequence[str],
    embeddings: np.ndarray,
    evidence: TextEvidence,
    train: dict[str, str],
    train_embeddings: dict[str, np.ndarray],
    train_evidence: TextEvidence,
    threshold: float,
    method: str,
) -> dict[str, str | None]:
    """Each (test) text's training group: its own when it is a training text; else the group of a training
    text it must-links with; else the group of highest mean cosine that is at least ``threshold`` and has
    no cannot-link to it (mirrored words, a different ``act_cat`` set); else None (unseen)."""
    _check_method(method)
    names = sorted(set(train.values()))
    members = {n: [t for t in sorted(train) if train[t] == n] for n in names}
    linked_by: dict[str, str] = {}
    for t in sorted(train, reverse=True):  # the alphabetically first training text wins a shared key
        linked_by.update(dict.fromkeys(_link_keys(t, train_evidence), t))
    out: dict[str, str | None] = {}
    for text, vec in zip(texts, embeddings):
        if text in train:
            out[text] = train[text]
            continue
        linked = sorted(linked_by[k] for k in _link_keys(text, evidence) if k in linked_by)
        if method == "evidence" and linked:
            out[text] = train[linked[0]]
            continue
        pool = TextEvidence(cats={**train_evidence.cats, text: evidence.cats.get(text, Counter())})
        scored = []
        for name in names:
            group = members[name]
            if not cannot_link([text, *group], pool, method)[0, 1:].any():
                scored.append((-float(np.mean([vec @ train_embeddings[t] for t in group])), name))
        best = min(scored, default=None)  # highest mean cosine; ties: the first name alphabetically
        out[text] = best[1] if best is not None and -best[0] >= threshold else None
    return out
