"""BabelDataModule: OR cuts (no future frame visible), batch format, splits, cache reuse and keys."""

from __future__ import annotations

import json
import math
import os
import stat

import numpy as np
import pytest
import torch
from data_fixtures import frame_label, ramp_joints, record, write_motion, write_split, write_tiny_dataset

import sasi_zoo.data.prepare as prep
from sasi_zoo.data import BATCH_KEYS, IGNORE_INDEX, NONE_INDEX, BabelDataError, BabelDataModule

T = 20  # output frames; the golden sequence has 60 source frames at 30 fps (2 s)
# sub-actions A [0, 0.5) s, B [0.5, 1.2) s, C [1.2, 2.0) s -> start frames 0, 15, 36 on the 30-fps grid.
# "pad": output frame j shows source frame floor((j + 0.5) * 60 / 20) = 3 j + 1.
GOLDEN = {  # ratio -> (valid_len, number of sub-actions begun by the last shown source frame)
    0.25: (5, 1),  # last shown source frame 3*4+1 = 13 < 15
    0.5: (10, 2),  # 3*9+1 = 28 in [15, 36)
    0.75: (15, 3),  # 3*14+1 = 43 >= 36
    1.0: (20, 3),
}
# frame labels at OR 1: A covers source 0..14 -> j 0..4; B 15..35 -> j 5..11; C 36..59 -> j 12..19
GOLDEN_FRAMES = ["A"] * 5 + ["B"] * 7 + ["C"] * 8


def golden_root(tmp_path, n_train=4):
    frames = [
        frame_label("c move", 1.2, 2.0),
        frame_label("a move", 0.0, 0.5),
        frame_label("b move", 0.5, 1.2),
    ]
    recs = {sid: record(sid, 2.0, "abc action", frames) for sid in range(1, n_train + 1)}
    write_split(tmp_path, "train.json", recs)
    write_split(tmp_path, "val.json", {900: record(900, 2.0, "abc action", frames)})
    for sid in [*recs, 900]:
        write_motion(tmp_path / "motion", f"SYN/SYN/{sid}_poses.npz", ramp_joints(60, seed=sid))
    return tmp_path


def make_dm(root, **kw):
    kw = {
        "num_frames": T,
        "merge_threshold": None,
        "batch_size": 8,
        "random_rot": False,
        "cache_dir": str(root / "cache"),
        **kw,
    }
    return BabelDataModule(root=str(root), **kw)


def test_properties_available_after_construction(tmp_path):
    dm = make_dm(golden_root(tmp_path))
    assert dm.num_classes == 1 and dm.in_channels == 4 and dm.num_joints == 25
    assert dm.label_maps == {"actions": ["abc action"], "sub_actions": ["none", "a move", "b move", "c move"]}
    assert dm.num_sub_actions == 4 and dm.max_sub_actions == 3 and dm.test_ratios == [0.25, 0.5, 0.75, 1.0]
    saved = json.loads((dm.prepared.cache_path / "label_maps.json").read_text())
    assert saved == dm.label_maps


@pytest.mark.parametrize("ratio", sorted(GOLDEN))
def test_pad_policy_hides_every_frame_after_the_cut(tmp_path, ratio):
    dm = make_dm(golden_root(tmp_path), test_ratios=[ratio])
    (loader,) = dm.test_dataloader()
    batch = next(iter(loader))
    valid, n_sub = GOLDEN[ratio]
    assert valid == math.ceil(ratio * T)
    x, frames = batch["x"][0], batch["frame_labels"][0]
    assert batch["valid_len"].tolist() == [valid] and batch["ratio"].tolist() == [ratio]
    assert torch.all(x[:, valid:] == 0)
    assert torch.all(x[:3, :valid].abs().sum(dim=(0, 2, 3)) > 0)  # every observed frame carries joints
    assert torch.all(frames[valid:] == IGNORE_INDEX)
    names = dm.label_maps["sub_actions"]
    expected = [names.index(f"{c.lower()} move") for c in GOLDEN_FRAMES[:valid]]
    assert frames[:valid].tolist() == expected
    assert batch["sub_labels"][0].tolist() == [1, 2, 3][:n_sub] + [NONE_INDEX] * (3 - n_sub)
    assert batch["sub_mask"][0].tolist() == [True] * n_sub + [False] * (3 - n_sub)
    # timestamp channel: output frame j shows source frame 3 j + 1, i.e. (3 j + 1) / 30 s
    t = x[3, :, 0, 0]
    np.testing.assert_allclose(t[:valid].numpy(), (3 * np.arange(valid) + 1) / 30.0, rtol=1e-6)


