"""Trivial baselines and statistics of a BABEL-format dataset (by default the synthetic benchmark).

Labels come from the shared :class:`sasi_zoo.data.BabelDataModule` (Sentence-BERT label merging included),
so they are exactly what the models see; train = the DataModule's ``train`` split (train.json minus the
validation hold-out), evaluation = its ``test`` split (BABEL ``val.json``) at each observation ratio, with
the sub-actions that have begun by then (``sub_labels``/``sub_mask`` of the batch).

Baselines (all but the last ignore the motion):

* ``majority``: the most frequent training class;
* ``first sub-action``: for each first sub-action, the most frequent training class that starts with it
  (the majority class for a first sub-action never seen in training);
* ``sub-action bag``: the observed sub-actions as a multiset (order ignored), looked up among the training
  sequences observed at the same ratio, backing off to the first sub-action;
* ``sub-action sequence`` (an upper reference from ground-truth sub-actions): the most frequent class of
  the training sequences whose observed sub-action sequence at the same ratio is exactly the observed one,
  backing off to the longest matching training prefix; at OR 100 % this is the full-sequence lookup;
* ``kinematic probe`` (motion only, no sub-actions): order-free statistics of the observed joints
  (:func:`kinematic_features`) into a logistic regression trained at the same ratio; a floor for what
  kinematics gives without temporal structure, not a model of the zoo.

Scores: top-1 (micro) and top-1 macro (mean per-class recall over the classes present in the test split).

    python benchmarks/trivial_baselines.py --root data/synthetic [--synthesize] [--num-sequences 3000]
"""

from __future__ import annotations

import argparse
import json
import os
import time
from collections import Counter, defaultdict
from pathlib import Path

os.environ.setdefault("HF_HUB_OFFLINE", "1")
os.environ.setdefault("TRANSFORMERS_OFFLINE", "1")

import numpy as np  # noqa: E402
import torch  # noqa: E402

RATIOS = (0.25, 0.5, 0.75, 1.0)


def kinematic_features(x: torch.Tensor, valid_len: torch.Tensor) -> np.ndarray:
    """Order-free statistics of the observed frames: heading-normalised joints (mean, std) and speed.

    ``x`` is ``(N, C, T, V, 1)``; joints are taken relative to each frame's spine-mid and rotated about
    z so that the first frame's left->right shoulder vector points along +x (the synthetic heading is
    random), then mean and standard deviation over the observed frames and the mean joint speed.
    """
    j = x[:, :3, :, :, 0].permute(0, 2, 3, 1).double().numpy()  # (N, T, V, 3)
    out = []
    for seq, n in zip(j, valid_len.tolist()):
        seq = seq[: max(n, 2)]
        sh = seq[0, 8] - seq[0, 4]
        a = -np.arctan2(sh[1], sh[0])
        rot = np.array([[np.cos(a), -np.sin(a), 0.0], [np.sin(a), np.cos(a), 0.0], [0.0, 0.0, 1.0]])
        rel = (seq - seq[:, 1:2]) @ rot.T
        speed = np.linalg.norm(np.diff(seq, axis=0), axis=-1).mean(0)
        height = seq[..., 2].mean(0) - seq[..., 2].min()
        out.append(np.concatenate([rel.mean(0).ravel(), rel.std(0).ravel(), speed, height]))
    return np.stack(out)


def collect(dm, split: str, ratio: float, features: bool = False):
    """Holistic labels, observed sub-action sequences (and kinematic features) of one split at one ratio."""
    loader = torch.utils.data.DataLoader(dm.dataset(split, ratio), batch_size=256, shuffle=False)
    ys, subs, feats = [], [], []
    for batch in loader:
        ys.append(batch["y"].numpy())
        for row, mask in zip(batch["sub_labels"].tolist(), batch["sub_mask"].tolist()):
            subs.append(tuple(s for s, m in zip(row, mask) if m))
        if features:
            feats.append(kinematic_features(batch["x"], batch["valid_len"]))
    y = np.concatenate(ys)
    return (y, subs, np.concatenate(feats)) if features else (y, subs)


def kinematic_probe(train: tuple[np.ndarray, np.ndarray], test_x: np.ndarray) -> np.ndarray:
    """Standardised features -> multinomial logistic regression (scikit-learn)."""
    from sklearn.linear_model import LogisticRegression
    from sklearn.pipeline import make_pipeline
    from sklearn.preprocessing import StandardScaler

    clf = make_pipeline(StandardScaler(), LogisticRegression(max_iter=3000, C=1.0))
    clf.fit(train[1], train[0])
    return clf.predict(test_x)


def _argmax(counter: Counter) -> int:
    return min(counter, key=lambda k: (-counter[k], k))


class PrefixTables:
    """Class counts of training sub-action sequences (exact, as multisets) and of all their prefixes."""

    def __init__(self, y: np.ndarray, subs: list[tuple[int, ...]]) -> None:
        self.exact: dict[tuple[int, ...], Counter] = defaultdict(Counter)
        self.bag: dict[tuple[int, ...], Counter] = defaultdict(Counter)
        self.prefix: dict[tuple[int, ...], Counter] = defaultdict(Counter)
        self.majority = _argmax(Counter(y.tolist()))
        for label, seq in zip(y.tolist(), subs):
            self.exact[seq][label] += 1
            self.bag[tuple(sorted(seq))][label] += 1
            for k in range(1, len(seq) + 1):
                self.prefix[seq[:k]][label] += 1

    def first(self, seq: tuple[int, ...]) -> int:
        return _argmax(self.prefix[seq[:1]]) if seq and seq[:1] in self.prefix else self.majority

    def ordered(self, seq: tuple[int, ...]) -> int:
        """The exact observed sequence, else the longest training prefix that matches it."""
        if seq in self.exact:
            return _argmax(self.exact[seq])
        for k in range(len(seq) - 1, 0, -1):
            if seq[:k] in self.prefix:
                return _argmax(self.prefix[seq[:k]])
        return self.majority

    def unordered(self, seq: tuple[int, ...]) -> int:
        key = tuple(sorted(seq))
        return _argmax(self.bag[key]) if key in self.bag else self.first(seq)


