"""Write the synthetic benchmark in BABEL v1.0's own file format.

Layout (``shared/research/fact_babel.md`` C.1-C.2)::

    out_dir/babel_v1.0_release/{train,val,test}.json   dense files, dict keyed by the string sid
    out_dir/babel_v1.0_release/extra_train.json        a few sequences with seq_anns/frame_anns lists
    out_dir/motion/<feat_p>                            .npz: joints (T, 25, 3) float32 NTU-25, fps
    out_dir/synthetic_manifest.json                    generator arguments (written first)

The quirks of the real files are reproduced: unsorted frame labels on some sequences, small overlaps
of neighbouring labels, ``"transition"`` segments, int times where a time is whole, ``end_t`` a few ms past
``dur``, ``frame_ann: null`` on single-action sequences, and ``test.json`` with null labels. Splits are
60/20/20 per holistic class (BABEL's ratio). Everything is deterministic by ``seed``; every file is written
atomically (temporary file + ``os.replace``); a rerun with the same arguments only writes what is missing.
"""

from __future__ import annotations

import json
import os
import uuid
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from sasi_zoo.core.io import atomic_save_npz, atomic_write_bytes
from sasi_zoo.data.synthetic.compose import Plan, Style, make_plan, render
from sasi_zoo.data.synthetic.grammar import ACTIONS, CLASS_WEIGHTS, expand_action
from sasi_zoo.data.synthetic.labels import SEQ_LABELS, SUB_LABELS, TRANSITION, process_label, sample_raw
from sasi_zoo.data.synthetic.skeleton import sample_body

DEFAULT_NUM_SEQUENCES = 3000
GENERATOR_VERSION = 2
RELEASE_DIR = "babel_v1.0_release"
MANIFEST = "synthetic_manifest.json"
SPLIT_FRACTIONS = (0.6, 0.2, 0.2)
LABELED_TRANSITION_P = 0.5  # otherwise the gap is split between the neighbouring labels
UNSORTED_P = 0.3
BOUNDARY_JITTER_S = 0.03
OVERSHOOT_P = 0.2
NUM_ANNOTATORS = 16
_URL = "https://babel-renders.s3.eu-central-1.amazonaws.com/{:06d}.mp4"


@dataclass(frozen=True)
class SequenceSpec:
    index: int  # generation index (seeds the per-sequence streams)
    sid: int
    split: str  # train | val | test | extra_train
    action: int  # index into ACTIONS
    subject: int
    feat_p: str


def _rng(seed: int, *key: int) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence([seed, *key]))


def _uuid(rng: np.random.Generator) -> str:
    return str(uuid.UUID(bytes=rng.bytes(16), version=4))


def _class_counts(n: int) -> np.ndarray:
    """Exact per-class counts (largest-remainder rounding of ``n * CLASS_WEIGHTS``)."""
    raw = n * CLASS_WEIGHTS
    counts = np.floor(raw).astype(int)
    order = np.argsort(-(raw - counts), kind="stable")
    counts[order[: n - counts.sum()]] += 1
    return counts