@pytest.mark.parametrize(("ratio", "n_sub", "last_src"), [(0.25, 1, 14), (0.5, 2, 29), (1.0, 3, 58)])
def test_resample_policy_crops_then_resamples(tmp_path, ratio, n_sub, last_src):
    # crop ceil(r * 60) source frames and resample them to T: last shown = floor(19.5 * crop / 20)
    dm = make_dm(golden_root(tmp_path), or_policy="resample", test_ratios=[ratio])
    batch = next(iter(dm.test_dataloader()[0]))
    assert batch["valid_len"].tolist() == [T]
    assert batch["x"][0, 3, -1, 0].item() == pytest.approx(last_src / 30.0)
    assert batch["sub_mask"][0].sum().item() == n_sub
    assert (batch["frame_labels"][0] != IGNORE_INDEX).all()


def test_batch_format_matches_batch_module(tmp_path):
    dm = make_dm(write_tiny_dataset(tmp_path), batch_size=4, random_rot=True)
    batch = next(iter(dm.train_dataloader()))
    assert tuple(batch) == BATCH_KEYS
    n, L = 4, dm.max_sub_actions
    shapes = {
        "x": (n, 4, T, 25, 1),
        "y": (n,),
        "sub_labels": (n, L),
        "sub_mask": (n, L),
        "frame_labels": (n, T),
        "valid_len": (n,),
        "sid": (n,),
        "ratio": (n,),
    }
    dtypes = {"x": torch.float32, "sub_mask": torch.bool, "ratio": torch.float32}
    for key in BATCH_KEYS:
        assert tuple(batch[key].shape) == shapes[key], key
        assert batch[key].dtype == dtypes.get(key, torch.int64), key
    assert ((batch["y"] >= 0) & (batch["y"] < dm.num_classes)).all()
    assert (batch["sub_labels"][~batch["sub_mask"]] == NONE_INDEX).all()
    assert (batch["sub_labels"][batch["sub_mask"]] > 0).all()
    assert BabelDataModule(
        root=str(tmp_path),
        cache_dir=str(tmp_path / "cache"),
        merge_threshold=None,
        use_timestamp=False,
        num_frames=8,
    ).dataset("train", 1.0)[0]["x"].shape == (3, 8, 25, 1)


def test_transition_removed_and_overlap_rule(tmp_path):
    frames = [
        frame_label("a move", 0.0, 1.0),
        frame_label("transition", 0.9, 1.1),
        frame_label("b move", 0.5, 2.0),
    ]
    write_split(tmp_path, "train.json", {1: record(1, 2.0, "x action", frames)})
    write_split(tmp_path, "val.json", {2: record(2, 2.0, "x action", frames)})
    for sid in (1, 2):
        write_motion(tmp_path / "motion", f"SYN/SYN/{sid}_poses.npz", ramp_joints(60))
    dm = make_dm(tmp_path, num_frames=60, val_fraction=0.0)
    item = dm.dataset("test", 1.0)[0]
    names = dm.label_maps["sub_actions"]
    assert "transition" not in names
    a, b = names.index("a move"), names.index("b move")
    # a covers source frames 0..29, b 15..59 and began later, so b wins on 15..29
    assert item["frame_labels"].tolist() == [a] * 15 + [b] * 45
    assert item["sub_labels"][item["sub_mask"]].tolist() == [a, b]


def test_splits_seeded_disjoint_and_babel_val_is_test(tmp_path):
    root = write_tiny_dataset(tmp_path, n_train=20, n_val=5)
    dm = make_dm(root, val_fraction=0.25, split_seed=3)
    sid = dm.prepared.arrays["sid"]
    s = {k: set(sid[v].tolist()) for k, v in dm.split_indices.items()}
    assert len(s["val"]) == 5 and len(s["train"]) == 15 and not s["train"] & s["val"]
    assert s["train"] | s["val"] == set(range(101, 121))
    assert s["test"] == set(range(121, 126))  # BABEL val.json; test.json (126, 127) never used
    assert s == {
        k: set(sid[v].tolist())
        for k, v in make_dm(root, val_fraction=0.25, split_seed=3).split_indices.items()
    }
    other = make_dm(root, val_fraction=0.25, split_seed=4).split_indices["val"]
    assert set(sid[other].tolist()) != s["val"]
    val_batch = next(iter(make_dm(root, val_fraction=0.25, split_seed=3, val_ratio=0.5).val_dataloader()))
    assert val_batch["ratio"].unique().tolist() == [0.5]


