"""Preparation: BABEL files + motion -> label maps and a ragged array of samples, cached.

Inputs are ``<root>/babel_v1.0_release/{train,val,test}.json`` and ``<motion_root>/<feat_p>``. BABEL
``val.json`` is our test split (BABEL's test labels are hidden); ``test.json`` is read and validated but never
used as a target. The class vocabularies come from ``train.json`` only; a ``val.json`` sequence whose
holistic class is not kept is dropped and counted, and its sub-actions unseen in training are removed from
``sub_labels`` with their frames set to ``IGNORE_INDEX`` (counted). Joints are centred on the first frame's
spine-mid joint (NTU joint 2, index 1; NTU/CTR-GCN practice; deviation from BABEL's per-frame centring,
which would erase global translation) and stored as float16 on the 30-fps grid, so one cache serves every
``num_frames``, observation ratio and OR policy.
"""

from __future__ import annotations

import os
import sys
import warnings
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from sasi_zoo.core.batch import IGNORE_INDEX, NONE_TEXT
from sasi_zoo.core.io import atomic_save_npz, atomic_write_json
from sasi_zoo.data.babel import BabelSequence, read_babel
from sasi_zoo.data.cache import cache_key, file_fingerprint, read_json
from sasi_zoo.data.labels import (
    TRANSITION,
    cached_embeddings,
    frequency_vocab,
    group_labels,
    label_text,
)
from sasi_zoo.data.motion import MotionError, load_motion
from sasi_zoo.data.problems import BabelDataError, ProblemLog
from sasi_zoo.data.samples import paint_frame_labels, time_to_frame

RELEASE_DIR = "babel_v1.0_release"
SPLIT_FILES = {"train": "train.json", "test": "val.json"}  # our split -> BABEL file
HIDDEN_FILE = "test.json"
SPLIT_CODES = {"train": 0, "test": 1}
CENTER_JOINT = 1


@dataclass
class PrepareConfig:
    """What the preparation depends on; all of it but ``skip_bad`` enters the cache key."""

    root: str
    motion_root: str | None = None
    label_level: str = "proc_label"
    num_classes: int | None = None
    min_count: int = 1
    merge_threshold: float | None = 0.8
    text_model: str = "all-MiniLM-L6-v2"
    max_sub_actions: int | None = None
    skip_bad: bool = False
    smplh_model: str | None = None

    @property
    def motion_dir(self) -> Path:
        return Path(self.motion_root) if self.motion_root else Path(self.root) / "motion"


@dataclass
class Prepared:
    """The cached result: arrays of the samples, label maps, summary and the problems found."""

    arrays: dict[str, np.ndarray]
    label_maps: dict[str, list[str]]
    summary: dict[str, Any]
    problems: list[str] = field(default_factory=list)
    cache_path: Path | None = None


@dataclass
class _Sample:
    sid: int
    split: int
    y: int
    joints: np.ndarray
    frame_labels: np.ndarray
    sub_ids: list[int]
    sub_start: list[int]


def _split_path(root: Path, name: str) -> Path:
    return root / RELEASE_DIR / name


def _read_splits(cfg: PrepareConfig, log: ProblemLog) -> dict[str, list[BabelSequence]]:
    root = Path(cfg.root)
    splits = {s: read_babel(_split_path(root, f), log=log) for s, f in SPLIT_FILES.items()}
    hidden = _split_path(root, HIDDEN_FILE)
    splits["hidden"] = read_babel(hidden, log=log) if hidden.is_file() else []
    seen: dict[int, str] = {}
    for name, seqs in splits.items():
        kept = []
        for seq in seqs:
            if seq.sid in seen:
                log.report("duplicate_sid", seq.source, seq.sid, f"sid also appears in {seen[seq.sid]}")
                continue
            seen[seq.sid] = seq.source
            if name != "hidden" and not seq.labeled:
                log.report("unknown_label", seq.source, seq.sid, "all labels are null in a labelled split")
                continue
            kept.append(seq)
        splits[name] = kept
    return splits


def _texts(
    seq: BabelSequence, level: str, log: ProblemLog
) -> tuple[str | None, list[tuple[str, float, float]]]:
    """Holistic text and the sub-action ``(text, start_t, end_t)`` of one sequence (transition removed)."""
    holistic = label_text(seq.seq_labels[0], level) if seq.seq_labels else None
    subs = []
    for lab in seq.frame_labels:
        text = label_text(lab, level)
        if text is None:
            log.note(f"frame labels without a {level} (skipped)")
        elif text == TRANSITION:
            log.note("transition segments removed from sub-actions")
        elif text == NONE_TEXT:
            log.note("frame labels reading 'none' (treated as no label)")
        else:
            subs.append((text, lab.start_t, lab.end_t))
    return holistic, subs


