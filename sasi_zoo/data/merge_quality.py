"""How well label merging recovers known classes: purity, groups against classes, adjusted Rand index.

Pure functions over label occurrences (each text weighted by how often it occurs), used by ``data check``
on the synthetic benchmark, whose generator knows the canonical class of every text it writes
(:func:`sasi_zoo.data.synthetic.labels.text_classes`).

* purity: share of occurrences whose group's most frequent true class is their own;
* groups / classes: distinct groups and distinct true classes among the occurrences;
* ARI: the adjusted Rand index of Hubert and Arabie (1985) between groups and true classes over the
  occurrences (1: identical partitions, about 0: chance).
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Hashable, Sequence
from math import comb
from typing import Any


def merge_scores(
    truth: Sequence[Hashable], groups: Sequence[Hashable], weights: Sequence[int]
) -> dict[str, Any]:
    """Purity, number of groups and of classes, and ARI of ``groups`` against ``truth`` (per text)."""
    if not len(truth) == len(groups) == len(weights):
        raise ValueError("truth, groups and weights must have one entry per text")
    cells: Counter = Counter()
    for t, g, w in zip(truth, groups, weights):
        cells[(g, t)] += int(w)
    by_group: dict[Hashable, Counter] = {}
    for (g, t), n in cells.items():
        by_group.setdefault(g, Counter())[t] += n
    rows, cols = Counter(), Counter()
    for (g, t), n in cells.items():
        rows[g] += n
        cols[t] += n
    total = sum(rows.values())
    pairs = sum(comb(n, 2) for n in cells.values())
    row_pairs, col_pairs = sum(comb(n, 2) for n in rows.values()), sum(comb(n, 2) for n in cols.values())
    expected = row_pairs * col_pairs / comb(total, 2) if total > 1 else 0.0
    span = 0.5 * (row_pairs + col_pairs) - expected
    return {
        "purity": sum(max(c.values()) for c in by_group.values()) / total if total else 1.0,
        "groups": len(rows),
        "classes": len(cols),
        "ari": (pairs - expected) / span if span else 1.0,
        "occurrences": total,
    }


def level_quality(texts: dict[str, list], truth: dict[str, str]) -> dict[str, Any]:
    """Scores of one vocabulary from a ``label_merging`` summary (``texts``: text -> [train count, test
    count, group]) against ``truth`` (text -> class): the training class set, and how the test texts that
    are not training texts were mapped (``test_new_correct``: mapped onto a group whose training majority
    is their class)."""
    train = [(t, n, g) for t, (n, _, g) in texts.items() if n > 0]
    unknown = sorted(t for t, _, _ in train if t not in truth)
    if unknown:
        raise ValueError(f"no ground-truth class for {len(unknown)} text(s), e.g. {unknown[0]!r}")
    out = merge_scores([truth[t] for t, _, _ in train], [g for _, _, g in train], [n for _, n, _ in train])
    majority: dict[str, Counter] = {}
    for t, n, g in train:
        majority.setdefault(g, Counter())[truth[t]] += n
    new = [(t, m, g) for t, (n, m, g) in texts.items() if n == 0 and m > 0]
    out["test_new_occurrences"] = sum(m for _, m, _ in new)
    out["test_new_correct"] = sum(
        m for t, m, g in new if g in majority and majority[g].most_common(1)[0][0] == truth.get(t)
    )
    return out
