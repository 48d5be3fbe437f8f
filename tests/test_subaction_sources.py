"""Action-level error injection for Table III (golden rates over many draws) and the sources."""

from __future__ import annotations

import pytest
import torch

from sasi_zoo.core.batch import IGNORE_INDEX
from sasi_zoo.tasks.subaction_sources import GroundTruthSource, corrupt_sequence, inject_errors

K = 1001  # "none" + 1000 classes: a random wrong class almost never equals a true one by chance


def lcs(a: list[int], b: list[int]) -> int:
    """Longest common subsequence: the ground-truth sub-actions that survived, in order."""
    prev = [0] * (len(b) + 1)
    for x in a:
        cur = [0]
        for j, y in enumerate(b):
            cur.append(prev[j] + 1 if x == y else max(prev[j + 1], cur[j]))
        prev = cur
    return prev[-1]


@pytest.mark.parametrize("accuracy", [0.2, 0.4, 0.6, 0.8])
def test_expected_per_action_accuracy_and_length(accuracy):
    gt = [11, 22, 33, 44, 55]
    draws = [corrupt_sequence(gt, accuracy, K, seed) for seed in range(3000)]
    kept = sum(lcs(gt, d) for d in draws) / (len(gt) * len(draws))
    # each sub-action is kept with probability `accuracy` (binomial sd over 15000 slots < 0.005)
    assert kept == pytest.approx(accuracy, abs=0.025)
    mean_len = sum(len(d) for d in draws) / len(draws)
    # wrong: 1/3 substituted (len 1), 1/3 deleted (0), 1/3 split into two (2): the mean length stays 5
    assert mean_len == pytest.approx(5.0, abs=0.12)  # sd of the mean ~0.03
    assert any(len(d) < 5 for d in draws) and any(len(d) > 5 for d in draws)
    assert all(0 not in d and all(1 <= c < K for c in d) for d in draws)


def test_error_kinds_each_a_third():
    gt = [7]
    draws = [corrupt_sequence(gt, 0.0, K, seed) for seed in range(3000)]
    assert all(d != gt for d in draws)
    shares = [sum(len(d) == n for d in draws) / 3000 for n in (0, 1, 2)]
    assert shares == pytest.approx([1 / 3, 1 / 3, 1 / 3], abs=0.03)
    assert all(c != 7 for d in draws for c in d)  # substitutes are always another class


def test_wrong_classes_are_uniform_over_the_other_classes():
    counts = torch.zeros(5, dtype=torch.long)
    for seed in range(3000):
        for c in corrupt_sequence([2], 0.0, 5, seed):
            counts[c] += 1
    assert counts[0] == 0 and counts[2] == 0
    share = counts[[1, 3, 4]].float() / counts.sum()
    assert share.tolist() == pytest.approx([1 / 3] * 3, abs=0.04)


def test_perfect_accuracy_is_the_identity_and_draws_are_seeded():
    gt = [3, 1, 4, 1, 5]
    assert corrupt_sequence(gt, 1.0, K, 0) == gt
    assert corrupt_sequence(gt, 0.5, K, 7) == corrupt_sequence(gt, 0.5, K, 7)
    assert any(corrupt_sequence(gt, 0.5, K, 7) != corrupt_sequence(gt, 0.5, K, s) for s in range(8, 12))


def test_a_shorter_prefix_gets_the_same_errors():
    gt = [5, 6, 7, 8, 9, 10]
    for seed in range(50):
        full = corrupt_sequence(gt, 0.5, K, seed)
        prefix = corrupt_sequence(gt[:3], 0.5, K, seed)
        assert full[: len(prefix)] == prefix


