"""Preparation: BABEL files + motion -> label maps and a ragged array of samples, cached.

Inputs are ``<root>/babel_v1.0_release/{train,val,test}.json`` and ``<motion_root>/<feat_p>``. BABEL
``val.json`` is our test split (BABEL's test labels are hidden); ``test.json`` is read and validated but never
used as a target. The class vocabularies come from ``train.json`` only (:mod:`sasi_zoo.data.label_sets`);
a ``val.json`` sequence whose holistic text is unseen in training or whose class is not kept is dropped and
counted, and its sub-actions unseen in training are removed from ``sub_labels`` with their frames set to
``IGNORE_INDEX`` (counted). A sequence without ``frame_ann`` has no sub-actions and all its frames are
``IGNORE_INDEX`` (:func:`sequence_texts`). Joints are centred on the first frame's
spine-mid joint (NTU joint 2, index 1; NTU/CTR-GCN practice; deviation from BABEL's per-frame centring,
which would erase global translation) and stored as float16 on the 30-fps grid, so one cache serves every
``num_frames``, observation ratio and OR policy (the motion loader bounds coordinates to
``MAX_ABS_COORD`` metres, so float16 cannot overflow). A ``dur`` that disagrees with the motion's length by
more than ``max(DUR_TOLERANCE_S, DUR_TOLERANCE_FRACTION * dur)`` is a ``duration_mismatch`` problem: the
labels would not line up with the motion.
"""

from __future__ import annotations

import os
import sys
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from sasi_zoo.core.batch import IGNORE_INDEX, NONE_TEXT
from sasi_zoo.core.io import atomic_save_npz, atomic_write_json
from sasi_zoo.data.babel import SOURCE_FPS, BabelSequence, feat_p_problem, read_babel
from sasi_zoo.data.cache import MEMO_FILE, ContentHashes, cache_key, opened_cache, read_json
from sasi_zoo.data.label_sets import LEVELS, SequenceTexts, class_maps, count_train, multi_member_groups
from sasi_zoo.data.labels import (
    DEFAULT_MERGE_METHOD,
    DEFAULT_MERGE_THRESHOLD,
    TRANSITION,
    frequency_vocab,
    label_text,
)
from sasi_zoo.data.motion import MotionError, load_motion
from sasi_zoo.data.problems import BabelDataError, ProblemLog, dropped_text
from sasi_zoo.data.samples import paint_frame_labels, time_to_frame

RELEASE_DIR = "babel_v1.0_release"
SPLIT_FILES = {"train": "train.json", "test": "val.json"}  # our split -> BABEL file
HIDDEN_FILE = "test.json"
SPLIT_CODES = {"train": 0, "test": 1}
CENTER_JOINT = 1
DUR_TOLERANCE_S, DUR_TOLERANCE_FRACTION = 0.5, 0.05  # allowed |dur - motion length|


@dataclass
class PrepareConfig:
    """What the preparation depends on; all of it but ``skip_bad`` enters the cache key."""

    root: str
    motion_root: str | None = None
    label_level: str = "proc_label"
    num_classes: int | None = None
    min_count: int = 1
    merge_threshold: float | None = DEFAULT_MERGE_THRESHOLD
    merge_method: str = DEFAULT_MERGE_METHOD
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


def sequence_texts(seq: BabelSequence, level: str, log: ProblemLog) -> SequenceTexts:
    """Holistic and sub-action texts of one sequence ("transition" and label-less segments removed).

    A sequence without ``frame_ann`` has **no** sub-actions: BABEL gives only its sequence label, and
    using that as its sub-action would put the holistic target into SASI's input (the ground-truth source
    of Table III). Its frames are ``IGNORE_INDEX`` (no segmentation is known; the segmenter skips it).
    """
    holistic = seq.seq_labels[0] if seq.seq_labels else None
    text = label_text(holistic, level) if holistic else None
    out = SequenceTexts((text, holistic) if text else None)
    if not seq.has_frame_ann:
        log.note("sequences without frame_ann (no sub-actions; frames ignored)")
        return out
    for lab in seq.frame_labels:
        text = label_text(lab, level)
        if text is None:
            log.note(f"frame labels without a {level} (skipped)")
        elif text == TRANSITION:
            log.note("transition segments removed from sub-actions")
        elif text == NONE_TEXT:
            log.note("frame labels reading 'none' (treated as no label)")
        else:
            out.subs.append((text, lab))
    return out


