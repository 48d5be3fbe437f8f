"""Reader for BABEL v1.0 annotation files (``babel_v1.0_release/*.json``).

Schema (``shared/research/fact_babel.md`` C.2; BABEL ``Readme.md`` and ``action_recognition/data_gen/
create_dataset.py`` of github.com/abhinanda-punnakkal/BABEL): a dict keyed by the string sid, each value
``{"babel_sid", "feat_p", "dur", "seq_ann": {"labels": [...]}, "frame_ann": null | {"labels": [...]}}``;
labels hold ``raw_label``, ``proc_label``, ``act_cat`` (a list or null) and, for frame labels, ``start_t``
and ``end_t`` in seconds. Quirks of the real files handled here:

* ``extra_*.json`` use ``seq_anns`` / ``frame_anns`` (lists over annotators). We take the **first
  annotator of** ``seq_anns`` and the ``frame_anns`` entry **of the same annotator** (same ``anntr_id``;
  the first entry when none matches), so one sequence gives one sample, as in the dense files.
* ``frame_ann: null``: the sequence label then spans the whole sequence; ``frame_labels`` holds the
  sequence labels with ``start_t = 0``, ``end_t = duration`` and ``has_frame_ann`` is False.
* frame labels unsorted and overlapping: sorted by ``(start_t, end_t)``; overlaps are kept (the per-frame
  rule lives in :mod:`sasi_zoo.data.samples`).
* ``end_t`` slightly past ``dur``: times are clipped to ``[0, duration]`` (counted as a note); int or float
  times are accepted; labels that end up empty after clipping are dropped (counted).
* ``act_cat: null`` becomes the empty tuple.
* ``test.json`` whose label texts are all null: read, ``labeled = False`` (never a training target).
* ``"transition"`` is read like any label; :mod:`sasi_zoo.data.labels` decides what to do with it.

Bad input raises :class:`BabelDataError` naming file and sid, or is recorded in a :class:`ProblemLog` with
``skip_bad=True`` and the sequence is dropped: malformed or non-UTF-8 JSON (the whole file), a sid repeated in
the file (the later record), a repeated field, a ``babel_sid`` outside ``[0, 2**63)``, a ``dur`` that is not
in ``(1/30, MAX_DURATION_S]`` seconds, a ``feat_p`` that could leave the motion root (absolute, ``..``, a NUL
byte, a backslash), ``end_t < start_t``, null label texts in a labelled sequence, wrong field types.
"""

from __future__ import annotations

import json
import math
import re
from dataclasses import dataclass
from pathlib import Path, PurePosixPath
from typing import Any

from sasi_zoo.data.problems import ProblemLog

SOURCE_FPS = 30.0  # BABEL's frame grid (its action-recognition recipe resamples everything to 30 fps)
MAX_DURATION_S = 3600.0  # longest accepted sequence (BABEL's are minutes); bounds memory and cache size
MAX_SID = 2**63  # sids are stored as int64
_DECIMAL = re.compile(r"[0-9]+")


@dataclass(frozen=True)
class BabelLabel:
    """One BABEL label; times are seconds clipped to ``[0, duration]`` (sequence labels span all of it)."""

    raw_label: str | None
    proc_label: str | None
    act_cat: tuple[str, ...]
    start_t: float
    end_t: float
    seg_id: str | None = None

    @property
    def has_text(self) -> bool:
        return bool(self.raw_label or self.proc_label or self.act_cat)


@dataclass(frozen=True)
class BabelSequence:
    """One annotated AMASS sequence. ``frame_labels`` are sorted by ``(start_t, end_t)``."""

    sid: int
    feat_p: str
    duration: float
    seq_labels: tuple[BabelLabel, ...]
    frame_labels: tuple[BabelLabel, ...]
    labeled: bool
    has_frame_ann: bool
    source: str


class _Skip(Exception):
    """Internal: the current sequence was reported as bad and is skipped."""


class _Obj(dict):
    """A JSON object that keeps the first value of a repeated key and remembers the repeated keys."""

    __slots__ = ("duplicates",)


def _no_duplicates(pairs: list[tuple[str, Any]]) -> _Obj:
    out, dups = _Obj(), []
    for key, value in pairs:
        if key in out:
            dups.append(key)
        else:
            out[key] = value
    out.duplicates = dups
    return out


def _sid_of(key: str) -> int | None:
    """The sid a record key names (ASCII digits below 2**63), else None."""
    key = key.strip()
    return int(key) if len(key) <= 19 and _DECIMAL.fullmatch(key) and int(key) < MAX_SID else None


def _repeated_field(record: Any) -> str | None:
    """The first repeated key anywhere inside a parsed record, else None (iterative: nesting is unbounded)."""
    stack = [record]
    while stack:
        value = stack.pop()
        if isinstance(value, _Obj) and value.duplicates:
            return value.duplicates[0]
        if isinstance(value, dict):
            stack.extend(value.values())
        elif isinstance(value, list):
            stack.extend(value)
    return None