def scores(y: np.ndarray, pred: np.ndarray) -> tuple[float, float]:
    top1 = float((y == pred).mean())
    recalls = [float((pred[y == c] == c).mean()) for c in np.unique(y)]
    return top1, float(np.mean(recalls))


def dataset_stats(root: Path) -> dict:
    """Statistics of the annotation files themselves (before label merging)."""
    rel = root / "babel_v1.0_release"
    out: dict = {}
    durs, n_sub, cls = [], [], Counter()
    null_frames = transitions = frame_labels = 0
    for split in ("train", "val", "test"):
        data = json.loads((rel / f"{split}.json").read_text())
        out[f"sequences_{split}"] = len(data)
        for rec in data.values():
            durs.append(rec["dur"])
            if split != "test":
                cls[rec["seq_ann"]["labels"][0]["proc_label"]] += 1
            if rec["frame_ann"] is None:
                null_frames += 1
            elif split != "test":  # test.json labels are hidden
                labs = rec["frame_ann"]["labels"]
                t = sum(1 for x in labs if x["proc_label"] == "transition")
                frame_labels += len(labs)
                transitions += t
                n_sub.append(len(labs) - t)
    fps = Counter()
    for p in (root / "motion").rglob("*.npz"):
        with np.load(p) as z:
            fps[int(z["fps"])] += 1
    out.update(
        duration_s_mean=round(float(np.mean(durs)), 2),
        duration_s_median=round(float(np.median(durs)), 2),
        duration_s_min_max=[round(float(np.min(durs)), 2), round(float(np.max(durs)), 2)],
        hours=round(float(np.sum(durs)) / 3600, 2),
        frame_ann_null=null_frames,
        sub_actions_per_multi_action_sequence_mean=round(float(np.mean(n_sub)), 2),
        sub_actions_per_multi_action_sequence_max=int(np.max(n_sub)),
        transition_labels=transitions,
        frame_labels=frame_labels,
        distinct_holistic_proc_labels=len(cls),
        fps_counts=dict(sorted(fps.items())),
    )
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--root", default="data/synthetic")
    ap.add_argument("--synthesize", action="store_true", help="write the synthetic benchmark if missing")
    ap.add_argument("--num-sequences", type=int, default=None)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--merge-threshold", type=float, default=0.8)
    ap.add_argument("--num-frames", type=int, default=500)
    ap.add_argument("--json", type=Path, default=None, help="also write the results here")
    args = ap.parse_args()
    root = Path(args.root)
    if args.synthesize:
        from sasi_zoo.data.synthetic import write_synthetic_babel

        t0 = time.perf_counter()
        write_synthetic_babel(root, args.num_sequences, args.seed, progress=True)
        print(f"synthesised in {time.perf_counter() - t0:.1f} s")
    from sasi_zoo.data import BabelDataModule

    t0 = time.perf_counter()
    dm = BabelDataModule(root=str(root), num_frames=args.num_frames, merge_threshold=args.merge_threshold)
    dm.prepare_data()
    print(f"prepared in {time.perf_counter() - t0:.1f} s")
    y_train, sub_train = collect(dm, "train", 1.0)
    stats = dataset_stats(root)
    counts = Counter(y_train.tolist())
    stats.update(
        classes=dm.num_classes,
        sub_action_classes=dm.num_sub_actions,
        max_sub_actions=dm.max_sub_actions,
        train_samples=len(y_train),
        class_count_max_min=[max(counts.values()), min(counts.values())],
    )
    results: dict = {"stats": stats, "baselines": {}}
    for r in RATIOS:
        y_tr, sub_tr, x_tr = collect(dm, "train", r, features=True)  # training observed at the same ratio
        tables = PrefixTables(y_tr, sub_tr)
        y, subs, x_te = collect(dm, "test", r, features=True)
        preds = {
            "majority": np.full_like(y, tables.majority),
            "first sub-action": np.array([tables.first(s) for s in subs]),
            "sub-action bag": np.array([tables.unordered(s) for s in subs]),
            "sub-action sequence": np.array([tables.ordered(s) for s in subs]),
            "kinematic probe": kinematic_probe((y_tr, x_tr), x_te),
        }
        for name, pred in preds.items():
            results["baselines"].setdefault(name, {})[f"or{round(100 * r)}"] = scores(y, pred)
        results.setdefault("test_samples", len(y))
        results.setdefault("observed_sub_actions_mean", {})[f"or{round(100 * r)}"] = round(
            float(np.mean([len(s) for s in subs])), 2
        )
    print(json.dumps(stats, indent=1))
    print(
        f"test samples: {results['test_samples']}; observed sub-actions per sample: "
        f"{results['observed_sub_actions_mean']}"
    )
    print("\n| baseline | " + " | ".join(f"OR {round(100 * r)}%" for r in RATIOS) + " |")
    print("|---|" + "---|" * len(RATIOS))
    for name, per in results["baselines"].items():
        cells = [f"{100 * a:.1f} ({100 * m:.1f})" for a, m in per.values()]
        print(f"| {name} | " + " | ".join(cells) + " |")
    print("\ncells: top-1 (top-1 macro), %")
    if args.json:
        args.json.write_text(json.dumps(results, indent=1))


if __name__ == "__main__":
    main()