def test_batch_injection_pads_with_none_and_masks():
    labels = torch.tensor([[4, 5, 6, 0], [7, 0, 0, 0]])
    mask = labels > 0
    out, out_mask = inject_errors(labels, mask, 0.0, K, torch.tensor([1, 2]))
    assert out.shape == out_mask.shape and out.shape[0] == 2
    assert (out[~out_mask] == 0).all()
    for i, seed in enumerate([1, 2]):
        expect = corrupt_sequence(labels[i][mask[i]].tolist(), 0.0, K, seed)
        assert out[i][out_mask[i]].tolist() == expect
    same, same_mask = inject_errors(labels, mask, 1.0, K, torch.tensor([1, 2]))
    assert torch.equal(same, labels) and torch.equal(same_mask, mask)
    with pytest.raises(ValueError, match="in \\[0, 1\\]"):
        inject_errors(labels, mask, 1.5, K, torch.tensor([1, 2]))


def test_ground_truth_source_seeds_by_sample_id():
    src = GroundTruthSource(K, accuracy=0.4, seed=3)
    batch = {
        "sub_labels": torch.tensor([[4, 5, 6], [4, 5, 6]]),
        "sub_mask": torch.ones(2, 3, dtype=torch.bool),
        "sid": torch.tensor([10, 10]),
        "frame_labels": torch.zeros(2, 8, dtype=torch.long),
    }
    out = src(batch)
    assert torch.equal(out["sub_labels"][0], out["sub_labels"][1])  # same sequence id, same errors
    again = src(batch)
    assert torch.equal(out["sub_labels"], again["sub_labels"])  # the same at every epoch


@pytest.mark.parametrize("seg_frames", [None, 16, 24])
def test_segmenter_source_never_reads_frames_after_the_observed_prefix(tmp_path, seg_frames):
    """Same or other segmenter frame count (resampled): the unobserved frames cannot change the output."""
    from sasi_zoo.models import tiny_config
    from sasi_zoo.tasks.segmentation import SegmentationTask
    from sasi_zoo.tasks.subaction_sources import SegmenterSource

    torch.manual_seed(0)
    cfg = tiny_config("fact")
    sizes = {k: cfg.pop(k) for k in ("num_sub_actions", "max_sub_actions")}
    task = SegmentationTask(model="fact", model_args=cfg, in_channels=3, **sizes)
    path = tmp_path / "seg.ckpt"
    torch.save({"hyper_parameters": dict(task.hparams), "state_dict": task.state_dict()}, path)
    source = SegmenterSource(str(path), sizes["num_sub_actions"], seg_frames)

    x, _ = task.net.example_inputs(batch_size=2, num_frames=16)
    valid_len = torch.tensor([16, 7])
    noisy = x.clone()
    noisy[1, :, 7:] = 100 * torch.randn_like(noisy[1, :, 7:])
    a = source({"x": x, "valid_len": valid_len})
    b = source({"x": noisy, "valid_len": valid_len})
    for key in ("sub_labels", "sub_mask", "frame_labels"):
        torch.testing.assert_close(a[key], b[key])
    assert (a["frame_labels"][1, 7:] == IGNORE_INDEX).all() and (a["frame_labels"][1, :7] >= 0).all()


def _with_unsegmented(tmp_path):
    """The tiny dataset plus sequences with ``frame_ann: null`` in train.json and val.json; their holistic
    texts are the classes of the segmented sequences, so each one is also a valid target."""
    import json

    from data_fixtures import SCRIPTS, ramp_joints, record, write_motion, write_tiny_dataset

    root = write_tiny_dataset(tmp_path)
    unsegmented = {}
    for name, first in (("train.json", 900), ("val.json", 950)):
        path = root / "babel_v1.0_release" / name
        recs = json.loads(path.read_text())
        for k, action in enumerate([*SCRIPTS, *SCRIPTS]):
            rec = record(first + k, 2.0, action, None)
            write_motion(root / "motion", rec["feat_p"], ramp_joints(60, seed=first + k))
            recs[str(first + k)] = rec
            unsegmented[first + k] = action
        path.write_text(json.dumps(recs))
    return root, unsegmented