def _load_json(path: Path, log: ProblemLog) -> dict[str, Any]:
    def whole_file(message: str) -> dict[str, Any]:
        log.report("malformed_json", str(path), None, message, whole_file=True)
        return {}

    try:
        with open(path, "rb") as f:
            text = f.read().decode("utf-8")
        data = json.loads(text, object_pairs_hook=_no_duplicates)
    except UnicodeDecodeError as e:
        return whole_file(
            f"not UTF-8 text (byte {e.object[e.start]:#04x} at offset {e.start}); "
            "re-download the file or convert it to UTF-8"
        )
    except json.JSONDecodeError as e:
        return whole_file(
            f"malformed JSON ({e.msg} at line {e.lineno} column {e.colno}); "
            "re-download or regenerate the file"
        )
    except (ValueError, RecursionError) as e:  # e.g. an integer of more than 4300 digits, absurd nesting
        return whole_file(f"malformed JSON ({type(e).__name__}: {str(e)[:200]}); re-download the file")
    if not isinstance(data, dict):
        return whole_file(f"top level must be an object keyed by sid, got {type(data).__name__}")
    for key in data.duplicates:
        log.report(
            "duplicate_sid",
            str(path),
            _sid_of(key),
            f"key {_short(key)} appears more than once in the file; the later record(s) are dropped",
        )
    return data


def _text(value: Any, field: str, path: str, sid: int, log: ProblemLog) -> str | None:
    if value is None or isinstance(value, str):
        return value.strip() if isinstance(value, str) else None
    log.report("bad_field", path, sid, f"{field} must be a string or null, got {_short(value)}")
    raise _Skip


def _time(value: Any, field: str, path: str, sid: int, log: ProblemLog) -> float:
    try:
        seconds = float(value) if isinstance(value, int | float) and not isinstance(value, bool) else math.nan
    except OverflowError:  # an integer beyond the float range
        seconds = math.nan
    if not math.isfinite(seconds):
        log.report("bad_field", path, sid, f"{field} must be a finite number of seconds, got {_short(value)}")
        raise _Skip
    return seconds


