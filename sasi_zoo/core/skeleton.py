"""Skeleton layouts: joint names, inward (child, parent) bones and the centre joint.

The graph strategies built from a layout (adjacency partitions for each model) live in
:mod:`sasi_zoo.models.graph`; the data layer only needs the joint names and count.
"""

from __future__ import annotations

from dataclasses import dataclass

# NTU RGB+D 25 joints, 1-based (child, parent) pairs pointing at joint 21 (spine shoulder).
NTU25_INWARD_1BASED: tuple[tuple[int, int], ...] = (
    (1, 2), (2, 21), (3, 21), (4, 3), (5, 21), (6, 5), (7, 6), (8, 7), (9, 21), (10, 9), (11, 10),
    (12, 11), (13, 1), (14, 13), (15, 14), (16, 15), (17, 1), (18, 17), (19, 18), (20, 19), (22, 23),
    (23, 8), (24, 25), (25, 12),
)  # fmt: skip

NTU25_JOINT_NAMES: tuple[str, ...] = (
    "spine_base", "spine_mid", "neck", "head",
    "l_shoulder", "l_elbow", "l_wrist", "l_hand",
    "r_shoulder", "r_elbow", "r_wrist", "r_hand",
    "l_hip", "l_knee", "l_ankle", "l_foot",
    "r_hip", "r_knee", "r_ankle", "r_foot",
    "spine_shoulder", "l_hand_tip", "l_thumb", "r_hand_tip", "r_thumb",
)  # fmt: skip

NUM_JOINTS = len(NTU25_JOINT_NAMES)


@dataclass(frozen=True)
class Layout:
    """A skeleton layout: joint count, 0-based inward (child, parent) edges and the centre joint."""

    name: str
    num_joints: int
    inward: tuple[tuple[int, int], ...]
    center: int

    @property
    def outward(self) -> tuple[tuple[int, int], ...]:
        return tuple((j, i) for i, j in self.inward)

    @property
    def neighbor(self) -> tuple[tuple[int, int], ...]:
        return self.inward + self.outward

    @property
    def parents(self) -> list[int]:
        """Parent of each joint for bone features; the root (centre) is its own parent."""
        par = list(range(self.num_joints))
        for child, parent in self.inward:
            par[child] = parent
        return par


NTU25 = Layout(
    name="ntu25",
    num_joints=NUM_JOINTS,
    inward=tuple((i - 1, j - 1) for i, j in NTU25_INWARD_1BASED),
    center=20,
)
LAYOUTS: dict[str, Layout] = {"ntu25": NTU25}


def get_layout(name: str = "ntu25") -> Layout:
    if name not in LAYOUTS:
        raise KeyError(f"unknown skeleton layout {name!r}; known: {sorted(LAYOUTS)}")
    return LAYOUTS[name]