@pytest.mark.parametrize(
    "config",
    [
        {"merge_threshold": None},
        {"merge_threshold": 0.5},
        {"merge_threshold": 0.8, "merge_method": "embedding"},
        {"merge_threshold": None, "label_level": "act_cat"},
    ],
)
def test_ground_truth_source_never_holds_the_label_of_an_unsegmented_sequence(tmp_path, config):
    """Issue 9 item 3: with ``frame_ann: null`` the founding code used the sequence label as the single
    sub-action, so Table III's ground-truth source fed the holistic target into SASI."""
    from sasi_zoo.data import BabelDataModule

    root, unsegmented = _with_unsegmented(tmp_path)
    dm = BabelDataModule(
        root=str(root), num_frames=16, batch_size=64, random_rot=False, test_ratios=[1.0],
        cache_dir=str(root / "cache"), **config,
    )  # fmt: skip
    dm.setup("fit")
    maps = dm.label_maps
    seen = 0
    for loader in (dm.train_dataloader(), dm.val_dataloader(), *dm.test_dataloader()):
        for batch in loader:
            for accuracy in (1.0, 0.4):
                out = GroundTruthSource(dm.num_sub_actions, accuracy=accuracy)(batch)
                for i, sid in enumerate(batch["sid"].tolist()):
                    if sid not in unsegmented:
                        continue
                    seen += accuracy == 1.0
                    action = maps["actions"][int(batch["y"][i])]
                    given = [
                        maps["sub_actions"][j] for j in out["sub_labels"][i][out["sub_mask"][i]].tolist()
                    ]
                    assert action not in given and given == []
                    assert (out["frame_labels"][i] == IGNORE_INDEX).all()  # no segmentation is known
    assert seen == len(unsegmented)  # every unsegmented sequence is still a recognition sample


def test_segmenter_skips_unsegmented_sequences(tmp_path):
    """Their frames are all IGNORE_INDEX; the founding segmenter losses raised on such a sample."""
    from sasi_zoo.data import BabelDataModule
    from sasi_zoo.models import tiny_config
    from sasi_zoo.tasks.segmentation import SegmentationTask, segmented_samples

    root, unsegmented = _with_unsegmented(tmp_path)
    dm = BabelDataModule(
        root=str(root), num_frames=16, batch_size=64, random_rot=False, merge_threshold=None,
        cache_dir=str(root / "cache"),
    )  # fmt: skip
    dm.setup("fit")
    batch = next(iter(dm.train_dataloader()))
    kept = segmented_samples(batch)
    keep = [sid not in unsegmented for sid in batch["sid"].tolist()]
    assert kept["sid"].tolist() == [s for s, k in zip(batch["sid"].tolist(), keep) if k]
    assert 0 < len(kept["sid"]) < len(batch["sid"]) and kept["x"].shape[0] == len(kept["sid"])
    only_unsegmented = {k: v[[not k_ for k_ in keep]] for k, v in batch.items()}
    assert segmented_samples(only_unsegmented) is None
    cfg = tiny_config("framewise")
    cfg.pop("num_sub_actions"), cfg.pop("max_sub_actions")
    torch.manual_seed(0)
    task = SegmentationTask(
        model="framewise", model_args=cfg, in_channels=dm.in_channels, num_sub_actions=dm.num_sub_actions,
        max_sub_actions=dm.max_sub_actions,
    )  # fmt: skip
    loss = task.training_step(batch, 0)
    assert torch.isfinite(loss) and loss > 0
    assert task.training_step(only_unsegmented, 0) is None


def test_segmenter_resampling_follows_the_data_layers_nearest_frame_rule() -> None:
    import numpy as np

    from sasi_zoo.data.samples import nearest_indices
    from sasi_zoo.models.sasi_pipeline import nearest_frames, resampled_length

    for src, dst in ((500, 250), (48, 64), (64, 48), (7, 3), (3, 7)):
        idx = nearest_frames(src, dst)
        assert idx.tolist() == nearest_indices(src, dst).tolist()
        for valid in range(1, src + 1):  # the resampled frames that show only observed input, at least one
            expected = max(1, int(np.sum(idx.numpy() < valid)))
            assert resampled_length(valid, src, dst) == expected
            assert int(resampled_length(torch.tensor([valid]), src, dst)) == expected