def _merge_map(
    cfg: PrepareConfig, texts: dict[str, list], counts: Counter, cache_dir: Path
) -> dict[str, str]:
    distinct = sorted(
        {t for split in texts.values() for h, subs in split if h for t in [h, *(s[0] for s in subs)]}
        - {TRANSITION}
    )
    if cfg.merge_threshold is None or len(distinct) < 2:
        return {t: t for t in distinct}
    emb_file = cache_dir / "embeddings" / f"{cache_key({'text_model': cfg.text_model})}.npz"
    emb = cached_embeddings(distinct, cfg.text_model, emb_file)
    return group_labels(distinct, emb, cfg.merge_threshold, counts)


def _progress(items: list, description: str, enabled: bool):
    if not enabled:
        return items
    from rich.console import Console
    from rich.progress import track

    return track(items, description=description, transient=True, console=Console(stderr=True))


def _build(cfg: PrepareConfig, cache_dir: Path, progress: bool) -> Prepared:
    log = ProblemLog(skip_bad=cfg.skip_bad)
    splits = _read_splits(cfg, log)
    texts = {name: [_texts(seq, cfg.label_level, log) for seq in splits[name]] for name in SPLIT_FILES}
    raw_counts = Counter(t for h, subs in texts["train"] for t in [h, *(s[0] for s in subs)] if t)
    merge = _merge_map(cfg, texts, raw_counts, cache_dir)
    action_counts = Counter(merge[h] for h, _ in texts["train"] if h and h != TRANSITION)
    # sequences without a holistic text are dropped below and their texts are not in ``merge``
    sub_counts = Counter(merge[s[0]] for h, subs in texts["train"] if h for s in subs)
    actions = frequency_vocab(action_counts, cfg.num_classes, cfg.min_count)
    sub_actions = [NONE_TEXT, *frequency_vocab(sub_counts, exclude=[NONE_TEXT])]
    action_idx = {a: i for i, a in enumerate(actions)}
    sub_idx = {s: i for i, s in enumerate(sub_actions)}

    samples: list[_Sample] = []
    jobs = [(name, seq, txt) for name in SPLIT_FILES for seq, txt in zip(splits[name], texts[name])]
    for name, seq, (holistic, subs) in _progress(jobs, "loading motion", progress):
        if holistic is None or holistic == TRANSITION or merge[holistic] not in action_idx:
            log.note(f"{name} sequences outside the kept holistic classes (dropped)")
            continue
        try:
            joints, _ = load_motion(cfg.motion_dir / seq.feat_p, cfg.smplh_model)
        except MotionError as e:
            log.report(e.kind, seq.source, seq.sid, str(e))
            continue
        n = len(joints)
        spans, ids, starts = [], [], []
        for text, start_t, end_t in subs:
            index = sub_idx.get(merge[text])
            start, end = min(time_to_frame(start_t), n - 1), min(time_to_frame(end_t), n)
            if index is None:
                log.note("test sub-actions unseen in training (frames ignored)")
                spans.append((start, end, IGNORE_INDEX))
                continue
            spans.append((start, end, index))
            ids.append(index)
            starts.append(start)
        samples.append(
            _Sample(
                seq.sid,
                SPLIT_CODES[name],
                action_idx[merge[holistic]],
                joints - joints[0, CENTER_JOINT],
                paint_frame_labels(n, spans),
                ids,
                starts,
            )
        )
    return _pack(cfg, samples, actions, sub_actions, merge, splits, log)


