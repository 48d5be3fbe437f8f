"""read_babel on hand-written fixtures in BABEL's schema (every quirk of issue 2, section 1)."""

from __future__ import annotations

import json

import pytest
from data_fixtures import FIXTURES, record, write_split

from sasi_zoo.data import BabelDataError, ProblemLog, read_babel


def by_sid(seqs):
    return {s.sid: s for s in seqs}


def test_dense_file_sorted_clipped_and_typed():
    seqs = by_sid(read_babel(FIXTURES / "train.json"))
    assert sorted(seqs) == [3, 7692]
    s = seqs[7692]
    assert s.feat_p == "CMU/CMU/141/141_05_poses.npz" and s.duration == 3.83 and s.labeled and s.has_frame_ann
    assert [lab.proc_label for lab in s.frame_labels] == ["stand", "hop left", "transition", "jump"]
    starts = [lab.start_t for lab in s.frame_labels]
    assert starts == [0.0, 1.0, 2.0, 2.4] and all(isinstance(t, float) for t in starts)
    assert s.frame_labels[-1].end_t == 3.83  # 3.834 clipped to dur
    assert s.frame_labels[-1].act_cat == ()  # act_cat: null
    assert s.frame_labels[1].act_cat == ("hop",)
    assert s.seq_labels[0].raw_label == "Jumping  around" and s.seq_labels[0].proc_label == "jump around"
    assert (s.seq_labels[0].start_t, s.seq_labels[0].end_t) == (0.0, 3.83)


def test_frame_ann_null_spans_sequence():
    s = by_sid(read_babel(FIXTURES / "train.json"))[3]
    assert not s.has_frame_ann and s.duration == 2.0
    assert len(s.frame_labels) == 1
    lab = s.frame_labels[0]
    assert (lab.proc_label, lab.start_t, lab.end_t) == ("walk forward", 0.0, 2.0)
    assert lab.act_cat == ("walk", "forward movement")


def test_extra_file_takes_first_annotator_and_matching_frames():
    seqs = by_sid(read_babel(FIXTURES / "extra_train.json"))
    s = seqs[55]
    assert [lab.proc_label for lab in s.seq_labels] == ["walk and turn"]  # annotator a (first)
    assert [lab.proc_label for lab in s.frame_labels] == ["walk", "turn"]  # annotator a's frames, sorted
    assert seqs[56].frame_labels[0].proc_label == "wave" and seqs[56].frame_labels[0].end_t == 1.25
    assert seqs[56].seq_labels[0].act_cat == ()


def test_test_file_with_null_labels_is_unlabeled():
    (s,) = read_babel(FIXTURES / "test.json")
    assert s.sid == 3312 and not s.labeled
    assert [(lab.start_t, lab.end_t) for lab in s.frame_labels] == [(0.0, 2.5), (2.5, 5.5)]
    assert all(lab.proc_label is None and lab.act_cat == () for lab in s.frame_labels)


def test_notes_count_handled_quirks():
    log = ProblemLog()
    read_babel(FIXTURES / "train.json", log=log)
    assert log.notes["label times clipped to [0, dur]"] == 1
    assert log.notes["sequences with frame_ann null (sequence label spans the sequence)"] == 1
    assert not log.problems


def test_label_starting_after_dur_is_dropped(tmp_path):
    frames = [
        {"raw_label": "walk", "proc_label": "walk", "act_cat": ["walk"], "start_t": 0, "end_t": 1},
        {"raw_label": "late", "proc_label": "late", "act_cat": None, "start_t": 1.5, "end_t": 1.7},
    ]
    path = write_split(tmp_path, "train.json", {1: record(1, 1.0, "walk", frames)})
    log = ProblemLog()
    (s,) = read_babel(path, log=log)
    assert [lab.proc_label for lab in s.frame_labels] == ["walk"]
    assert log.notes["frame labels empty after clipping (dropped)"] == 1


