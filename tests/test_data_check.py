"""Bad input (issue 2, section 5): clear errors naming file and sid, counted warnings, ``data check``."""

from __future__ import annotations

import json

import numpy as np
import pytest
from data_fixtures import write_tiny_dataset

from sasi_zoo.cli.data import main as data_main
from sasi_zoo.data import BabelDataError, BabelDataModule, check_dataset

RELEASE = "babel_v1.0_release"


def edit(root, name, fn):
    path = root / RELEASE / name
    recs = json.loads(path.read_text())
    fn(recs)
    path.write_text(json.dumps(recs))


def motion_of(root, sid, split="train.json"):
    return root / "motion" / json.loads((root / RELEASE / split).read_text())[str(sid)]["feat_p"]


def _missing(root):
    motion_of(root, 103).unlink()


def _nan(root):
    p = motion_of(root, 103)
    z = dict(np.load(p))
    z["joints"][2, 4, 1] = np.nan
    np.savez(p, **z)


def _joints24(root):
    p = motion_of(root, 103)
    z = dict(np.load(p))
    np.savez(p, joints=z["joints"][:, :24], fps=z["fps"])


def _empty_motion(root):
    np.savez(motion_of(root, 103), joints=np.zeros((0, 25, 3), np.float32), fps=30.0)


def _frame(root, **kw):
    edit(root, "train.json", lambda r: r["103"]["frame_ann"]["labels"][0].update(**kw))


CASES = {
    "missing_motion": (_missing, "not found"),
    "non_finite": (_nan, "NaN or inf"),
    "wrong_joints": (_joints24, "(T, 25, 3)"),
    "zero_length_motion": (_empty_motion, "no frames"),
    "zero_length": (lambda r: edit(r, "train.json", lambda d: d["103"].update(dur=0.0)), "dur is 0.0"),
    "sub_frame": (lambda r: edit(r, "train.json", lambda d: d["103"].update(dur=0.02)), "30-fps frame"),
    "end_before_start": (lambda r: _frame(r, start_t=0.9, end_t=0.3), "end_t 0.3 < start_t 0.9"),
    "unknown_label": (lambda r: _frame(r, raw_label=None, proc_label=None, act_cat=None), "null"),
    "duplicate_sid": (
        lambda r: edit(r, "val.json", lambda d: d.update({"103": {**d["113"], "babel_sid": 103}})),
        "also appears in",
    ),
}


def dm(root, **kw):
    return BabelDataModule(
        root=str(root), merge_threshold=None, num_frames=16, cache_dir=str(root / "cache"), **kw
    )


@pytest.mark.parametrize("case", sorted(CASES))
def test_bad_input_error_warning_and_check(tmp_path, case, capsys):
    root = write_tiny_dataset(tmp_path)
    clean = dm(root).prepared.summary["samples"]
    mutate, needle = CASES[case]
    mutate(root)
    with pytest.raises(BabelDataError) as err:
        _ = dm(root).num_classes
    msg = str(err.value)
    assert "sid 103" in msg and needle in msg and ("train.json" in msg or "val.json" in msg), msg
    with pytest.warns(UserWarning, match=r"skipped 1 bad sequence"):
        skipped = dm(root, skip_bad=True).prepared
    total = sum(skipped.summary["samples"].values())
    dropped = 0 if case == "duplicate_sid" else 1  # the duplicate is an extra record, dropped from val.json
    assert total == sum(clean.values()) - dropped and len(skipped.problems) == 1
    with pytest.raises(BabelDataError, match="sid 103"):  # the cached problems still stop a strict run
        _ = dm(root).num_classes
    report = check_dataset(root, merge_threshold=None, cache_dir=root / "cache2")
    assert not report.ok and len(report.problems) == 1 and "sid 103" in report.problems[0]
    assert data_main(["check", "--root", str(root), "--merge-threshold", "-1"]) == 1
    assert "problems: 1" in capsys.readouterr().out


