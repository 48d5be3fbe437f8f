"""Holistic and sub-action class sets: built from ``train.json``, with ``val.json`` mapped onto them.

Each vocabulary is merged on its own (:mod:`sasi_zoo.data.label_merging`) from the texts of the training
sequences only; a test text is mapped onto the training groups or is *unseen* (``None``). The rules for
unseen texts (``docs/data.md``): a test sequence whose holistic text is unseen is dropped and counted, an
unseen test sub-action is removed from ``sub_labels`` and its frames become ``IGNORE_INDEX`` (counted).
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from sasi_zoo.data.babel import BabelLabel
from sasi_zoo.data.cache import cache_key
from sasi_zoo.data.label_merging import TextEvidence, group_texts, map_texts
from sasi_zoo.data.labels import TRANSITION, cached_embeddings

LEVELS = ("actions", "sub_actions")


@dataclass
class SequenceTexts:
    """The label texts of one sequence: holistic ``(text, label)`` and sub-actions in temporal order."""

    holistic: tuple[str, BabelLabel] | None
    subs: list[tuple[str, BabelLabel]] = field(default_factory=list)

    @property
    def kept(self) -> bool:
        """False for a sequence that is dropped whatever the classes (no holistic text, "transition")."""
        return self.holistic is not None and self.holistic[0] != TRANSITION


def split_evidence(sequences: Sequence[SequenceTexts]) -> dict[str, TextEvidence]:
    """Per vocabulary (``"actions"``, ``"sub_actions"``) what the kept sequences of one split say."""
    out = {level: TextEvidence() for level in LEVELS}
    for seq in sequences:
        if not seq.kept:
            continue
        text, lab = seq.holistic
        out["actions"].add(text, lab.raw_label, lab.act_cat)
        for text, lab in seq.subs:
            out["sub_actions"].add(text, lab.raw_label, lab.act_cat)
        out["sub_actions"].add_order([t for t, _ in seq.subs])
    return out


def _level_map(
    train: TextEvidence,
    test: TextEvidence,
    threshold: float | None,
    method: str,
    text_model: str,
    cache_dir: Path,
) -> dict[str, str | None]:
    train_texts = sorted(train.counts)
    new = sorted(set(test.counts) - set(train_texts))
    if threshold is None:
        return {t: t for t in train_texts} | {t: None for t in new}
    emb_file = cache_dir / "embeddings" / f"{cache_key({'text_model': text_model})}.npz"
    emb = cached_embeddings(train_texts + new, text_model, emb_file)
    n = len(train_texts)
    groups = group_texts(train_texts, emb[:n], train, threshold, method)
    mapped = map_texts(new, emb[n:], test, groups, dict(zip(train_texts, emb[:n])), train, threshold, method)
    return groups | mapped


def class_maps(
    train: Sequence[SequenceTexts],
    test: Sequence[SequenceTexts],
    threshold: float | None,
    method: str,
    text_model: str,
    cache_dir: Path,
) -> tuple[dict[str, dict[str, str | None]], dict[str, Any]]:
    """``{level: {text: group name or None}}`` for every train and test text, and the summary of it."""
    ev_train, ev_test = split_evidence(train), split_evidence(test)
    maps = {
        level: _level_map(ev_train[level], ev_test[level], threshold, method, text_model, cache_dir)
        for level in LEVELS
    }
    summary: dict[str, Any] = {"method": method, "threshold": threshold}
    for level in LEVELS:
        m, tr, te = maps[level], ev_train[level].counts, ev_test[level].counts
        new = [t for t in te if t not in tr]
        summary[level] = {
            "train_texts": len(tr),
            "groups": len({m[t] for t in tr}),
            "test_texts": len(te),
            "test_texts_in_train": len(te) - len(new),
            "test_texts_mapped": sum(m[t] is not None for t in new),
            "test_texts_unseen": sum(m[t] is None for t in new),
            "test_occurrences_unseen": sum(te[t] for t in new if m[t] is None),
            "texts": {t: [tr.get(t, 0), te.get(t, 0), m[t]] for t in sorted(m)},
        }
    return maps, summary


def multi_member_groups(texts: dict[str, list]) -> dict[str, list[str]]:
    """Groups of more than one text, from a level summary's ``texts``."""
    groups: dict[str, list[str]] = {}
    for text, (_, _, name) in sorted(texts.items()):
        if name is not None:
            groups.setdefault(name, []).append(text)
    return {k: v for k, v in groups.items() if len(v) > 1}


def count_train(
    sequences: Sequence[SequenceTexts], maps: dict[str, dict[str, str | None]]
) -> tuple[Counter, Counter]:
    """Training occurrences per holistic group and per sub-action group."""
    kept = [s for s in sequences if s.kept]
    actions = Counter(maps["actions"][s.holistic[0]] for s in kept)
    subs = Counter(maps["sub_actions"][t] for s in kept for t, _ in s.subs)
    return actions, subs