def test_cache_reused_and_key_changes(tmp_path, monkeypatch):
    root = golden_root(tmp_path)
    first = make_dm(root).prepared
    assert (first.cache_path / "meta.json").is_file()

    def no_rebuild(*a, **k):
        raise AssertionError("cache not reused")

    monkeypatch.setattr(prep, "_build", no_rebuild)
    again = make_dm(root, num_frames=7, test_ratios=[0.5], or_policy="resample").prepared
    assert again.cache_path == first.cache_path
    np.testing.assert_array_equal(again.arrays["joints"], first.arrays["joints"])
    monkeypatch.undo()
    assert make_dm(root, label_level="act_cat").prepared.cache_path != first.cache_path
    write_motion(root / "motion", "SYN/SYN/1_poses.npz", ramp_joints(60, seed=99))
    assert make_dm(root).prepared.cache_path != first.cache_path
    assert not list((root / "cache").rglob("*.tmp"))


def test_same_size_replacement_with_mtime_restored_rebuilds(tmp_path):
    # rsync -a / cp -p: same size, same mtime, other bytes; the old (size, mtime) key reused the stale cache
    root = golden_root(tmp_path)
    first = make_dm(root).prepared
    path = root / "motion" / "SYN/SYN/1_poses.npz"
    st = path.stat()
    write_motion(root / "motion", "SYN/SYN/1_poses.npz", ramp_joints(60, seed=99) + 5.0)
    os.utime(path, ns=(st.st_atime_ns, st.st_mtime_ns))
    assert path.stat().st_size == st.st_size and path.stat().st_mtime_ns == st.st_mtime_ns
    again = make_dm(root).prepared
    assert again.cache_path != first.cache_path
    sid = list(again.arrays["sid"]).index(1)
    lo, hi = again.arrays["offsets"][sid : sid + 2]
    new = ramp_joints(60, seed=99) + 5.0
    np.testing.assert_allclose(again.arrays["joints"][lo:hi], new - new[0, 1], atol=0.05)


def test_content_hashes_are_memoised_and_cache_files_are_tidy(tmp_path, monkeypatch):
    import sasi_zoo.data.cache as cache

    root = golden_root(tmp_path)
    orphan = root / "cache" / ".samples.npz.x1y2.tmp"
    orphan.parent.mkdir(parents=True)
    orphan.write_bytes(b"left by a killed writer")
    first = make_dm(root).prepared
    assert not orphan.exists()  # removed when the cache was opened (under its lock)
    mask = os.umask(0)
    os.umask(mask)
    written = [*first.cache_path.iterdir(), root / "cache" / "fingerprints.json", root / "cache" / ".lock"]
    assert {p.name for p in written} >= {"samples.npz", "label_maps.json", "meta.json"}
    for p in written:  # normal permissions, not mkstemp's 0600
        assert stat.S_IMODE(p.stat().st_mode) == 0o666 & ~mask, p

    def no_hashing(*a, **k):
        raise AssertionError("file hashed again")

    monkeypatch.setattr(cache.hashlib, "blake2b", no_hashing)
    assert make_dm(root).prepared.cache_path == first.cache_path  # every hash came from the memo
    write_motion(root / "motion", "SYN/SYN/2_poses.npz", ramp_joints(60, seed=7))
    with pytest.raises(AssertionError, match="hashed again"):  # a rewritten file is hashed again
        _ = make_dm(root).prepared


def test_top_k_and_min_count_drop_other_classes(tmp_path):
    root = write_tiny_dataset(tmp_path, n_train=7, n_val=3)  # train classes cycle: counts 3, 2, 2
    dm = make_dm(root, num_classes=1)
    assert dm.label_maps["actions"] == ["pick up box"] and dm.num_classes == 1
    assert dm.prepared.summary["samples"] == {"train": 3, "test": 1}
    assert make_dm(root, min_count=3).label_maps["actions"] == ["pick up box"]