def _pack(
    cfg: PrepareConfig,
    samples: list[_Sample],
    actions: list[str],
    sub_actions: list[str],
    merge: dict[str, str],
    splits: dict[str, list[BabelSequence]],
    log: ProblemLog,
) -> Prepared:
    longest = max((len(s.sub_ids) for s in samples), default=0)
    width = cfg.max_sub_actions if cfg.max_sub_actions is not None else max(longest, 1)
    if longest > width:
        log.note(
            f"samples with more than max_sub_actions={width} sub-actions (truncated)",
            sum(len(s.sub_ids) > width for s in samples),
        )
    n = len(samples)
    sub_ids = np.zeros((n, width), dtype=np.int64)
    sub_start = np.full((n, width), np.iinfo(np.int32).max, dtype=np.int32)
    for i, s in enumerate(samples):
        k = min(len(s.sub_ids), width)
        sub_ids[i, :k], sub_start[i, :k] = s.sub_ids[:k], s.sub_start[:k]
    lengths = np.array([len(s.joints) for s in samples], dtype=np.int64)
    arrays = {
        "joints": (np.concatenate([s.joints for s in samples]) if n else np.zeros((0, 25, 3))).astype(
            np.float16
        ),
        "frame_labels": np.concatenate([s.frame_labels for s in samples]) if n else np.zeros(0, np.int16),
        "offsets": np.concatenate([[0], np.cumsum(lengths)]).astype(np.int64),
        "y": np.array([s.y for s in samples], dtype=np.int64),
        "sid": np.array([s.sid for s in samples], dtype=np.int64),
        "split": np.array([s.split for s in samples], dtype=np.int8),
        "sub_ids": sub_ids,
        "sub_start": sub_start,
    }
    groups: dict[str, list[str]] = {}
    for text, name in sorted(merge.items()):
        groups.setdefault(name, []).append(text)
    summary = {
        "sequences": {name: len(seqs) for name, seqs in splits.items()},
        "samples": {name: int((arrays["split"] == code).sum()) for name, code in SPLIT_CODES.items()},
        "frames_30fps": int(lengths.sum()),
        "seconds": round(float(lengths.sum()) / 30.0, 1),
        "distinct_texts": len(merge),
        "merged_groups": len(groups),
        "num_classes": len(actions),
        "num_sub_actions": len(sub_actions),
        "max_sub_actions": width,
        "longest_sub_actions": longest,
        "notes": dict(sorted(log.notes.items())),
        "problem_counts": dict(sorted(log.counts().items())),
        "label_groups": {k: v for k, v in groups.items() if len(v) > 1},
    }
    return Prepared(
        arrays, {"actions": actions, "sub_actions": sub_actions}, summary, [str(p) for p in log.problems]
    )


def _key_config(cfg: PrepareConfig) -> dict[str, Any]:
    root = Path(cfg.root)
    files = [file_fingerprint(_split_path(root, f)) for f in [*SPLIT_FILES.values(), HIDDEN_FILE]]
    motion = []
    for f in SPLIT_FILES.values():
        path = _split_path(root, f)
        try:
            records = read_json(path)
        except (OSError, ValueError):
            records = {}
        for rec in records.values() if isinstance(records, dict) else []:
            feat = rec.get("feat_p") if isinstance(rec, dict) else None
            if isinstance(feat, str):
                motion.append(file_fingerprint(cfg.motion_dir / feat)[1:])
    smplh = cfg.smplh_model or os.environ.get("SASI_ZOO_SMPLH_MODEL")
    return {
        **vars(cfg),
        "smplh_model": smplh,
        "skip_bad": None,  # one cache for both: problems are stored and raised on load unless skipped
        "files": files,
        "motion": cache_key({"m": motion}),
        "motion_dir": str(cfg.motion_dir.resolve()),
    }


def default_cache_dir(root: str | Path) -> Path:
    return Path(root) / ".sasi_cache"


def prepare(
    cfg: PrepareConfig, cache_dir: str | Path | None = None, progress: bool | None = None
) -> Prepared:
    """Prepared samples for ``cfg``: loaded from the cache when its key matches, else built and cached."""
    cache_root = Path(cache_dir) if cache_dir else default_cache_dir(cfg.root)
    folder = cache_root / cache_key(_key_config(cfg))
    if (folder / "meta.json").is_file():
        meta = read_json(folder / "meta.json")
        with np.load(folder / "samples.npz", allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
        out = Prepared(
            arrays, read_json(folder / "label_maps.json"), meta["summary"], meta["problems"], folder
        )
    else:
        progress = sys.stderr.isatty() if progress is None else progress
        out = _build(cfg, cache_root, progress)
        atomic_save_npz(folder / "samples.npz", **out.arrays)
        atomic_write_json(folder / "label_maps.json", out.label_maps)
        atomic_write_json(
            folder / "meta.json", {"config": vars(cfg), "summary": out.summary, "problems": out.problems}
        )
        out.cache_path = folder
    if out.problems:
        counts = ", ".join(f"{n} {k}" for k, n in out.summary["problem_counts"].items())
        if not cfg.skip_bad:
            raise BabelDataError(
                f"{out.problems[0]} ({len(out.problems)} bad sequence(s) in all: {counts}; run "
                "`python -m sasi_zoo data check` to list them, or pass skip_bad=True to skip them)"
            )
        warnings.warn(
            f"skipped {len(out.problems)} bad sequence(s) ({counts}); first: {out.problems[0]}", stacklevel=2
        )
    return out
