"""The synthetic BABEL-format benchmark: schema, determinism, grammar properties, kinematic sanity."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from sasi_zoo.core.skeleton import NTU25, NTU25_JOINT_NAMES
from sasi_zoo.data.synthetic import ACTIONS, PRIMITIVES, RELEASE_DIR, write_synthetic_babel
from sasi_zoo.data.synthetic.compose import FPS_CHOICES, Plan, Style, check_chain, render
from sasi_zoo.data.synthetic.grammar import CLASS_WEIGHTS, RANK_ORDER, expand_action
from sasi_zoo.data.synthetic.labels import SEQ_LABELS, SUB_LABELS, TRANSITION, process_label
from sasi_zoo.data.synthetic.primitives import POSTURES, Ctx
from sasi_zoo.data.synthetic.skeleton import DOF, NUM_DOFS, Body, forward_kinematics, sample_body

N = 48
DENSE = ("train", "val", "test")


@pytest.fixture(scope="module")
def synth_root(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_synthetic_babel(tmp_path_factory.mktemp("synth"), num_sequences=N, seed=3)


def _load(root: Path, split: str) -> dict:
    return json.loads((root / RELEASE_DIR / f"{split}.json").read_text())


def test_inventory_sizes_and_labels_cover_everything():
    assert len(PRIMITIVES) >= 40
    assert len(ACTIONS) >= 24
    assert set(SUB_LABELS) == set(PRIMITIVES)
    assert set(SEQ_LABELS) == {a.name for a in ACTIONS}
    used = set().union(*(a.grammar.leaves() for a in ACTIONS))
    assert used <= set(PRIMITIVES)
    assert len(used) >= 40
    assert sorted(RANK_ORDER) == sorted(a.name for a in ACTIONS)
    assert CLASS_WEIGHTS.max() / CLASS_WEIGHTS.min() > 10  # long-tailed
    first_cats = [SEQ_LABELS[a.name][0][0] for a in ACTIONS]
    assert len(set(first_cats)) == len(ACTIONS)  # label_level="act_cat" keeps every holistic class


def test_every_grammar_yields_legal_chains():
    rng = np.random.default_rng(0)
    for action in ACTIONS:
        for _ in range(30):
            chain = expand_action(action, rng)
            assert chain, action.name
            check_chain(chain)  # raises on a posture violation
            if action.single:
                assert len(chain) == 1


def test_holistic_actions_share_first_sub_actions():
    """Early recognition must be hard: many actions can open with the same primitive."""
    openers: dict[str, list[str]] = {}
    for a in ACTIONS:
        if not a.single:
            for p in a.grammar.first() - {""}:
                openers.setdefault(p, []).append(a.name)
    shared = {p: names for p, names in openers.items() if len(names) >= 2}
    assert len(shared) >= 6
    assert max(len(v) for v in shared.values()) >= 6  # e.g. "walk" opens many actions


def test_order_twins_share_primitives_but_not_order():
    """Pooled motion statistics cannot tell twins apart; the sub-action order can."""
    by_name = {a.name: a.grammar for a in ACTIONS}
    assert by_name["greet_friend"].leaves() == by_name["hail_taxi"].leaves()
    assert by_name["greet_friend"].first() != by_name["hail_taxi"].first()
    swap = {"pick_up": "put_down", "put_down": "pick_up"}
    assert {swap.get(p, p) for p in by_name["fetch_object"].leaves()} == by_name["put_object_away"].leaves()
    # put_down is pick_up played backwards: the same joint angles at phase 1 - u
    u = np.linspace(0.0, 1.0, 31)
    poses = []
    for name, phase in (("pick_up", 1.0 - u), ("put_down", u)):
        ctx = Ctx(
            t=1.5 * phase, u=phase, dur=1.5, rng=np.random.default_rng(0), amp=1.0, start=POSTURES["stand"]
        )
        PRIMITIVES[name].fn(ctx)
        poses.append(ctx.pose)
    np.testing.assert_allclose(poses[0], poses[1], atol=1e-12)
    assert np.ptp(poses[1], axis=0).max() > 1.0  # a real movement, not a constant pose
    assert not np.allclose(poses[1], poses[1][::-1])  # and not symmetric in time by itself


def test_process_label_is_light_lemmatisation():
    assert process_label("Walking forward.") == "walk forward"
    assert process_label("hopping left") == "hop left"
    assert process_label("sits down") == "sit down"
    assert process_label("lying still") == "lie still"


def test_forward_kinematics_hand_worked():
    offsets = np.zeros((25, 3))
    j = {n: i for i, n in enumerate(NTU25_JOINT_NAMES)}
    offsets[j["spine_mid"]] = (0, 0, 0.3)
    offsets[j["spine_shoulder"]] = (0, 0, 0.2)
    offsets[j["r_shoulder"]] = (0.2, 0, 0)
    offsets[j["r_elbow"]] = (0, 0, -0.3)
    offsets[j["r_wrist"]] = (0, 0, -0.25)
    dofs = np.zeros((2, NUM_DOFS))
    dofs[1, DOF["r_sh_flex"]] = np.pi / 2  # arm straight forward
    dofs[1, DOF["root_yaw"]] = np.pi / 2  # facing -x after a left turn (forward y -> -x)
    pos = forward_kinematics(dofs, Body(offsets), np.array([[0, 0, 1.0], [1.0, 2.0, 1.0]]))
    assert np.allclose(pos[0, j["r_wrist"]], (0.2, 0, 1.5 - 0.55))
    # frame 1, by hand: shoulder at root + Rz(90)(0.2, 0, 0.5) = (1, 2, 1) + (0, 0.2, 0.5);
    # the arm points forward = Rz(90)(0, 1, 0) = (-1, 0, 0), 0.55 m long.
    assert np.allclose(pos[1, j["r_shoulder"]], (1.0, 2.2, 1.5))
    assert np.allclose(pos[1, j["r_wrist"]], (1.0 - 0.55, 2.2, 1.5))


def test_bone_lengths_constant_within_a_sequence():
    """Every NTU graph bone (not the FK tree: an independent check) keeps its length over time."""
    rng = np.random.default_rng(1)
    style = Style(body=sample_body(rng), amp=1.0, tempo=1.0)
    chain = ["walk", "turn_left", "sit_down", "eat", "stand_up", "lie_down", "sit_up", "get_up", "throw"]
    t, segs = 0.0, []
    for name in chain:
        segs.append((name, t, t + 1.5))
        t += 2.0
    joints = render(Plan(tuple(segs), 60, int(t * 60)), style, rng, noise=False)
    assert joints.shape == (int(t * 60), 25, 3) and joints.dtype == np.float32
    child, parent = np.array(NTU25.inward).T
    lengths = np.linalg.norm(joints[:, child] - joints[:, parent], axis=-1)
    assert lengths.min() > 0.02
    np.testing.assert_allclose(lengths, np.broadcast_to(lengths[0], lengths.shape), atol=2e-5)
    assert joints[..., 2].min() == pytest.approx(0.0, abs=1e-5)  # grounded, never below the floor
    assert np.abs(np.diff(joints, axis=0)).max() < 0.2  # no jumps between frames at 60 fps


def test_schema_matches_babel(synth_root: Path):
    sids = set()
    for split in DENSE:
        data = _load(synth_root, split)
        for key, rec in data.items():
            assert key == str(rec["babel_sid"]) and isinstance(rec["babel_sid"], int)
            assert key not in sids
            sids.add(key)
            assert set(rec) == {"babel_sid", "url", "feat_p", "dur", "seq_ann", "frame_ann"}
            assert rec["url"].endswith(f"{rec['babel_sid']:06d}.mp4")
            assert isinstance(rec["dur"], float) and rec["dur"] > 0
            seq = rec["seq_ann"]
            assert set(seq) == {"babel_lid", "anntr_id", "mul_act", "labels"} and len(seq["labels"]) == 1
            lab = seq["labels"][0]
            assert set(lab) == {"seg_id", "raw_label", "proc_label", "act_cat"}
            hidden = split == "test"
            assert (lab["proc_label"] is None) == hidden and (lab["act_cat"] is None) == hidden
            if not hidden:
                assert isinstance(lab["act_cat"], list) and lab["proc_label"] == process_label(
                    lab["raw_label"]
                )
            frame = rec["frame_ann"]
            assert seq["mul_act"] == (frame is not None)
            if frame is None:
                continue
            for fl in frame["labels"]:
                assert set(fl) == {"seg_id", "raw_label", "proc_label", "act_cat", "start_t", "end_t"}
                assert isinstance(fl["start_t"], (int, float)) and isinstance(fl["end_t"], (int, float))
                assert 0 <= fl["start_t"] < fl["end_t"] <= rec["dur"] + 0.02
                assert (fl["raw_label"] is None) == hidden
    assert len(sids) == N
    sizes = [len(_load(synth_root, s)) for s in DENSE]
    assert sizes[0] > sizes[1] > 0 and sizes[2] > 0


def test_quirks_present(synth_root: Path):
    """frame_ann null, transitions, unsorted labels, int times, act_cat lists: as in the real files."""
    data = _load(synth_root, "train") | _load(synth_root, "val")
    frames = [r["frame_ann"] for r in data.values()]
    assert any(f is None for f in frames)
    labels = [fl for f in frames if f for fl in f["labels"]]
    assert any(fl["proc_label"] == TRANSITION for fl in labels)
    assert any(isinstance(fl["start_t"], int) for fl in labels)
    unsorted = [
        f
        for f in frames
        if f and [x["start_t"] for x in f["labels"]] != sorted(x["start_t"] for x in f["labels"])
    ]
    assert unsorted
    extra = _load(synth_root, "extra_train")
    assert extra and all(len(r["seq_anns"]) == 2 and len(r["frame_anns"]) == 2 for r in extra.values())


def test_motion_files(synth_root: Path):
    fps_seen = set()
    for split in (*DENSE, "extra_train"):
        for rec in _load(synth_root, split).values():
            with np.load(synth_root / "motion" / rec["feat_p"]) as z:
                joints, fps = z["joints"], float(z["fps"])
            assert joints.dtype == np.float32 and joints.shape[1:] == (25, 3)
            assert np.isfinite(joints).all()
            assert joints.shape[0] == pytest.approx(rec["dur"] * fps, abs=1.0)
            fps_seen.add(fps)
    assert fps_seen <= set(FPS_CHOICES) and len(fps_seen) >= 3


def test_files_load_through_the_reader(synth_root: Path):
    from sasi_zoo.data import load_motion, read_babel

    for split in (*DENSE, "extra_train"):
        seqs = read_babel(synth_root / RELEASE_DIR / f"{split}.json")
        assert seqs
        for seq in seqs[:5]:
            joints, _ = load_motion(synth_root / "motion" / seq.feat_p)
            assert joints.shape[1:] == (25, 3)
            assert joints.shape[0] == pytest.approx(30 * seq.duration, abs=2)


def test_deterministic_by_seed_and_resumable(tmp_path: Path):
    a = write_synthetic_babel(tmp_path / "a", num_sequences=6, seed=7)
    b = write_synthetic_babel(tmp_path / "b", num_sequences=6, seed=7)
    c = write_synthetic_babel(tmp_path / "c", num_sequences=6, seed=8)
    for split in (*DENSE, "extra_train"):
        assert (a / RELEASE_DIR / f"{split}.json").read_bytes() == (
            b / RELEASE_DIR / f"{split}.json"
        ).read_bytes()
    files_a = sorted(p.relative_to(a) for p in (a / "motion").rglob("*.npz"))
    assert files_a == sorted(p.relative_to(b) for p in (b / "motion").rglob("*.npz"))
    for rel in files_a:
        with np.load(a / rel) as za, np.load(b / rel) as zb:
            assert np.array_equal(za["joints"], zb["joints"])
    assert (a / RELEASE_DIR / "train.json").read_bytes() != (c / RELEASE_DIR / "train.json").read_bytes()
    # resume: a deleted motion file is rewritten identically, the rest untouched
    victim = a / files_a[0]
    before = {p: p.stat().st_mtime_ns for p in a.rglob("*") if p.is_file() and p != victim}
    victim.unlink()
    write_synthetic_babel(a, num_sequences=6, seed=7)
    with np.load(victim) as za, np.load(b / files_a[0]) as zb:
        assert np.array_equal(za["joints"], zb["joints"])
    assert {p: p.stat().st_mtime_ns for p in before} == before
    with pytest.raises(ValueError, match="already holds"):
        write_synthetic_babel(a, num_sequences=7, seed=7)
    with pytest.raises(ValueError, match="positive integer"):
        write_synthetic_babel(tmp_path / "d", num_sequences=0)


def test_text_classes_name_the_class_of_every_written_label(synth_root: Path):
    from sasi_zoo.data.synthetic.labels import text_classes

    truth = text_classes()
    for level, table in (("actions", SEQ_LABELS), ("sub_actions", SUB_LABELS)):
        owners: dict[str, set[str]] = {}
        for name, (_, paras) in table.items():
            for raw in paras:
                owners.setdefault(process_label(raw), set()).add(name)
        assert all(len(o) == 1 for o in owners.values())  # no text belongs to two classes of one vocabulary
        assert {t: next(iter(o)) for t, o in owners.items()} == truth[level]
    assert truth["sub_actions"]["sit down"] == "sit_down" and truth["actions"]["go for a jog"] == "go_jogging"
    for split in ("train", "val"):
        for rec in _load(synth_root, split).values():
            assert rec["seq_ann"]["labels"][0]["proc_label"] in truth["actions"]
            for lab in (rec["frame_ann"] or {"labels": []})["labels"]:
                assert lab["proc_label"] == TRANSITION or lab["proc_label"] in truth["sub_actions"]


def test_data_check_scores_label_merging_against_the_generator(synth_root: Path, tmp_path: Path):
    from sasi_zoo.data import check_dataset
    from sasi_zoo.data.merge_quality import level_quality
    from sasi_zoo.data.synthetic.labels import text_classes

    report = check_dataset(synth_root, cache_dir=tmp_path, merge_threshold=None)
    quality = report.summary["merge_quality"]
    merging = report.summary["label_merging"]
    for level in ("actions", "sub_actions"):
        # merging off: every text its own group, so purity 1 and one group per distinct training text
        assert quality[level]["purity"] == 1.0
        assert quality[level]["groups"] == merging[level]["train_texts"]
        assert quality[level] == level_quality(merging[level]["texts"], text_classes()[level])
    text = report.format()
    assert "label merging against the generator's ground truth (train.json occurrences):" in text
    assert f"  holistic: purity 1.000, {quality['actions']['groups']} groups for" in text
