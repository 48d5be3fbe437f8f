"""Map-style dataset over prepared samples at one observation ratio (the cut is applied per item)."""

from __future__ import annotations

import numpy as np
import torch
from torch.utils.data import Dataset

from sasi_zoo.core.batch import NONE_INDEX
from sasi_zoo.data.samples import cut_sample
from sasi_zoo.data.transforms import Transform, to_model_layout


class BabelDataset(Dataset):
    """Samples ``indices`` of the prepared ``arrays`` at OR ``ratio``; items follow ``sasi_zoo.core.batch``.

    ``transform`` acts on the observed ``(T, V, 3)`` joints (e.g. random rotation) before the timestamp
    channel is appended; the default collate stacks items into the batch dict.
    """

    def __init__(
        self,
        arrays: dict[str, np.ndarray],
        indices: np.ndarray,
        *,
        num_frames: int,
        ratio: float,
        or_policy: str = "pad",
        use_timestamp: bool = True,
        transform: Transform | None = None,
    ) -> None:
        self.arrays = arrays
        self.indices = np.asarray(indices, dtype=np.int64)
        self.num_frames = num_frames
        self.ratio = float(ratio)
        self.or_policy = or_policy
        self.use_timestamp = use_timestamp
        self.transform = transform

    def __len__(self) -> int:
        return len(self.indices)

    def __getitem__(self, item: int) -> dict[str, torch.Tensor]:
        a, i = self.arrays, int(self.indices[item])
        lo, hi = int(a["offsets"][i]), int(a["offsets"][i + 1])
        cut = cut_sample(
            a["joints"][lo:hi],
            a["frame_labels"][lo:hi],
            a["sub_ids"][i],
            a["sub_start"][i],
            self.num_frames,
            self.ratio,
            self.or_policy,
        )
        joints = cut["joints"]
        if self.transform is not None:
            joints = self.transform(joints)
        x = to_model_layout(joints, cut["t"] if self.use_timestamp else None)
        width = a["sub_ids"].shape[1]
        observed = cut["sub_ids"]
        sub_labels = np.full(width, NONE_INDEX, dtype=np.int64)
        sub_labels[: len(observed)] = observed
        return {
            "x": torch.from_numpy(x),
            "y": torch.tensor(int(a["y"][i]), dtype=torch.int64),
            "sub_labels": torch.from_numpy(sub_labels),
            "sub_mask": torch.arange(width) < len(observed),
            "frame_labels": torch.from_numpy(cut["frame_labels"]),
            "valid_len": torch.tensor(cut["valid_len"], dtype=torch.int64),
            "sid": torch.tensor(int(a["sid"][i]), dtype=torch.int64),
            "ratio": torch.tensor(self.ratio, dtype=torch.float32),
        }
