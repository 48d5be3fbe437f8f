"""``BabelDataModule``: the one LightningDataModule of the zoo (BABEL or its synthetic stand-in).

Splits: BABEL ``val.json`` is the reported test set (its ``test.json`` labels are hidden); a seeded hold-out
(``val_fraction`` of ``train.json``, ``split_seed``) is the validation set for checkpoint selection.
``test_dataloader()`` returns one loader per entry of ``test_ratios`` (dataloader_idx ``i`` is
``test_ratios[i]``). Training at ``train_ratio`` and validation at ``val_ratio`` express both Table I
protocols: "trained on each OR" (``train_ratio = r``, ``test_ratios = [r]``) and "trained on 100%, tested at
25/50/75%". Properties such as ``num_classes`` run the (cached) preparation on first access so that
LightningCLI can link them at instantiation.
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import cached_property
from pathlib import Path
from typing import Any

import lightning as L
import numpy as np
from torch.utils.data import DataLoader

from sasi_zoo.core.skeleton import NTU25_JOINT_NAMES, NUM_JOINTS
from sasi_zoo.data.dataset import BabelDataset
from sasi_zoo.data.label_merging import MERGE_METHODS
from sasi_zoo.data.labels import DEFAULT_MERGE_METHOD, DEFAULT_MERGE_THRESHOLD, LABEL_LEVELS
from sasi_zoo.data.motion import TARGET_FPS
from sasi_zoo.data.prepare import (
    CENTER_JOINT,
    RELEASE_DIR,
    SPLIT_CODES,
    PrepareConfig,
    Prepared,
    empty_splits,
    prepare,
)
from sasi_zoo.data.problems import BabelDataError
from sasi_zoo.data.resumable import ResumableLoader
from sasi_zoo.data.samples import OR_POLICIES, observed_length
from sasi_zoo.data.transforms import RandomRotation


class BabelDataModule(L.LightningDataModule):
    """Batches in the format of :mod:`sasi_zoo.core.batch` from a BABEL-format folder (see ``docs/data.md``).

    Args:
        root: folder with ``babel_v1.0_release/{train,val,test}.json`` and ``motion/``.
        motion_root: motion folder (default ``<root>/motion``); files are ``<motion_root>/<feat_p>``.
        label_level: ``"proc_label"`` or ``"act_cat"`` (first category).
        num_classes: keep the top-K holistic classes by training frequency (None: all with ``min_count``).
        min_count: minimum number of training sequences of a kept class.
        merge_threshold: Sentence-BERT cosine threshold for label merging (None: no merging).
        merge_method: ``"evidence"`` (embeddings plus BABEL's raw/proc labels, ``act_cat`` and temporal
            order) or ``"embedding"`` (embeddings only); see :mod:`sasi_zoo.data.label_merging`.
        text_model: sentence-transformers name or path used for merging.
        num_frames: fixed length T (nearest-neighbour interpolation).
        use_timestamp: append the timestamp channel (C = 4).
        max_sub_actions: sub-action slots L (None: the longest sample; longer samples are truncated).
        train_ratio / val_ratio / test_ratios: observation ratios (``val_ratio`` None = ``train_ratio``).
        or_policy: ``"pad"`` or ``"resample"`` (see :mod:`sasi_zoo.data.samples`).
        val_fraction / split_seed: seeded hold-out of ``train.json`` for validation.
        random_rot: CTR-GCN random rotation on training samples.
        cache_dir: preprocessing cache (default ``<root>/.sasi_cache``).
        synthesize_if_missing: write the synthetic benchmark into ``root`` when ``train.json`` is absent,
            with ``synth_num_sequences`` and ``synth_seed``.
        skip_bad: drop bad sequences with a counted warning instead of raising.
        smplh_model: SMPL-H model file for raw AMASS motion (else ``$SASI_ZOO_SMPLH_MODEL``).
    """

    def __init__(
        self,
        root: str = "data/synthetic",
        motion_root: str | None = None,
        label_level: str = "proc_label",
        num_classes: int | None = None,
        min_count: int = 1,
        merge_threshold: float | None = DEFAULT_MERGE_THRESHOLD,
        merge_method: str = DEFAULT_MERGE_METHOD,
        text_model: str = "all-MiniLM-L6-v2",
        num_frames: int = 500,
        use_timestamp: bool = True,
        max_sub_actions: int | None = None,
        train_ratio: float = 1.0,
        val_ratio: float | None = None,
        test_ratios: Sequence[float] = (0.25, 0.5, 0.75, 1.0),
        or_policy: str = "pad",
        val_fraction: float = 0.1,
        split_seed: int = 0,
        batch_size: int = 16,
        eval_batch_size: int | None = None,
        num_workers: int = 0,
        pin_memory: bool = False,
        random_rot: bool = True,
        cache_dir: str | None = None,
        synthesize_if_missing: bool = False,
        synth_num_sequences: int | None = None,
        synth_seed: int = 0,
        skip_bad: bool = False,
        smplh_model: str | None = None,
    ) -> None:
        super().__init__()
        if label_level not in LABEL_LEVELS:
            raise ValueError(f"label_level must be one of {LABEL_LEVELS}, got {label_level!r}")
        if merge_method not in MERGE_METHODS:
            raise ValueError(f"merge_method must be one of {MERGE_METHODS}, got {merge_method!r}")
        if or_policy not in OR_POLICIES:
            raise ValueError(f"or_policy must be one of {OR_POLICIES}, got {or_policy!r}")
        ratios = [train_ratio, *([val_ratio] if val_ratio is not None else []), *test_ratios]
        for r in ratios:
            observed_length(r, 1)  # raises on a ratio outside (0, 1]
        if not test_ratios:
            raise ValueError("test_ratios must name at least one observation ratio")
        if not 0.0 <= val_fraction < 1.0:
            raise ValueError(f"val_fraction must be in [0, 1), got {val_fraction}")
        self.config = PrepareConfig(
            root=str(root),
            motion_root=motion_root,
            label_level=label_level,
            num_classes=num_classes,
            min_count=min_count,
            merge_threshold=merge_threshold,
            merge_method=merge_method,
            text_model=text_model,
            max_sub_actions=max_sub_actions,
            skip_bad=skip_bad,
            smplh_model=smplh_model,
        )
        self.num_frames = num_frames
        self.use_timestamp = use_timestamp
        self.train_ratio = float(train_ratio)
        self.val_ratio = float(val_ratio if val_ratio is not None else train_ratio)
        self._test_ratios = [float(r) for r in test_ratios]
        self.or_policy = or_policy
        self.val_fraction = val_fraction
        self.split_seed = split_seed
        self.batch_size = batch_size
        self.eval_batch_size = eval_batch_size or batch_size
        self.num_workers = num_workers
        self.pin_memory = pin_memory
        self.random_rot = random_rot
        self.cache_dir = cache_dir
        self.synthesize_if_missing = synthesize_if_missing
        self.synth_num_sequences = synth_num_sequences
        self.synth_seed = synth_seed

    # -- preparation -------------------------------------------------------------------------------
    def _synthesize(self) -> None:
        if (Path(self.config.root) / RELEASE_DIR / "train.json").is_file() or not self.synthesize_if_missing:
            return
        from sasi_zoo.data.synthetic import write_synthetic_babel

        write_synthetic_babel(self.config.root, num_sequences=self.synth_num_sequences, seed=self.synth_seed)

    @cached_property
    def prepared(self) -> Prepared:
        """The cached preparation (built on first access); an empty train or test split is an error."""
        self._synthesize()
        out = prepare(self.config, self.cache_dir)
        empty = empty_splits(out, self.config)
        if empty:  # fail here, not with a division by zero or a silent empty test
            raise BabelDataError(empty[0])
        return out

    def prepare_data(self) -> None:
        self.prepared  # noqa: B018 - builds the cache once, on rank 0

    @cached_property
    def split_indices(self) -> dict[str, np.ndarray]:
        """Sample indices of ``train``, ``val`` (seeded hold-out of train.json), ``test`` (BABEL val.json)."""
        split = self.prepared.arrays["split"]
        train = np.flatnonzero(split == SPLIT_CODES["train"])
        perm = np.random.default_rng(self.split_seed).permutation(len(train))
        n_val = int(round(self.val_fraction * len(train)))
        if self.val_fraction > 0 and len(train) > 1:
            n_val = min(max(n_val, 1), len(train) - 1)
        return {
            "train": np.sort(train[perm[n_val:]]),
            "val": np.sort(train[perm[:n_val]]),
            "test": np.flatnonzero(split == SPLIT_CODES["test"]),
        }

    # -- linked properties ---------------------------------------------------------------------------
    @property
    def label_maps(self) -> dict[str, list[str]]:
        return {k: list(v) for k, v in self.prepared.label_maps.items()}

    @property
    def num_classes(self) -> int:
        return len(self.prepared.label_maps["actions"])

    @property
    def num_sub_actions(self) -> int:
        return len(self.prepared.label_maps["sub_actions"])

    @property
    def max_sub_actions(self) -> int:
        return int(self.prepared.arrays["sub_ids"].shape[1])

    @property
    def in_channels(self) -> int:
        return 4 if self.use_timestamp else 3

    @property
    def num_joints(self) -> int:
        return NUM_JOINTS

    @property
    def test_ratios(self) -> list[float]:
        return list(self._test_ratios)

    @property
    def preprocessing(self) -> dict[str, Any]:
        """How this data turns a recording into a model input, and which data it is: stored with every
        checkpoint and artifact so that a model sees a user's file exactly as it saw its training data."""
        cfg = self.config
        return {
            "layout": "ntu25",
            "joint_names": list(NTU25_JOINT_NAMES),
            "fps": TARGET_FPS,
            "num_frames": self.num_frames,
            "use_timestamp": self.use_timestamp,
            "centering": {"joint": CENTER_JOINT, "frame": "first"},
            "or_policy": self.or_policy,
            "label_cleansing": {
                "label_level": cfg.label_level,
                "num_classes": cfg.num_classes,
                "min_count": cfg.min_count,
                "merge_threshold": cfg.merge_threshold,
                "merge_method": cfg.merge_method,
                "text_model": cfg.text_model,
                "max_sub_actions": self.max_sub_actions,
            },
            "dataset": {
                "name": Path(cfg.root).name,
                "fingerprint": self.prepared.cache_path.name if self.prepared.cache_path else None,
                "num_sequences": int(len(self.prepared.arrays["y"])),
            },
        }

    # -- datasets and loaders ------------------------------------------------------------------------
    def dataset(self, split: str, ratio: float, train: bool = False) -> BabelDataset:
        return BabelDataset(
            self.prepared.arrays,
            self.split_indices[split],
            num_frames=self.num_frames,
            ratio=ratio,
            or_policy=self.or_policy,
            use_timestamp=self.use_timestamp,
            transform=RandomRotation() if train and self.random_rot else None,
        )

    def _loader(
        self, ds: BabelDataset, batch_size: int, shuffle: bool, kind: type[DataLoader] = DataLoader
    ) -> DataLoader:
        return kind(
            ds,
            batch_size=batch_size,
            shuffle=shuffle,
            num_workers=self.num_workers,
            pin_memory=self.pin_memory,
            persistent_workers=self.num_workers > 0,
        )

    def train_dataloader(self) -> DataLoader:
        """Resumable inside an epoch (:class:`ResumableLoader`: a mid-epoch checkpoint resumes exactly)."""
        train = self.dataset("train", self.train_ratio, train=True)
        return self._loader(train, self.batch_size, True, ResumableLoader)

    def val_dataloader(self) -> DataLoader:
        return self._loader(self.dataset("val", self.val_ratio), self.eval_batch_size, False)

    def test_dataloader(self) -> list[DataLoader]:
        return [self._loader(self.dataset("test", r), self.eval_batch_size, False) for r in self._test_ratios]

    def predict_dataloader(self) -> list[DataLoader]:
        """The test split at every ratio of ``test_ratios``, as ``test_dataloader`` (for ``predict``)."""
        return self.test_dataloader()