def test_malformed_json_is_reported(tmp_path, capsys):
    root = write_tiny_dataset(tmp_path)
    (root / RELEASE / "val.json").write_text('{"113": {"babel_sid": 113,')
    with pytest.raises(BabelDataError, match=r"val\.json: malformed JSON"):
        _ = dm(root).num_classes
    assert data_main(["check", "--root", str(root), "--merge-threshold", "-1"]) == 1
    assert "malformed JSON" in capsys.readouterr().out


def test_check_clean_dataset_prints_summary(tmp_path, capsys):
    root = write_tiny_dataset(tmp_path, n_train=12, n_val=6)
    assert data_main(["check", "--root", str(root), "--merge-threshold", "-1"]) == 0
    out = capsys.readouterr().out
    assert "sequences: train.json 12, val.json 6 (test set), test.json 2" in out
    assert "classes: 3 holistic actions" in out and "problems: 0" in out
    assert "sub-actions: 9 (incl. 'none'); max per sample 3" in out
    assert "note: 9 transition segments removed from sub-actions" in out


def test_check_missing_release(tmp_path, capsys):
    assert data_main(["check", "--root", str(tmp_path)]) == 1
    assert "train.json" in capsys.readouterr().out


def test_merge_scores_golden():
    from sasi_zoo.data.merge_quality import merge_scores

    # groups x = {A, A, B}, y = {B}: purity 3/4; pairs within cells 1, within groups 3, within classes 2 of
    # C(4, 2) = 6: expected index 3 * 2 / 6 = 1, so ARI = (1 - 1) / (2.5 - 1) = 0
    s = merge_scores(["A", "A", "B", "B"], ["x", "x", "x", "y"], [1, 1, 1, 1])
    assert s == {"purity": 0.75, "groups": 2, "classes": 2, "ari": 0.0, "occurrences": 4}
    # the same partition with weights: 3 occurrences of one text, 1 of another
    w = merge_scores(["A", "B", "B"], ["x", "x", "y"], [2, 1, 1])
    assert w["purity"] == 0.75 and w["ari"] == 0.0
    assert merge_scores(["A", "B"], ["x", "y"], [2, 3])["ari"] == 1.0
    # one class split in two, by hand: truth A x4, B x2; groups x = {A, A}, y = {A, A}, z = {B, B}:
    # cell pairs 3 * C(2, 2) = 3, group pairs 3, class pairs C(4, 2) + C(2, 2) = 7, all pairs C(6, 2) = 15;
    # expected 3 * 7 / 15 = 1.4, ARI = (3 - 1.4) / ((3 + 7) / 2 - 1.4) = 1.6 / 3.6
    split = merge_scores(["A", "A", "B"], ["x", "y", "z"], [2, 2, 2])
    assert split["purity"] == 1.0 and split["groups"] == 3 and split["ari"] == pytest.approx(1.6 / 3.6)


def test_check_reports_train_only_class_sets_and_unseen_test_labels(tmp_path, capsys):
    root = write_tiny_dataset(tmp_path, n_train=12, n_val=6)

    def rename(recs):
        first, second = list(recs.values())[:2]
        first["seq_ann"]["labels"][0].update(raw_label="juggle torches", proc_label="juggle torches")
        second["frame_ann"]["labels"][0].update(raw_label="hop twice", proc_label="hop twice")

    edit(root, "val.json", rename)
    assert data_main(["check", "--root", str(root), "--merge-threshold", "-1"]) == 0
    out = capsys.readouterr().out
    assert "label merging (off); class sets from train.json only" in out
    assert (
        "  holistic: 3 train texts -> 3 groups; val.json 4 texts, 1 not in train.json: 0 mapped, 1 unseen"
        in out
    )
    assert (
        "sub-actions: 8 train texts -> 8 groups; val.json 9 texts, 1 not in train.json: 0 mapped, 1 unseen"
        in out
    )
    assert "note: 1 test sequences whose holistic label is unseen in training (dropped)" in out
    assert "samples: train 12 (incl. validation hold-out), test 5" in out
    assert "ground truth" not in out  # not the synthetic benchmark