def _progress(items: list, description: str, enabled: bool):
    if not enabled:
        return items
    from rich.console import Console
    from rich.progress import track

    return track(items, description=description, transient=True, console=Console(stderr=True))


def _build(cfg: PrepareConfig, cache_dir: Path, progress: bool) -> Prepared:
    log = ProblemLog(skip_bad=cfg.skip_bad)
    splits = _read_splits(cfg, log)
    texts = {name: [sequence_texts(s, cfg.label_level, log) for s in splits[name]] for name in SPLIT_FILES}
    maps, merging = class_maps(
        texts["train"], texts["test"], cfg.merge_threshold, cfg.merge_method, cfg.text_model, cache_dir
    )
    action_counts, sub_counts = count_train(texts["train"], maps)
    actions = frequency_vocab(action_counts, cfg.num_classes, cfg.min_count)
    sub_actions = [NONE_TEXT, *frequency_vocab(sub_counts, exclude=[NONE_TEXT])]
    action_idx = {a: i for i, a in enumerate(actions)}
    sub_idx = {s: i for i, s in enumerate(sub_actions)}

    samples: list[_Sample] = []
    jobs = [(name, seq, txt) for name in SPLIT_FILES for seq, txt in zip(splits[name], texts[name])]
    for name, seq, txt in _progress(jobs, "loading motion", progress):
        action = maps["actions"][txt.holistic[0]] if txt.kept else None
        if txt.kept and action is None:
            log.note(f"{name} sequences whose holistic label is unseen in training (dropped)")
            continue
        if action not in action_idx:
            log.note(f"{name} sequences outside the kept holistic classes (dropped)")
            continue
        try:
            joints, _ = load_motion(cfg.motion_dir / seq.feat_p, cfg.smplh_model)
        except MotionError as e:
            log.report(e.kind, seq.source, seq.sid, str(e))
            continue
        n = len(joints)
        if abs(seq.duration - n / SOURCE_FPS) > max(DUR_TOLERANCE_S, DUR_TOLERANCE_FRACTION * seq.duration):
            log.report(
                "duration_mismatch",
                seq.source,
                seq.sid,
                f"dur is {seq.duration} s but {seq.feat_p} lasts {n / SOURCE_FPS:.2f} s; check that feat_p "
                "names this sequence's motion file",
            )
            continue
        spans, ids, starts = [] if seq.has_frame_ann else [(0, n, IGNORE_INDEX)], [], []
        for text, lab in txt.subs:
            index = sub_idx.get(maps["sub_actions"][text])
            start, end = min(time_to_frame(lab.start_t), n - 1), min(time_to_frame(lab.end_t), n)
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
                action_idx[action],
                joints - joints[0, CENTER_JOINT],
                paint_frame_labels(n, spans),
                ids,
                starts,
            )
        )
    return _pack(cfg, samples, actions, sub_actions, merging, splits, log)