def test_label_merging_in_the_datamodule(tmp_path):
    root = write_tiny_dataset(tmp_path)
    plain, merged = make_dm(root), make_dm(root, merge_threshold=0.8)
    assert "stand up" in plain.label_maps["sub_actions"]
    # all-MiniLM-L6-v2 puts "stand" and "stand up" above 0.8 cosine; both occur 4 times, the shorter names it
    groups = merged.prepared.summary["label_groups"]
    assert groups == {"actions": {}, "sub_actions": {"stand": ["stand", "stand up"]}}
    assert set(merged.label_maps["sub_actions"]) == set(plain.label_maps["sub_actions"]) - {"stand up"}
    assert merged.label_maps["actions"] == plain.label_maps["actions"]
    assert merged.prepared.cache_path != plain.prepared.cache_path


def test_synthesize_if_missing_calls_the_generator(tmp_path, monkeypatch):
    import sys
    import types

    seen = {}

    def fake_writer(out_dir, num_sequences=None, seed=0):
        seen.update(out=str(out_dir), n=num_sequences, seed=seed)
        return write_tiny_dataset(tmp_path / "syn")

    monkeypatch.setitem(
        sys.modules, "sasi_zoo.data.synthetic", types.SimpleNamespace(write_synthetic_babel=fake_writer)
    )
    dm = make_dm(tmp_path / "syn", synthesize_if_missing=True, synth_num_sequences=18, synth_seed=5)
    assert dm.num_classes == 3 and seen == {"out": str(tmp_path / "syn"), "n": 18, "seed": 5}


def test_bad_arguments_are_refused(tmp_path):
    with pytest.raises(ValueError, match="or_policy"):
        make_dm(tmp_path, or_policy="crop")
    with pytest.raises(ValueError, match=r"observation ratio must be in \(0, 1\]"):
        make_dm(tmp_path, test_ratios=[0.0])
    with pytest.raises(ValueError, match="label_level"):
        make_dm(tmp_path, label_level="raw_label")


def test_ctrgcn_rotation_conventions():
    from sasi_zoo.data.transforms import RandomRotation, rotation_matrix

    # CTR-GCN's rz for az = pi/2 is [[0, 1, 0], [-1, 0, 0], [0, 0, 1]]: x-axis -> -y
    np.testing.assert_allclose(rotation_matrix([0, 0, np.pi / 2]) @ [1, 0, 0], [0, -1, 0], atol=1e-12)
    # rx for ax = pi/2 is [[1, 0, 0], [0, 0, 1], [0, -1, 0]]: y-axis -> -z
    np.testing.assert_allclose(rotation_matrix([np.pi / 2, 0, 0]) @ [0, 1, 0], [0, 0, -1], atol=1e-12)
    joints = ramp_joints(6)
    joints[4:] = 0.0
    torch.manual_seed(0)
    out = RandomRotation(0.3)(joints)
    assert not np.allclose(out, joints) and np.all(out[4:] == 0)
    np.testing.assert_allclose(np.linalg.norm(out, axis=-1), np.linalg.norm(joints, axis=-1), rtol=1e-5)
    # composed of three rotations of at most 0.3 rad each, so its angle is at most 0.9 rad (triangle
    # inequality of the rotation angle); recover it from a rotated unit basis
    for _ in range(20):
        r = RandomRotation(0.3)(np.eye(3)).T
        assert np.arccos(np.clip((np.trace(r) - 1) / 2, -1, 1)) <= 0.9 + 1e-9


def test_train_sequence_without_holistic_text_is_dropped_not_a_crash(tmp_path):
    # at label_level="act_cat" a sequence label without act_cat has no holistic text; its frame labels
    # (here a category used nowhere else) must not be looked up in the merge map
    root = write_tiny_dataset(tmp_path)
    path = root / "babel_v1.0_release" / "train.json"
    recs = json.loads(path.read_text())
    first = next(iter(recs.values()))
    first["seq_ann"]["labels"][0]["act_cat"] = None
    first["frame_ann"]["labels"][0]["act_cat"] = ["uniquecat"]
    path.write_text(json.dumps(recs))
    dm = make_dm(root, label_level="act_cat")
    assert "uniquecat" not in dm.label_maps["sub_actions"]
    assert dm.prepared.summary["samples"]["train"] == 11


