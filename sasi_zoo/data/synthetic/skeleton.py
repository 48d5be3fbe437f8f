"""NTU-25 kinematic tree, per-subject body proportions and vectorised forward kinematics.

World frame: metres, **z up** (as AMASS/BABEL joints are), and a body frame with x = the person's right,
y = forward, z = up. The FK tree is rooted at ``spine_base`` (NTU joint 1, index 0); it equals the NTU
graph of :mod:`sasi_zoo.models.graph` except that the hand tip and thumb hang from the hand/wrist (the
graph links tip -> thumb -> hand). The hand is rigid (no finger DOFs), so every graph bone, those three
included, keeps a constant length within a sequence.

Joint angles are named degrees of freedom (:data:`DOF_NAMES`); each maps to one Euler axis of one joint,
with a sign chosen so that positive means the anatomical direction in the name (flexion forward, bending
forward, abduction away from the body, knee flexion backward). Local rotations compose as
``Rz @ Ry @ Rx``; ``R_global[c] = R_global[parent] @ R_local[c]`` and
``p[c] = p[parent] + R_global[parent] @ offset[c]``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sasi_zoo.core.skeleton import NTU25_JOINT_NAMES, NUM_JOINTS

J = {name: i for i, name in enumerate(NTU25_JOINT_NAMES)}

# FK parent of every joint (root = spine_base is its own parent), topologically ordered below.
FK_PARENT: dict[str, str] = {
    "spine_mid": "spine_base", "spine_shoulder": "spine_mid", "neck": "spine_shoulder", "head": "neck",
    "l_shoulder": "spine_shoulder", "l_elbow": "l_shoulder", "l_wrist": "l_elbow", "l_hand": "l_wrist",
    "l_hand_tip": "l_hand", "l_thumb": "l_wrist",
    "r_shoulder": "spine_shoulder", "r_elbow": "r_shoulder", "r_wrist": "r_elbow", "r_hand": "r_wrist",
    "r_hand_tip": "r_hand", "r_thumb": "r_wrist",
    "l_hip": "spine_base", "l_knee": "l_hip", "l_ankle": "l_knee", "l_foot": "l_ankle",
    "r_hip": "spine_base", "r_knee": "r_hip", "r_ankle": "r_knee", "r_foot": "r_ankle",
}  # fmt: skip
FK_ORDER: tuple[int, ...] = tuple(
    J[n] for n in (
        "spine_mid", "spine_shoulder", "neck", "head",
        "l_shoulder", "l_elbow", "l_wrist", "l_hand", "l_hand_tip", "l_thumb",
        "r_shoulder", "r_elbow", "r_wrist", "r_hand", "r_hand_tip", "r_thumb",
        "l_hip", "l_knee", "l_ankle", "l_foot", "r_hip", "r_knee", "r_ankle", "r_foot",
    )
)  # fmt: skip

# Rest offsets (unit direction in the parent's body frame, length in metres for a 1.75 m adult) and the
# body-part group whose proportion factor scales the bone.
_REST: dict[str, tuple[tuple[float, float, float], float, str]] = {
    "spine_mid": ((0, 0, 1), 0.24, "torso"), "spine_shoulder": ((0, 0, 1), 0.24, "torso"),
    "neck": ((0, 0.1, 1), 0.07, "torso"), "head": ((0, 0.15, 1), 0.15, "head"),
    "l_shoulder": ((-1, 0, -0.15), 0.17, "shoulders"), "r_shoulder": ((1, 0, -0.15), 0.17, "shoulders"),
    "l_elbow": ((0, 0, -1), 0.28, "arms"), "r_elbow": ((0, 0, -1), 0.28, "arms"),
    "l_wrist": ((0, 0, -1), 0.25, "arms"), "r_wrist": ((0, 0, -1), 0.25, "arms"),
    "l_hand": ((0, 0, -1), 0.07, "hands"), "r_hand": ((0, 0, -1), 0.07, "hands"),
    "l_hand_tip": ((0, 0, -1), 0.08, "hands"), "r_hand_tip": ((0, 0, -1), 0.08, "hands"),
    "l_thumb": ((0, 1, -1), 0.05, "hands"), "r_thumb": ((0, 1, -1), 0.05, "hands"),
    "l_hip": ((-1, 0, -0.6), 0.11, "hips"), "r_hip": ((1, 0, -0.6), 0.11, "hips"),
    "l_knee": ((0, 0, -1), 0.43, "legs"), "r_knee": ((0, 0, -1), 0.43, "legs"),
    "l_ankle": ((0, 0, -1), 0.42, "legs"), "r_ankle": ((0, 0, -1), 0.42, "legs"),
    "l_foot": ((0, 1, -0.35), 0.14, "feet"), "r_foot": ((0, 1, -0.35), 0.14, "feet"),
}  # fmt: skip
BODY_GROUPS = ("torso", "head", "shoulders", "arms", "hands", "hips", "legs", "feet")

# Named DOFs: (name, joint, axis 0=x 1=y 2=z, sign). Root yaw is the heading and is handled by the
# sequence composer (it accumulates over primitives); every other DOF is a pose angle in radians.
_DOFS: tuple[tuple[str, str, int, float], ...] = (
    ("root_yaw", "spine_base", 2, 1.0), ("root_lean", "spine_base", 0, -1.0),
    ("root_roll", "spine_base", 1, 1.0),
    ("spine_bend", "spine_mid", 0, -1.0), ("spine_side", "spine_mid", 1, 1.0),
    ("spine_twist", "spine_mid", 2, 1.0), ("chest_bend", "spine_shoulder", 0, -1.0),
    ("neck_bend", "neck", 0, -1.0), ("neck_turn", "neck", 2, 1.0), ("neck_tilt", "neck", 1, 1.0),
    ("l_sh_flex", "l_shoulder", 0, 1.0), ("l_sh_abd", "l_shoulder", 1, 1.0),
    ("l_sh_rot", "l_shoulder", 2, 1.0), ("l_elbow", "l_elbow", 0, 1.0), ("l_wrist", "l_wrist", 0, 1.0),
    ("r_sh_flex", "r_shoulder", 0, 1.0), ("r_sh_abd", "r_shoulder", 1, -1.0),
    ("r_sh_rot", "r_shoulder", 2, -1.0), ("r_elbow", "r_elbow", 0, 1.0), ("r_wrist", "r_wrist", 0, 1.0),
    ("l_hip_flex", "l_hip", 0, 1.0), ("l_hip_abd", "l_hip", 1, 1.0), ("l_knee", "l_knee", 0, -1.0),
    ("l_ankle", "l_ankle", 0, 1.0),
    ("r_hip_flex", "r_hip", 0, 1.0), ("r_hip_abd", "r_hip", 1, -1.0), ("r_knee", "r_knee", 0, -1.0),
    ("r_ankle", "r_ankle", 0, 1.0),
)  # fmt: skip
DOF_NAMES: tuple[str, ...] = tuple(d[0] for d in _DOFS)
DOF = {name: i for i, name in enumerate(DOF_NAMES)}
NUM_DOFS = len(DOF_NAMES)
_DOF_JOINT = np.array([J[d[1]] for d in _DOFS])
_DOF_AXIS = np.array([d[2] for d in _DOFS])
_DOF_SIGN = np.array([d[3] for d in _DOFS])


@dataclass(frozen=True)
class Body:
    """One subject's bone offsets ``(25, 3)`` in the body frame (row 0, the root, is zero)."""

    offsets: np.ndarray