def _pack(
    cfg: PrepareConfig,
    samples: list[_Sample],
    actions: list[str],
    sub_actions: list[str],
    merging: dict[str, Any],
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
    summary = {
        "sequences": {name: len(seqs) for name, seqs in splits.items()},
        "samples": {name: int((arrays["split"] == code).sum()) for name, code in SPLIT_CODES.items()},
        "frames_30fps": int(lengths.sum()),
        "seconds": round(float(lengths.sum()) / 30.0, 1),
        "num_classes": len(actions),
        "num_sub_actions": len(sub_actions),
        "max_sub_actions": width,
        "longest_sub_actions": longest,
        "notes": dict(sorted(log.notes.items())),
        "problem_counts": dict(sorted(log.counts().items())),
        "dropped": log.dropped(),
        "label_merging": merging,
        "label_groups": {level: multi_member_groups(merging[level]["texts"]) for level in LEVELS},
    }
    return Prepared(
        arrays, {"actions": actions, "sub_actions": sub_actions}, summary, [str(p) for p in log.problems]
    )


def _key_config(cfg: PrepareConfig, hashes: ContentHashes) -> dict[str, Any]:
    root = Path(cfg.root)
    files = [hashes.fingerprint(_split_path(root, f)) for f in [*SPLIT_FILES.values(), HIDDEN_FILE]]
    motion = []
    for f in SPLIT_FILES.values():
        path = _split_path(root, f)
        try:
            records = read_json(path)
        except (OSError, ValueError, RecursionError):  # the reader reports the file
            records = {}
        for rec in records.values() if isinstance(records, dict) else []:
            feat = rec.get("feat_p") if isinstance(rec, dict) else None
            if isinstance(feat, str) and feat and feat_p_problem(feat) is None:  # never read outside the root
                motion.append(hashes.fingerprint(cfg.motion_dir / feat)[1:])
    smplh = cfg.smplh_model or os.environ.get("SASI_ZOO_SMPLH_MODEL")
    return {
        **vars(cfg),
        "smplh_model": smplh,
        "skip_bad": None,  # one cache for both: problems are stored and raised on load unless skipped
        "label_rules": 2,  # 2: train-only class sets, no sub-actions without frame_ann
        "files": files,
        "motion": cache_key({"m": motion}),
        "motion_dir": str(cfg.motion_dir.resolve()),
    }


def default_cache_dir(root: str | Path) -> Path:
    return Path(root) / ".sasi_cache"


def _open_or_build(cfg: PrepareConfig, cache_root: Path, folder: Path, progress: bool | None) -> Prepared:
    if (folder / "meta.json").is_file():
        meta = read_json(folder / "meta.json")
        with np.load(folder / "samples.npz", allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
        maps = read_json(folder / "label_maps.json")
        return Prepared(arrays, maps, meta["summary"], meta["problems"], folder)
    progress = sys.stderr.isatty() if progress is None else progress
    out = _build(cfg, cache_root, progress)
    atomic_save_npz(folder / "samples.npz", **out.arrays)
    atomic_write_json(folder / "label_maps.json", out.label_maps)
    meta = {"config": vars(cfg), "summary": out.summary, "problems": out.problems}
    atomic_write_json(folder / "meta.json", meta)
    out.cache_path = folder
    return out


def prepare(
    cfg: PrepareConfig, cache_dir: str | Path | None = None, progress: bool | None = None
) -> Prepared:
    """Prepared samples for ``cfg``: loaded from the cache when its key matches, else built and cached."""
    cache_root = Path(cache_dir) if cache_dir else default_cache_dir(cfg.root)
    with opened_cache(cache_root):
        hashes = ContentHashes(cache_root / MEMO_FILE)
        folder = cache_root / cache_key(_key_config(cfg, hashes))
        hashes.save()
        out = _open_or_build(cfg, cache_root, folder, progress)
    if out.problems:
        counts = ", ".join(f"{n} {k}" for k, n in out.summary["problem_counts"].items())
        if not cfg.skip_bad:
            raise BabelDataError(
                f"{out.problems[0]} ({len(out.problems)} problem(s) in all: {counts}; run "
                "`python -m sasi_zoo data check` to list them, or pass skip_bad=True to skip them)"
            )
        dropped = out.summary.get("dropped") or {"sequences": len(out.problems)}
        warnings.warn(f"skipped {dropped_text(dropped)} ({counts}); first: {out.problems[0]}", stacklevel=2)
    return out


def empty_splits(out: Prepared, cfg: PrepareConfig) -> list[str]:
    """A message for each split without a usable sample: nothing can be trained or tested on it."""
    messages = []
    for split, name in SPLIT_FILES.items():
        if out.summary.get("samples", {}).get(split, 0) == 0:
            read = out.summary.get("sequences", {}).get(split, 0)
            messages.append(
                f"{_split_path(Path(cfg.root), name)}: no usable {split} sample ({read} sequence(s) read, "
                "none left after dropping bad ones and those outside the kept classes); run "
                f"`python -m sasi_zoo data check --root {cfg.root}` to see why"
            )
    return messages