def _edit_train(root, fn):
    path = root / "babel_v1.0_release" / "train.json"
    recs = json.loads(path.read_text())
    fn(recs)
    path.write_text(json.dumps(recs))


def _far_joints(root):
    write_motion(root / "motion", "SYN/SYN/1_poses.npz", ramp_joints(60) + 7e4)  # finite, beyond float16


def _outside_root(root):
    write_motion(root, "elsewhere/1_poses.npz", ramp_joints(60))  # a valid file outside motion/
    _edit_train(root, lambda r: r["1"].update(feat_p="../elsewhere/1_poses.npz"))


def _huge_sid(root):
    big = 2**63
    _edit_train(root, lambda r: r.update({str(big): {**r.pop("1"), "babel_sid": big}}))


HOSTILE = {  # issue 13: each trained on a wrong input, crashed without naming the sequence, or read outside
    "float16_overflow": (_far_joints, "out_of_range", "sid 1: "),
    "feat_p_outside_root": (_outside_root, "bad_path", "sid 1: feat_p '../elsewhere/1_poses.npz'"),
    "feat_p_nul": (
        lambda r: _edit_train(r, lambda d: d["1"].update(feat_p="SYN/\x00.npz")),
        "bad_path",
        "NUL",
    ),
    "sid_2_63": (_huge_sid, "bad_field", "2**63"),
    "dur_mismatch": (
        lambda r: _edit_train(r, lambda d: d["1"].update(dur=2.6)),
        "duration_mismatch",
        "sid 1",
    ),
}


@pytest.mark.parametrize("case", sorted(HOSTILE))
def test_hostile_sequences_are_named_and_skippable(tmp_path, case):
    root = golden_root(tmp_path)
    mutate, kind, needle = HOSTILE[case]
    mutate(root)
    with pytest.raises(BabelDataError) as err:
        _ = make_dm(root).num_classes
    assert "train.json" in str(err.value) and needle in str(err.value), str(err.value)
    with pytest.warns(UserWarning, match=rf"skipped 1 bad sequence\(s\) \(1 {kind}\)"):
        skipped = make_dm(root, skip_bad=True).prepared
    assert skipped.summary["samples"] == {"train": 3, "test": 1}
    assert np.isfinite(skipped.arrays["joints"]).all()


def test_dur_tolerance_and_large_sane_coordinates(tmp_path):
    root = golden_root(tmp_path)  # 2 s of motion per sequence
    _edit_train(root, lambda d: d["1"].update(dur=2.45))  # within max(0.5 s, 5 %)
    write_motion(root / "motion", "SYN/SYN/2_poses.npz", ramp_joints(60) + 900.0)  # 900 m: still in range
    joints = make_dm(root).prepared.arrays["joints"]
    assert np.isfinite(joints).all() and np.abs(joints).max() < 100  # centred on the first frame


def test_empty_splits_fail_early_and_check_says_so(tmp_path):
    from sasi_zoo.data import check_dataset

    root = golden_root(tmp_path)
    write_split(root, "val.json", {})
    with pytest.raises(BabelDataError, match=r"val\.json: no usable test sample \(0 sequence"):
        _ = make_dm(root).num_classes
    write_split(root, "train.json", {})  # the old code linked num_classes = 0 (a division by zero later)
    with pytest.raises(BabelDataError, match=r"train\.json: no usable train sample.*data check"):
        _ = make_dm(root).num_classes
    report = check_dataset(root, merge_threshold=None, cache_dir=root / "cache")
    assert not report.ok and len(report.problems) == 2  # the old check said "problems: 0" for 0 samples
    assert "problems: 2" in report.format()


def test_unreadable_files_are_counted_as_files_not_sequences(tmp_path):
    root = golden_root(tmp_path)
    write_split(root, "test.json", '{"7": {"babel_sid": 7,')  # truncated; BABEL's test.json is never a target
    with pytest.warns(
        UserWarning, match=r"skipped 0 bad sequence\(s\) and 1 whole file\(s\) \(every sequence of"
    ):
        _ = make_dm(root, skip_bad=True).prepared
    (root / "babel_v1.0_release" / "train.json").write_bytes(b'{"1": "caf\xe9"}')  # Latin-1, not UTF-8
    with pytest.raises(BabelDataError, match=r"train\.json: not UTF-8 text"):
        _ = make_dm(root).num_classes