@pytest.mark.parametrize(
    ("mutate", "kind", "needle"),
    [
        (
            lambda r: r["frame_ann"]["labels"][0].update(start_t=1.0, end_t=0.5),
            "end_before_start",
            "end_t 0.5",
        ),
        (lambda r: r.update(dur=0), "zero_length", "dur is 0"),
        (lambda r: r.update(dur=0.01), "sub_frame", "one 30-fps frame"),
        (
            lambda r: r["frame_ann"]["labels"][0].update(raw_label=None, proc_label=None, act_cat=None),
            "unknown_label",
            "null raw_label",
        ),
        (lambda r: r["frame_ann"]["labels"][0].update(start_t="0"), "bad_field", "start_t"),
        (lambda r: r.update(babel_sid=8), "bad_field", "does not match"),
        # issue 13: each of these crashed, was read silently, or opened a file outside the motion root
        (lambda r: r.update(feat_p="../outside/7_poses.npz"), "bad_path", "contains '..'"),
        (lambda r: r.update(feat_p="SYN/../../7_poses.npz"), "bad_path", "contains '..'"),
        (lambda r: r.update(feat_p="/etc/7_poses.npz"), "bad_path", "is absolute"),
        (lambda r: r.update(feat_p="SYN/7\x00_poses.npz"), "bad_path", "NUL byte"),
        (lambda r: r.update(feat_p="SYN\\7_poses.npz"), "bad_path", "backslash"),
        (lambda r: r.update(babel_sid=2**63), "bad_field", "[0, 2**63)"),
        (lambda r: r.update(babel_sid=-7), "bad_field", "[0, 2**63)"),
        (lambda r: r.update(dur=10**400), "bad_field", "dur must be a finite number"),
        (lambda r: r.update(dur=3600.5), "too_long", "limit of 3600 s"),
        (lambda r: r.update(frame_ann="walk"), "bad_field", "frame_ann(s) must be an object or null"),
        (lambda r: r.update(seq_anns=5, frame_anns=5) or r.pop("seq_ann"), "bad_field", "seq_ann(s)"),
    ],
)
def test_bad_records_name_file_and_sid(tmp_path, mutate, kind, needle):
    good = record(
        7,
        2.0,
        "walk",
        [{"raw_label": "walk", "proc_label": "walk", "act_cat": ["walk"], "start_t": 0, "end_t": 2}],
    )
    bad = json.loads(json.dumps(good))
    mutate(bad)
    path = write_split(tmp_path, "train.json", {7: bad, 9: {**good, "babel_sid": 9}})
    with pytest.raises(BabelDataError) as err:
        read_babel(path)
    assert str(path) in str(err.value) and "sid" in str(err.value) and needle in str(err.value)
    log = ProblemLog(skip_bad=True)
    seqs = read_babel(path, log=log)
    assert [s.sid for s in seqs] == [9]
    assert [p.kind for p in log.problems] == [kind] and log.problems[0].sid in (7, 8)


def test_malformed_json_and_duplicate_sid(tmp_path):
    path = write_split(tmp_path, "train.json", '{"1": {"babel_sid": 1,, }')
    with pytest.raises(BabelDataError, match=r"train\.json.*malformed JSON.*line 1"):
        read_babel(path)
    log = ProblemLog(skip_bad=True)
    assert read_babel(path, log=log) == [] and log.dropped() == {"sequences": 0, "files": [str(path)]}


def test_duplicate_sid_in_one_file_drops_only_the_later_record(tmp_path):
    pairs = [(1, "walk"), (1, "run"), (2, "sit")]
    first, later, other = (json.dumps(record(sid, 1.0, action, None)) for sid, action in pairs)
    dup = write_split(tmp_path, "val.json", f'{{"1": {first}, "2": {other}, "1": {later}}}')
    with pytest.raises(BabelDataError, match=r"val\.json: sid 1: key '1' appears more than once"):
        read_babel(dup)
    log = ProblemLog(skip_bad=True)
    seqs = read_babel(dup, log=log)  # the old reader dropped the whole file and said "1 bad sequence"
    assert [(s.sid, s.seq_labels[0].proc_label) for s in seqs] == [(1, "walk"), (2, "sit")]
    assert log.counts() == {"duplicate_sid": 1} and log.dropped() == {"sequences": 1, "files": []}


def test_missing_file_is_explained(tmp_path):
    with pytest.raises(FileNotFoundError, match="babel_v1.0_release"):
        read_babel(tmp_path / "train.json")


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        (b'{"1": {"babel_sid": 1, "feat_p": "\xff"}}', "not UTF-8 text (byte 0xff"),
        (b'{"1": {"babel_sid": 1, "dur": 1' + b"0" * 5000 + b"}}", "malformed JSON (ValueError"),
        (b"[" * 100_000, "malformed JSON"),
        (b'["not", "an", "object"]', "top level must be an object"),
    ],
)
def test_unreadable_file_is_one_whole_file_problem(tmp_path, text, needle):
    path = tmp_path / "train.json"
    path.write_bytes(text)
    with pytest.raises(BabelDataError) as err:
        read_babel(path)
    assert str(path) in str(err.value) and needle in str(err.value)
    log = ProblemLog(skip_bad=True)
    assert read_babel(path, log=log) == []
    assert log.dropped() == {"sequences": 0, "files": [str(path)]}


def test_repeated_field_and_odd_keys(tmp_path):
    rec = json.dumps(record(5, 1.0, "walk", None))
    twice = rec[:-1] + ', "dur": 9.0}'  # a second "dur" in the record
    huge = 2**63
    big = json.dumps({**record(5, 1.0, "walk", None), "babel_sid": huge})
    six = json.dumps(record(6, 1.0, "walk", None))
    path = write_split(tmp_path, "train.json", f'{{"5": {twice}, "\u00b2": {six}, "{huge}": {big}}}')
    with pytest.raises(BabelDataError, match=r"train\.json: sid 5: field 'dur' appears twice"):
        read_babel(path)
    log = ProblemLog(skip_bad=True)
    # key "²" is no sid (the old reader crashed on int("²")): the record's babel_sid names it
    assert [s.sid for s in read_babel(path, log=log)] == [6]
    assert [p.kind for p in log.problems] == ["bad_field"] * 2
    assert log.problems[1].sid is None and f"got {huge}" in log.problems[1].message