def _specs(num_sequences: int, seed: int) -> tuple[list[SequenceSpec], list[Style]]:
    rng = _rng(seed, 0)
    num_subjects = max(4, num_sequences // 40)
    styles = []
    for k in range(num_subjects):
        r = _rng(seed, 1, k)
        styles.append(
            Style(body=sample_body(r), amp=float(r.uniform(0.85, 1.15)), tempo=float(r.uniform(0.85, 1.2)))
        )
    num_extra = max(2, num_sequences // 50)
    total = num_sequences + num_extra
    sids = np.sort(rng.choice(np.arange(1, 4 * total + 1000), size=total, replace=False))
    rng.shuffle(sids)
    actions, splits = [], []
    for a, count in enumerate(_class_counts(num_sequences)):
        n_train = round(count * SPLIT_FRACTIONS[0])
        n_val = round(count * SPLIT_FRACTIONS[1])
        actions += [a] * count
        splits += ["train"] * n_train + ["val"] * n_val + ["test"] * (count - n_train - n_val)
    perm = rng.permutation(num_sequences)
    actions = [actions[i] for i in perm] + list(rng.choice(len(ACTIONS), size=num_extra, p=CLASS_WEIGHTS))
    splits = [splits[i] for i in perm] + ["extra_train"] * num_extra
    subjects = rng.integers(num_subjects, size=total)
    trials = np.zeros(num_subjects, dtype=int)
    specs = []
    for i in range(total):
        s = int(subjects[i])
        trials[s] += 1
        feat_p = f"SynthMoCap/SynthMoCap/{s:03d}/{s:03d}_{trials[s]:02d}_poses.npz"
        specs.append(SequenceSpec(i, int(sids[i]), splits[i], int(actions[i]), s, feat_p))
    return specs, styles


def _time(x: float) -> float | int:
    x = round(float(x), 3)
    return int(x) if x == int(x) else x


def _label(kind: str, rng: np.random.Generator, hidden: bool) -> dict[str, Any]:
    if kind == TRANSITION:
        cats, raw = (TRANSITION,), TRANSITION
    else:
        cats, paras = SUB_LABELS[kind]
        raw = sample_raw(paras, rng)
    return {
        "seg_id": _uuid(rng),
        "raw_label": None if hidden else raw,
        "proc_label": None if hidden else process_label(raw),
        "act_cat": None if hidden else list(cats),
    }


def _frame_labels(plan: Plan, rng: np.random.Generator, hidden: bool) -> list[dict[str, Any]]:
    """Frame labels of a plan: primitives, labeled or absorbed transitions, jittered boundaries."""
    dur = plan.duration
    segs = [list(s) for s in plan.segments]
    out: list[tuple[str, float, float]] = []
    for i, (name, start, end) in enumerate(segs):
        if i + 1 < len(segs):
            gap_end = segs[i + 1][1]
            if rng.random() < LABELED_TRANSITION_P:
                out.append((name, start, end))
                out.append((TRANSITION, end, gap_end))
            else:
                mid = 0.5 * (end + gap_end)
                out.append((name, start, mid))
                segs[i + 1][1] = mid
        else:
            out.append((name, start, dur))
    labels = []
    for k, (name, start, end) in enumerate(out):
        s = 0.0 if k == 0 else max(0.0, start + rng.normal(0, BOUNDARY_JITTER_S))
        if k < len(out) - 1:
            e = end + rng.normal(0, BOUNDARY_JITTER_S)
        else:  # the last label ends at dur, sometimes a few ms past it (BABEL: 3.834 vs dur 3.83)
            e = end + (abs(rng.normal(0, 0.004)) if rng.random() < OVERSHOOT_P else 0.0)
        e = max(e, s + 0.05)
        lab = _label(name, rng, hidden)
        lab.update(start_t=_time(s), end_t=_time(e))
        labels.append(lab)
    if rng.random() < UNSORTED_P:
        labels = [labels[i] for i in rng.permutation(len(labels))]
    return labels


def _seq_label(action: int, rng: np.random.Generator, hidden: bool) -> dict[str, Any]:
    cats, paras = SEQ_LABELS[ACTIONS[action].name]
    raw = sample_raw(paras, rng)
    return {
        "seg_id": _uuid(rng),
        "raw_label": None if hidden else raw,
        "proc_label": None if hidden else process_label(raw),
        "act_cat": None if hidden else list(cats),
    }


def _annotation(
    spec: SequenceSpec, plan: Plan, rng: np.random.Generator, annotators: list[str], hidden: bool
) -> tuple[dict[str, Any], dict[str, Any] | None]:
    single = ACTIONS[spec.action].single
    seq = {
        "babel_lid": _uuid(rng),
        "anntr_id": annotators[int(rng.integers(len(annotators)))],
        "mul_act": not single,
        "labels": [_seq_label(spec.action, rng, hidden)],
    }
    if single:
        return seq, None
    frame = {
        "babel_lid": _uuid(rng),
        "anntr_id": annotators[int(rng.integers(len(annotators)))],
        "mul_act": True,
        "labels": _frame_labels(plan, rng, hidden),
    }
    return seq, frame


def plan_sequence(spec: SequenceSpec, style: Style, seed: int) -> tuple[list[str], Plan]:
    """The sub-action chain and timed plan of one sequence (stream 0 of its seed)."""
    rng = _rng(seed, 2, spec.index)
    action = ACTIONS[spec.action]
    chain = expand_action(action, rng)
    return chain, make_plan(chain, style, rng, single=action.single)


def render_sequence(
    spec: SequenceSpec, plan: Plan, style: Style, seed: int, noise: bool = True
) -> np.ndarray:
    return render(plan, style, _rng(seed, 3, spec.index), noise=noise)


def _record(spec: SequenceSpec, plan: Plan, seed: int, annotators: list[str]) -> dict[str, Any]:
    rng = _rng(seed, 4, spec.index)
    base = {
        "babel_sid": spec.sid,
        "url": _URL.format(spec.sid),
        "feat_p": spec.feat_p,
        "dur": round(plan.duration, 3),
    }
    if spec.split == "extra_train":
        anns = [_annotation(spec, plan, rng, annotators, hidden=False) for _ in range(2)]
        return base | {"seq_anns": [a[0] for a in anns], "frame_anns": [a[1] for a in anns]}
    seq, frame = _annotation(spec, plan, rng, annotators, hidden=spec.split == "test")
    return base | {"seq_ann": seq, "frame_ann": frame}


def _track(items: list, progress: bool, description: str) -> Iterable:
    if not progress:
        return items
    from rich.progress import track

    return track(items, description=description)


def write_synthetic_babel(
    out_dir: str | os.PathLike, num_sequences: int | None = None, seed: int = 0, *, progress: bool = False
) -> Path:
    """Write the synthetic BABEL-format benchmark into ``out_dir`` and return ``out_dir``.

    ``num_sequences`` dense sequences (default :data:`DEFAULT_NUM_SEQUENCES`) are split 60/20/20 into
    train/val/test, plus ``max(2, num_sequences // 50)`` sequences in ``extra_train.json``. The same
    ``(num_sequences, seed)`` always gives the same files; rerunning into a folder written with the same
    arguments resumes (writes only missing files) and otherwise does nothing. A folder written with other
    arguments is refused with a ``ValueError``.
    """
    n = DEFAULT_NUM_SEQUENCES if num_sequences is None else num_sequences
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise ValueError(f"num_sequences must be a positive integer, got {num_sequences!r}")
    if isinstance(seed, bool) or not isinstance(seed, int):
        raise ValueError(f"seed must be an integer, got {seed!r}")
    out = Path(out_dir)
    manifest = {
        "generator": "sasi_zoo.data.synthetic",
        "version": GENERATOR_VERSION,
        "num_sequences": n,
        "seed": seed,
    }
    manifest_path = out / MANIFEST
    if manifest_path.is_file():
        old = json.loads(manifest_path.read_text())
        if old != manifest:
            raise ValueError(
                f"{out} already holds a synthetic benchmark written with {old}; asked for "
                f"{manifest}. Choose another output folder or delete {out}."
            )
    else:  # first, so that a crashed run with other arguments is never resumed by mistake
        atomic_write_bytes(manifest_path, json.dumps(manifest, indent=1).encode())
    specs, styles = _specs(n, seed)
    annotators = [_uuid(_rng(seed, 5, k)) for k in range(NUM_ANNOTATORS)]
    files: dict[str, dict[str, Any]] = {s: {} for s in ("train", "val", "test", "extra_train")}
    for spec in _track(specs, progress, "synthesising motion"):
        style = styles[spec.subject]
        _, plan = plan_sequence(spec, style, seed)
        motion_path = out / "motion" / spec.feat_p
        if not motion_path.is_file():
            atomic_save_npz(
                motion_path, joints=render_sequence(spec, plan, style, seed), fps=np.float64(plan.fps)
            )
        files[spec.split][str(spec.sid)] = _record(spec, plan, seed, annotators)
    for split, records in files.items():
        data = json.dumps(records, indent=1).encode()
        path = out / RELEASE_DIR / f"{split}.json"
        if not (path.is_file() and path.read_bytes() == data):
            atomic_write_bytes(path, data)
    return out