def sample_body(rng: np.random.Generator) -> Body:
    """A random adult: overall scale 0.85-1.12 of the 1.75 m template, per-group and per-bone factors.

    Left and right bones share their factors (a symmetric body).
    """
    scale = rng.uniform(0.85, 1.12)
    group = {g: rng.normal(1.0, 0.05) for g in BODY_GROUPS}
    jitter: dict[str, float] = {}
    offsets = np.zeros((NUM_JOINTS, 3))
    for name, (direction, length, grp) in _REST.items():
        key = name[2:] if name[:2] in ("l_", "r_") else name
        if key not in jitter:
            jitter[key] = 1.0 + 0.02 * np.tanh(rng.standard_normal())
        d = np.asarray(direction, dtype=float)
        offsets[J[name]] = d / np.linalg.norm(d) * length * scale * group[grp] * jitter[key]
    return Body(offsets=offsets)


_ROT_JOINTS = np.unique(_DOF_JOINT)  # joints with at least one DOF; the others never rotate locally
_ROT_SLOT = {int(j): k for k, j in enumerate(_ROT_JOINTS)}
_DOF_SLOT = np.array([_ROT_SLOT[int(j)] for j in _DOF_JOINT])


def local_rotations(dofs: np.ndarray) -> np.ndarray:
    """``(T, NUM_DOFS)`` angles -> ``(R, 3, 3, T)`` local rotations ``Rz @ Ry @ Rx`` of the R joints that
    have DOFs (in the order of ``_ROT_JOINTS``), in closed form; time is the last axis (fast einsum)."""
    euler = np.zeros((3, len(_ROT_JOINTS), dofs.shape[0]))
    euler[_DOF_AXIS, _DOF_SLOT] = (dofs * _DOF_SIGN).T
    (ca, cb, cc), (sa, sb, sc) = np.cos(euler), np.sin(euler)
    out = np.empty((len(_ROT_JOINTS), 3, 3, dofs.shape[0]))
    out[:, 0, 0], out[:, 0, 1], out[:, 0, 2] = cb * cc, cc * sb * sa - sc * ca, cc * sb * ca + sc * sa
    out[:, 1, 0], out[:, 1, 1], out[:, 1, 2] = cb * sc, sc * sb * sa + cc * ca, sc * sb * ca - cc * sa
    out[:, 2, 0], out[:, 2, 1], out[:, 2, 2] = -sb, cb * sa, cb * ca
    return out


def forward_kinematics(dofs: np.ndarray, body: Body, root_pos: np.ndarray) -> np.ndarray:
    """Joint positions ``(T, 25, 3)`` from angles ``(T, NUM_DOFS)`` and root positions ``(T, 3)``."""
    rot_local = local_rotations(dofs)
    rot: list[np.ndarray] = [rot_local[_ROT_SLOT[0]]] * NUM_JOINTS
    pos = np.empty((NUM_JOINTS, 3, dofs.shape[0]))
    pos[0] = root_pos.T
    for c in FK_ORDER:
        p = J[FK_PARENT[NTU25_JOINT_NAMES[c]]]
        pos[c] = pos[p] + np.einsum("ijt,j->it", rot[p], body.offsets[c])
        rot[c] = np.einsum("ijt,jkt->ikt", rot[p], rot_local[_ROT_SLOT[c]]) if c in _ROT_SLOT else rot[p]
    return pos.transpose(2, 0, 1)