def _short(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 80 else f"{text[:77]}..."


def feat_p_problem(feat_p: str) -> str | None:
    """Why ``feat_p`` is not a plain relative path inside the motion root (None when it is)."""
    if "\x00" in feat_p:
        return "contains a NUL byte"
    if "\\" in feat_p:
        return "contains a backslash (use '/')"
    parts = PurePosixPath(feat_p).parts
    if feat_p.startswith("/") or (parts and re.fullmatch(r"[A-Za-z]:", parts[0])):
        return "is absolute"
    if ".." in parts:
        return "contains '..'"
    return None


def _parse_label(
    lab: Any, dur: float, framed: bool, path: str, sid: int, log: ProblemLog
) -> BabelLabel | None:
    if not isinstance(lab, dict):
        log.report("bad_field", path, sid, f"a label must be an object, got {_short(lab)}")
        raise _Skip
    raw = _text(lab.get("raw_label"), "raw_label", path, sid, log)
    proc = _text(lab.get("proc_label"), "proc_label", path, sid, log)
    cats = lab.get("act_cat")
    if cats is None:
        act_cat: tuple[str, ...] = ()
    elif isinstance(cats, list) and all(isinstance(c, str) for c in cats):
        act_cat = tuple(c.strip() for c in cats)
    else:
        log.report("bad_field", path, sid, f"act_cat must be a list of strings or null, got {_short(cats)}")
        raise _Skip
    start, end = 0.0, dur
    if framed:
        start = _time(lab.get("start_t"), "start_t", path, sid, log)
        end = _time(lab.get("end_t"), "end_t", path, sid, log)
        if end < start:
            log.report(
                "end_before_start",
                path,
                sid,
                f"frame label {proc or raw!r} has end_t {end} < start_t {start}",
            )
            raise _Skip
        if start < 0.0 or end > dur:
            log.note("label times clipped to [0, dur]")
        start, end = min(max(start, 0.0), dur), min(max(end, 0.0), dur)
        if end <= start:
            log.note("frame labels empty after clipping (dropped)")
            return None
    seg_id = lab.get("seg_id")
    return BabelLabel(raw, proc, act_cat, start, end, seg_id if isinstance(seg_id, str) else None)


def _as_list(value: Any) -> list:
    return value if isinstance(value, list) else []


def _pick_annotations(rec: dict[str, Any]) -> tuple[Any, Any]:
    """Dense files: ``seq_ann``/``frame_ann``; extra files: the first annotator of ``seq_anns``."""
    if "seq_ann" in rec or "seq_anns" not in rec:
        return rec.get("seq_ann"), rec.get("frame_ann")
    seq_anns = [a for a in _as_list(rec.get("seq_anns")) if a]
    frame_anns = [a for a in _as_list(rec.get("frame_anns")) if a]
    seq = seq_anns[0] if seq_anns else None
    if not frame_anns:
        return seq, None
    anntr = seq.get("anntr_id") if isinstance(seq, dict) else None
    same = [a for a in frame_anns if isinstance(a, dict) and a.get("anntr_id") == anntr]
    return seq, (same or frame_anns)[0]


def _parse_sequence(key: str, rec: Any, path: str, log: ProblemLog) -> BabelSequence | None:
    sid_hint = _sid_of(key)
    if not isinstance(rec, dict):
        log.report("bad_field", path, sid_hint, f"record {_short(key)} must be an object")
        raise _Skip
    sid = rec.get("babel_sid", sid_hint)
    if isinstance(sid, bool) or not isinstance(sid, int) or not 0 <= sid < MAX_SID:
        log.report(
            "bad_field", path, sid_hint, f"babel_sid must be an integer in [0, 2**63), got {_short(sid)}"
        )
        raise _Skip
    if sid_hint is not None and sid != sid_hint:
        log.report("bad_field", path, sid, f"key {_short(key)} does not match babel_sid {sid}")
        raise _Skip
    repeated = _repeated_field(rec)
    if repeated is not None:
        log.report("bad_field", path, sid, f"field {_short(repeated)} appears twice in the record")
        raise _Skip
    feat_p = rec.get("feat_p")
    if not isinstance(feat_p, str) or not feat_p:
        log.report("bad_field", path, sid, f"feat_p must be a non-empty path, got {_short(feat_p)}")
        raise _Skip
    why = feat_p_problem(feat_p)
    if why is not None:
        log.report(
            "bad_path",
            path,
            sid,
            f"feat_p {_short(feat_p)} {why}: it must be a relative path inside the motion root",
        )
        raise _Skip
    dur = _time(rec.get("dur"), "dur", path, sid, log)
    if dur <= 0.0:
        log.report("zero_length", path, sid, f"dur is {dur} s: the sequence is empty")
        raise _Skip
    if dur < 1.0 / SOURCE_FPS:
        log.report("sub_frame", path, sid, f"dur is {dur} s, shorter than one 30-fps frame")
        raise _Skip
    if dur > MAX_DURATION_S:
        log.report("too_long", path, sid, f"dur is {dur} s, longer than the limit of {MAX_DURATION_S:.0f} s")
        raise _Skip
    seq_ann, frame_ann = _pick_annotations(rec)
    seq_raw = seq_ann.get("labels") if isinstance(seq_ann, dict) else None
    if not isinstance(seq_raw, list) or not seq_raw:
        log.report("bad_field", path, sid, "seq_ann(s) must hold a non-empty 'labels' list")
        raise _Skip
    seq_labels = tuple(lab for lab in (_parse_label(x, dur, False, path, sid, log) for x in seq_raw) if lab)
    if frame_ann is not None and not isinstance(frame_ann, dict):
        log.report("bad_field", path, sid, f"frame_ann(s) must be an object or null, got {_short(frame_ann)}")
        raise _Skip
    has_frame_ann = frame_ann is not None
    if has_frame_ann:
        frame_raw = frame_ann.get("labels")
        if not isinstance(frame_raw, list):
            log.report("bad_field", path, sid, "frame_ann must hold a 'labels' list")
            raise _Skip
        parsed = (_parse_label(x, dur, True, path, sid, log) for x in frame_raw)
        frame_labels = tuple(sorted((lab for lab in parsed if lab), key=lambda lab: (lab.start_t, lab.end_t)))
    else:
        log.note("sequences with frame_ann null (sequence label spans the sequence)")
        frame_labels = seq_labels
    all_labels = seq_labels + frame_labels
    labeled = any(lab.has_text for lab in all_labels)
    if labeled and not all(lab.has_text for lab in all_labels):
        log.report(
            "unknown_label",
            path,
            sid,
            "some labels have null raw_label, proc_label and act_cat in a labelled sequence",
        )
        raise _Skip
    return BabelSequence(sid, feat_p, dur, seq_labels, frame_labels, labeled, has_frame_ann, path)


def read_babel(
    json_path: str | Path, *, skip_bad: bool = False, log: ProblemLog | None = None
) -> list[BabelSequence]:
    """Read one BABEL annotation file (dense ``train/val/test.json`` or ``extra_*.json``).

    Returns the sequences in file order. With ``skip_bad`` (or a ``log`` whose ``skip_bad`` is set)
    bad sequences are dropped and recorded in ``log.problems``; otherwise the first problem raises
    :class:`~sasi_zoo.data.problems.BabelDataError` naming the file and sid.
    """
    path = Path(json_path)
    log = log if log is not None else ProblemLog(skip_bad=skip_bad)
    if not path.is_file():
        raise FileNotFoundError(
            f"{path}: BABEL annotation file not found (expected "
            f"<root>/babel_v1.0_release/{{train,val,test}}.json)"
        )
    out: list[BabelSequence] = []
    for key, rec in _load_json(path, log).items():
        try:
            seq = _parse_sequence(key, rec, str(path), log)
        except _Skip:
            continue
        if seq is not None:
            out.append(seq)
    return out
