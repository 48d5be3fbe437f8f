"""Sub-action primitives: parametric joint-angle trajectories over the DOFs of :mod:`.skeleton`.

A primitive fills a :class:`Ctx` for its ``n`` frames: ``pose`` ``(n, NUM_DOFS)`` starts as the current
posture (:data:`POSTURES`) and the primitive writes the angles it drives; ``dyaw`` is the heading change since
the primitive began (turns), ``vel`` the body-frame ground velocity ``(side, forward)`` in m/s (it is
integrated along the heading), ``air`` the height of the body above its grounded position (jumps).
Amplitudes and rates are drawn per instance from ``ctx.rng`` and scaled by the subject's style
``ctx.amp``; durations come from :attr:`Primitive.duration`. Every primitive is written from scratch for
this benchmark (no motion data is used).

Postures are ``stand``, ``sit``, ``crouch`` and ``lie``; a primitive lists the postures it may start in
(``pre``) and the posture it leaves (``post``, ``None`` = unchanged), and the grammar only composes legal
chains (checked by :func:`sasi_zoo.data.synthetic.compose.check_chain`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from sasi_zoo.data.synthetic.skeleton import DOF, NUM_DOFS

TWO_PI = 2.0 * np.pi


def _pose(**angles: float) -> np.ndarray:
    v = np.zeros(NUM_DOFS)
    for k, a in angles.items():
        v[DOF[k]] = a
    return v


_ARMS_DOWN = {"l_elbow": 0.15, "r_elbow": 0.15, "l_sh_abd": 0.06, "r_sh_abd": 0.06}
POSTURES: dict[str, np.ndarray] = {
    "stand": _pose(**_ARMS_DOWN),
    "sit": _pose(
        l_hip_flex=1.55,
        r_hip_flex=1.55,
        l_knee=1.55,
        r_knee=1.55,
        spine_bend=0.05,
        l_sh_flex=0.35,
        r_sh_flex=0.35,
        l_elbow=1.0,
        r_elbow=1.0,
    ),
    "crouch": _pose(
        l_hip_flex=2.1,
        r_hip_flex=2.1,
        l_knee=2.4,
        r_knee=2.4,
        l_ankle=0.3,
        r_ankle=0.3,
        spine_bend=0.55,
        l_sh_flex=0.5,
        r_sh_flex=0.5,
        l_elbow=0.6,
        r_elbow=0.6,
    ),
    "lie": _pose(root_lean=-np.pi / 2, l_elbow=0.1, r_elbow=0.1, l_sh_abd=0.15, r_sh_abd=0.15),
}
UPRIGHT = frozenset({"stand", "sit", "crouch"})
STAND = frozenset({"stand"})


@dataclass
class Ctx:
    """What a primitive reads (``t``, ``u``, ``dur``, ``rng``, ``amp``, ``start``) and writes."""

    t: np.ndarray  # seconds since the primitive began, (n,)
    u: np.ndarray  # phase in [0, 1), (n,)
    dur: float
    rng: np.random.Generator
    amp: float
    start: np.ndarray  # posture at the start, (NUM_DOFS,)
    pose: np.ndarray = field(init=False)
    dyaw: np.ndarray = field(init=False)
    vel: np.ndarray = field(init=False)
    air: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        n = len(self.t)
        self.pose = np.repeat(self.start[None], n, axis=0)
        self.dyaw = np.zeros(n)
        self.vel = np.zeros((n, 2))
        self.air = np.zeros(n)

    def add(self, dof: str, value: np.ndarray | float) -> None:
        self.pose[:, DOF[dof]] += value

    def set(self, dof: str, value: np.ndarray | float) -> None:
        self.pose[:, DOF[dof]] = value

    def r(self, lo: float, hi: float) -> float:
        """A random instance parameter, scaled by the subject's style amplitude."""
        return float(self.rng.uniform(lo, hi)) * self.amp


@dataclass(frozen=True)
class Primitive:
    name: str
    fn: Callable[[Ctx], None]
    duration: tuple[float, float]  # seconds
    pre: frozenset[str] = UPRIGHT
    post: str | None = None


# ----------------------------------------------------------------------------------------------------
# shape helpers


def smoothstep(x: np.ndarray) -> np.ndarray:
    x = np.clip(x, 0.0, 1.0)
    return x * x * (3.0 - 2.0 * x)


def envelope(u: np.ndarray, rise: float = 0.25, fall: float | None = None) -> np.ndarray:
    """0 -> 1 over the first ``rise`` of the phase, 1, then 1 -> 0 over the last ``fall``."""
    fall = rise if fall is None else fall
    return smoothstep(u / rise) * smoothstep((1.0 - u) / fall)


def ramp_ends(c: Ctx, seconds: float = 0.3) -> np.ndarray:
    """Envelope with ramps of ``seconds`` (at most a third of the primitive) at both ends."""
    r = min(seconds / max(c.dur, 1e-6), 1 / 3)
    return envelope(c.u, r)


def hinge(c: Ctx, angle: np.ndarray) -> None:
    """Bend forward at the hips with the legs kept vertical (pelvis tilt compensated at the hips)."""
    c.add("root_lean", angle)
    c.add("l_hip_flex", angle)
    c.add("r_hip_flex", angle)


def foot_flat(c: Ctx) -> None:
    """Ankles that keep the feet parallel to the pelvis frame's ground plane."""
    for s in "lr":
        c.set(
            f"{s}_ankle",
            c.pose[:, DOF[f"{s}_knee"]] - c.pose[:, DOF[f"{s}_hip_flex"]] + c.pose[:, DOF["root_lean"]],
        )


def blend_to(c: Ctx, target: np.ndarray, w: np.ndarray) -> None:
    c.pose = c.pose * (1.0 - w[:, None]) + target[None] * w[:, None]


def arm(
    c: Ctx,
    side: str,
    flex: np.ndarray | float,
    abd: np.ndarray | float = 0.0,
    elbow: np.ndarray | float = 0.0,
    w: np.ndarray | float = 1.0,
    rot: np.ndarray | float = 0.0,
) -> None:
    """Move one arm towards (flex, abd, elbow, rot) with weight ``w`` (0 keeps the posture's arm)."""
    for dof, val in (("sh_flex", flex), ("sh_abd", abd), ("elbow", elbow), ("sh_rot", rot)):
        i = DOF[f"{side}_{dof}"]
        c.pose[:, i] = c.pose[:, i] * (1.0 - w) + np.asarray(val) * w


# ----------------------------------------------------------------------------------------------------
# locomotion (standing)


def _gait(
    c: Ctx,
    freq: float,
    hip: float,
    knee: float,
    arm_swing: float,
    elbow: float,
    speed: float,
    backward: bool = False,
) -> np.ndarray:
    e = ramp_ends(c, 0.35)
    phi = TWO_PI * freq * c.t * (-1.0 if backward else 1.0)
    for s, sign in (("l", 1.0), ("r", -1.0)):
        swing = sign * np.sin(phi)
        c.add(f"{s}_hip_flex", e * hip * swing)
        c.add(f"{s}_knee", e * knee * np.clip(sign * np.cos(phi), 0, 1) ** 1.5)
        c.add(f"{s}_sh_flex", -e * arm_swing * swing)
        c.add(f"{s}_elbow", e * elbow)
    c.add("spine_twist", e * 0.06 * np.sin(phi))
    c.vel[:, 1] = e * speed * (-1.0 if backward else 1.0)
    return phi


def walk(c: Ctx) -> None:
    f = c.rng.uniform(0.85, 1.05)
    _gait(
        c,
        f,
        hip=c.r(0.35, 0.45),
        knee=c.r(0.5, 0.7),
        arm_swing=c.r(0.2, 0.35),
        elbow=0.2,
        speed=f * c.r(1.2, 1.5),
    )


def walk_backward(c: Ctx) -> None:
    f = c.rng.uniform(0.7, 0.9)
    _gait(
        c,
        f,
        hip=c.r(0.25, 0.32),
        knee=c.r(0.5, 0.7),
        arm_swing=c.r(0.1, 0.2),
        elbow=0.3,
        speed=f * c.r(0.7, 0.9),
        backward=True,
    )


def run(c: Ctx) -> None:
    f = c.rng.uniform(1.3, 1.6)
    phi = _gait(
        c,
        f,
        hip=c.r(0.6, 0.8),
        knee=c.r(1.1, 1.5),
        arm_swing=c.r(0.5, 0.7),
        elbow=1.3,
        speed=f * c.r(1.8, 2.3),
    )
    e = ramp_ends(c, 0.35)
    c.add("spine_bend", e * 0.15)
    c.air = e * 0.06 * np.abs(np.sin(phi))


def march(c: Ctx) -> None:
    f = c.rng.uniform(0.8, 1.1)
    e = ramp_ends(c, 0.3)
    phi = TWO_PI * f * c.t
    for s, sign in (("l", 1.0), ("r", -1.0)):
        lift = np.clip(sign * np.sin(phi), 0, 1)
        c.add(f"{s}_hip_flex", e * c.r(1.0, 1.3) * lift)
        c.add(f"{s}_knee", e * 1.5 * lift)
        c.add(f"{s}_sh_flex", e * 0.5 * np.clip(-sign * np.sin(phi), -1, 1))
        c.add(f"{s}_elbow", e * 1.2)


def _side_step(c: Ctx, direction: float) -> None:
    f = c.rng.uniform(0.8, 1.2)
    e = ramp_ends(c, 0.25)
    phi = TWO_PI * f * c.t
    lead, trail = ("l", "r") if direction < 0 else ("r", "l")
    c.add(f"{lead}_hip_abd", e * c.r(0.25, 0.35) * np.clip(np.sin(phi), 0, 1))
    c.add(f"{trail}_hip_abd", e * 0.15 * np.clip(-np.sin(phi), 0, 1))
    c.add(f"{lead}_knee", e * 0.3 * np.clip(np.sin(phi), 0, 1))
    c.vel[:, 0] = e * direction * f * c.r(0.45, 0.6)


def side_step_left(c: Ctx) -> None:
    _side_step(c, -1.0)


def side_step_right(c: Ctx) -> None:
    _side_step(c, 1.0)


def _turn(c: Ctx, direction: float) -> None:
    angle = c.rng.uniform(np.pi / 3, np.pi)
    c.dyaw = direction * angle * smoothstep(c.u)
    steps = max(2, round(angle / 0.6))
    e = envelope(c.u, 0.15)
    wave = np.sin(np.pi * steps * c.u)
    c.add("l_hip_flex", e * 0.25 * np.clip(wave, 0, 1))
    c.add("l_knee", e * 0.4 * np.clip(wave, 0, 1))
    c.add("r_hip_flex", e * 0.25 * np.clip(-wave, 0, 1))
    c.add("r_knee", e * 0.4 * np.clip(-wave, 0, 1))
    c.add("neck_turn", direction * e * 0.25)


def turn_left(c: Ctx) -> None:
    _turn(c, 1.0)


def turn_right(c: Ctx) -> None:
    _turn(c, -1.0)


def _jumps(c: Ctx, count: int, height: float, forward: float) -> None:
    """``count`` jumps: crouch (knees, hips, arms back), take off, fly, land."""
    k = np.floor(c.u * count)
    v = c.u * count - k  # phase within one jump
    crouch = np.sin(np.pi * np.clip(v / 0.45, 0, 1)) + np.sin(np.pi * np.clip((v - 0.8) / 0.2, 0, 1))
    flight = np.sin(np.pi * np.clip((v - 0.45) / 0.35, 0, 1))
    for s in "lr":
        c.add(f"{s}_hip_flex", 0.6 * crouch)
        c.add(f"{s}_knee", 1.0 * crouch)
        c.add(f"{s}_sh_flex", -0.6 * crouch + 1.4 * flight)
    c.add("spine_bend", 0.3 * crouch)
    c.air = height * flight
    c.vel[:, 1] = forward * flight


def jump(c: Ctx) -> None:
    _jumps(c, int(c.rng.integers(1, 4)), c.r(0.15, 0.35), 0.0)


def jump_forward(c: Ctx) -> None:
    _jumps(c, int(c.rng.integers(1, 3)), c.r(0.15, 0.3), c.r(1.5, 2.2))


def hop(c: Ctx) -> None:
    count = int(c.rng.integers(3, 6))
    e = ramp_ends(c, 0.25)
    v = (c.u * count) % 1.0
    c.add("r_hip_flex", e * 0.6)
    c.add("r_knee", e * 1.4)
    c.add("l_knee", e * 0.4 * np.cos(np.pi * v) ** 2)
    c.add("l_sh_abd", e * 0.5)
    c.add("r_sh_abd", e * 0.5)
    c.air = e * c.r(0.08, 0.15) * np.sin(np.pi * v) ** 2


def kick(c: Ctx) -> None:
    e = envelope(c.u, 0.3, 0.35)
    snap = np.sin(np.pi * np.clip((c.u - 0.25) / 0.45, 0, 1)) ** 2
    c.add("r_hip_flex", c.r(1.1, 1.5) * snap - 0.3 * e * (1 - snap))
    c.add("r_knee", 0.9 * e * (1 - snap) + 0.2 * snap)
    c.add("spine_bend", -0.2 * snap)
    arm(c, "l", 0.3, 0.4, 0.8, w=e)
    arm(c, "r", -0.2, 0.4, 0.8, w=e)


def jumping_jack(c: Ctx) -> None:
    count = int(c.rng.integers(2, 5))
    e = ramp_ends(c, 0.2)
    open_ = np.sin(np.pi * c.u * count) ** 2
    for s in "lr":
        c.add(f"{s}_sh_abd", e * c.r(2.4, 2.9) * open_)
        c.add(f"{s}_hip_abd", e * 0.3 * open_)
    c.air = e * 0.1 * np.abs(np.sin(TWO_PI * c.u * count))


# ----------------------------------------------------------------------------------------------------
# posture changes and idles


def _posture_change(target: str, lean: float = 0.0) -> Callable[[Ctx], None]:
    def fn(c: Ctx) -> None:
        w = smoothstep((c.u - 0.1) / 0.8)
        blend_to(c, POSTURES[target], w)
        if lean:
            c.add("spine_bend", lean * np.sin(np.pi * w))

    return fn


def lie_down(c: Ctx) -> None:
    """Stand -> sit on the floor -> roll back onto the back."""
    w1 = smoothstep(c.u / 0.55)
    w2 = smoothstep((c.u - 0.45) / 0.5)
    seated = _pose(
        l_hip_flex=1.6,
        r_hip_flex=1.6,
        l_knee=2.0,
        r_knee=2.0,
        spine_bend=0.5,
        l_elbow=0.5,
        r_elbow=0.5,
        l_sh_flex=0.5,
        r_sh_flex=0.5,
    )
    mid = c.start * (1 - w1[:, None]) + seated * w1[:, None]
    c.pose = mid * (1 - w2[:, None]) + POSTURES["lie"][None] * w2[:, None]


def get_up(c: Ctx) -> None:
    """Lie -> sit up -> stand (the reverse path of :func:`lie_down`)."""
    w1 = smoothstep(c.u / 0.5)
    w2 = smoothstep((c.u - 0.45) / 0.55)
    seated = _pose(
        l_hip_flex=1.8,
        r_hip_flex=1.8,
        l_knee=2.2,
        r_knee=2.2,
        spine_bend=0.7,
        l_elbow=0.3,
        r_elbow=0.3,
        l_sh_flex=0.9,
        r_sh_flex=0.9,
    )
    mid = c.start * (1 - w1[:, None]) + seated * w1[:, None]
    c.pose = mid * (1 - w2[:, None]) + POSTURES["stand"][None] * w2[:, None]


def sit_up(c: Ctx) -> None:
    count = int(c.rng.integers(1, 3))
    curl = np.sin(np.pi * c.u * count) ** 2
    c.add("root_lean", 1.1 * curl)
    c.add("spine_bend", 0.4 * curl)
    for s in "lr":
        c.add(f"{s}_hip_flex", 0.5 + 0.4 * curl)
        c.add(f"{s}_knee", 1.4)
        arm(c, s, 1.0 + 1.2 * curl, 0.5, 2.0)


def squat(c: Ctx) -> None:
    count = int(c.rng.integers(1, 3))
    depth = np.sin(np.pi * c.u * count) ** 2 * c.r(0.75, 1.0)
    for s in "lr":
        c.add(f"{s}_hip_flex", 1.8 * depth)
        c.add(f"{s}_knee", 2.1 * depth)
        arm(c, s, 1.5, 0.0, 0.1, w=depth)
    c.add("spine_bend", 0.45 * depth)
    foot_flat(c)


def stand_still(c: Ctx) -> None:
    sway = np.sin(TWO_PI * c.rng.uniform(0.15, 0.3) * c.t + c.rng.uniform(0, TWO_PI))
    c.add("root_roll", 0.02 * sway)
    c.add("neck_turn", 0.05 * sway)


def sit_still(c: Ctx) -> None:
    sway = np.sin(TWO_PI * c.rng.uniform(0.1, 0.25) * c.t)
    c.add("spine_bend", 0.04 * sway)
    c.add("neck_bend", 0.08 * sway)


def lie_still(c: Ctx) -> None:
    c.add("spine_bend", 0.02 * np.sin(TWO_PI * 0.25 * c.t))  # breathing


# ----------------------------------------------------------------------------------------------------
# upper-body gestures (any upright posture unless noted)


def _raise(c: Ctx, sides: str, flex: float, abd: float) -> None:
    w = envelope(c.u, 0.3)
    for s in sides:
        arm(c, s, flex * c.amp, abd, 0.1, w=w)


def raise_left_arm(c: Ctx) -> None:
    _raise(c, "l", c.rng.uniform(2.6, 3.0), 0.2)


def raise_right_arm(c: Ctx) -> None:
    _raise(c, "r", c.rng.uniform(2.6, 3.0), 0.2)


def raise_both_arms(c: Ctx) -> None:
    _raise(c, "lr", c.rng.uniform(2.5, 3.0), 0.3)


def wave(c: Ctx) -> None:
    w = envelope(c.u, 0.2)
    osc = np.sin(TWO_PI * c.rng.uniform(1.5, 2.5) * c.t)
    arm(c, "r", 1.45 + 0.1 * osc, 0.0, 1.2 + 0.4 * osc, w=w, rot=np.pi / 2)  # arm out, forearm up
    c.add("r_wrist", w * 0.3 * osc)


def wave_both(c: Ctx) -> None:
    w = envelope(c.u, 0.2)
    osc = np.sin(TWO_PI * c.rng.uniform(1.2, 2.0) * c.t)
    for s in "lr":
        arm(c, s, 2.6 + 0.2 * osc, 0.5 + 0.4 * osc, 0.3, w=w)


def clap(c: Ctx) -> None:
    w = envelope(c.u, 0.2)
    osc = 0.5 + 0.5 * np.cos(TWO_PI * c.rng.uniform(2.0, 3.0) * c.t)
    for s in "lr":
        arm(c, s, 1.1, 0.5 * osc - 0.35, 1.2, w=w, rot=-0.6)


def punch(c: Ctx) -> None:
    count = int(c.rng.integers(2, 5))
    w = envelope(c.u, 0.15)
    k = np.floor(c.u * count)
    jab = np.sin(np.pi * ((c.u * count) % 1.0)) ** 2
    right = (k % 2 == 0).astype(float)
    guard = dict(flex=0.9, abd=0.1, elbow=2.2)
    for s, mine in (("r", right), ("l", 1 - right)):
        ext = jab * mine
        arm(c, s, guard["flex"] + 0.6 * ext, guard["abd"], guard["elbow"] * (1 - ext) + 0.1 * ext, w=w)
    c.add("spine_twist", w * 0.25 * jab * (2 * right - 1))
    c.add("l_hip_flex", w * 0.2)
    c.add("r_hip_flex", -w * 0.1)


def throw(c: Ctx) -> None:
    wind = smoothstep(c.u / 0.45) * (1 - smoothstep((c.u - 0.45) / 0.15))
    release = smoothstep((c.u - 0.45) / 0.15) * (1 - smoothstep((c.u - 0.75) / 0.25))
    arm(
        c,
        "r",
        2.6 * wind + 1.4 * release,
        0.9 * wind,
        1.6 * wind + 0.1 * release,
        w=np.maximum(wind, release),
    )
    arm(c, "l", 1.2, 0.2, 0.4, w=wind)
    c.add("spine_twist", -0.4 * wind + 0.4 * release)
    c.add("spine_bend", -0.15 * wind + 0.3 * release)
    c.add("l_hip_flex", 0.35 * release)


def _hand_to_head(
    c: Ctx,
    side: str,
    flex: float,
    abd: float,
    elbow: float,
    osc_amp: float,
    osc_freq: float,
    neck: tuple[str, float] | None = None,
) -> None:
    w = envelope(c.u, 0.25)
    osc = osc_amp * np.sin(TWO_PI * osc_freq * c.t)
    arm(c, side, flex + osc, abd, elbow + osc, w=w)
    if neck is not None:
        c.add(neck[0], w * neck[1])


def drink(c: Ctx) -> None:
    _hand_to_head(c, "r", 1.3, 0.1, 2.3, 0.0, 0.0, neck=("neck_bend", -0.35))


def eat(c: Ctx) -> None:
    _hand_to_head(c, "r", 1.1, 0.15, 2.2, 0.25, c.rng.uniform(0.8, 1.3), neck=("neck_bend", 0.15))


def phone_call(c: Ctx) -> None:
    _hand_to_head(c, "r", 1.0, 0.7, 2.5, 0.0, 0.0, neck=("neck_tilt", -0.15))


def scratch_head(c: Ctx) -> None:
    _hand_to_head(c, "r", 2.3, 0.6, 2.2, 0.12, c.rng.uniform(2.5, 4.0), neck=("neck_bend", 0.15))


def salute(c: Ctx) -> None:
    _hand_to_head(c, "r", 1.2, 1.3, 2.4, 0.0, 0.0)


def check_watch(c: Ctx) -> None:
    _hand_to_head(c, "l", 0.9, -0.3, 1.8, 0.0, 0.0, neck=("neck_bend", 0.5))


def look_around(c: Ctx) -> None:
    w = envelope(c.u, 0.15)
    sweep = np.sin(TWO_PI * c.rng.uniform(0.3, 0.5) * c.t + c.rng.uniform(0, np.pi))
    c.add("neck_turn", w * c.r(0.7, 1.0) * sweep)
    c.add("spine_twist", w * 0.25 * sweep)


def nod(c: Ctx) -> None:
    w = envelope(c.u, 0.2)
    c.add("neck_bend", w * c.r(0.25, 0.4) * np.sin(TWO_PI * c.rng.uniform(1.5, 2.2) * c.t) ** 2)


def shake_head(c: Ctx) -> None:
    w = envelope(c.u, 0.2)
    c.add("neck_turn", w * c.r(0.35, 0.5) * np.sin(TWO_PI * c.rng.uniform(1.5, 2.2) * c.t))


def reach_forward(c: Ctx) -> None:
    w = envelope(c.u, 0.35)
    arm(c, "r", 1.55, 0.0, 0.05, w=w)
    c.add("spine_bend", 0.2 * w)
    c.add("spine_twist", 0.15 * w)


def _push_pull(c: Ctx, push: bool) -> None:
    w = envelope(c.u, 0.2)
    x = smoothstep((c.u - 0.15) / 0.6)
    x = x if push else 1 - x
    for s in "lr":
        arm(c, s, 1.2 + 0.35 * x, -0.1, 2.0 * (1 - x) + 0.1, w=w)
    c.add("spine_bend", w * (0.3 * x if push else -0.1 * (1 - x)))
    c.add("l_hip_flex", w * 0.3)
    c.add("r_knee", w * 0.2)


def push(c: Ctx) -> None:
    _push_pull(c, True)


def pull(c: Ctx) -> None:
    _push_pull(c, False)


def point(c: Ctx) -> None:
    w = envelope(c.u, 0.3)
    arm(c, "r", 1.6, c.rng.uniform(0.0, 0.9), 0.05, w=w)
    c.add("neck_turn", -0.2 * w)


def stretch(c: Ctx) -> None:
    w = envelope(c.u, 0.3)
    for s in "lr":
        arm(c, s, 3.0, 0.15, 0.05, w=w)
    c.add("spine_bend", -0.2 * w)
    c.add("neck_bend", -0.25 * w)


def arm_circles(c: Ctx) -> None:
    w = envelope(c.u, 0.15)
    phi = TWO_PI * c.rng.uniform(0.8, 1.2) * c.t
    for s in "lr":
        arm(c, s, 1.5 + 0.6 * np.sin(phi), 1.5 + 0.6 * np.cos(phi), 0.05, w=w)


def twist_torso(c: Ctx) -> None:
    w = envelope(c.u, 0.2)
    osc = np.sin(TWO_PI * c.rng.uniform(0.4, 0.7) * c.t)
    c.add("spine_twist", w * c.r(0.5, 0.8) * osc)
    for s in "lr":
        arm(c, s, 1.4, 0.3, 1.8, w=w)


def side_bend(c: Ctx) -> None:
    w = envelope(c.u, 0.2)
    osc = np.sin(TWO_PI * c.rng.uniform(0.3, 0.5) * c.t)
    c.add("spine_side", w * c.r(0.35, 0.5) * osc)
    arm(c, "l", 0.3, 2.8, 0.3, w=w * np.clip(osc, 0, 1))
    arm(c, "r", 0.3, 2.8, 0.3, w=w * np.clip(-osc, 0, 1))


def fold_arms(c: Ctx) -> None:
    w = envelope(c.u, 0.25)
    for s in "lr":
        arm(c, s, 0.6, -0.2, 2.2, w=w, rot=-0.9)


def hands_on_hips(c: Ctx) -> None:
    w = envelope(c.u, 0.25)
    for s in "lr":
        arm(c, s, -0.2, 0.7, 1.7, w=w, rot=0.5)


def type_keyboard(c: Ctx) -> None:
    w = envelope(c.u, 0.2)
    for s, ph in (("l", 0.0), ("r", np.pi)):
        arm(c, s, 0.55, 0.1, 1.45, w=w)
        c.add(f"{s}_wrist", w * 0.12 * np.sin(TWO_PI * 3.0 * c.t + ph))
    c.add("neck_bend", w * 0.3)


def wipe(c: Ctx) -> None:
    w = envelope(c.u, 0.2)
    phi = TWO_PI * c.rng.uniform(0.8, 1.2) * c.t
    arm(c, "r", 0.9 + 0.25 * np.sin(phi), 0.3 + 0.35 * np.cos(phi), 0.7, w=w)
    c.add("spine_bend", 0.35 * w)
    c.add("neck_bend", 0.3 * w)


def bow(c: Ctx) -> None:
    w = np.sin(np.pi * c.u) ** 2
    hinge(c, c.r(0.5, 0.8) * w)
    c.add("neck_bend", 0.2 * w)


def bend_forward(c: Ctx) -> None:
    w = envelope(c.u, 0.3)
    hinge(c, c.r(1.1, 1.4) * w)
    c.add("spine_bend", 0.3 * w)
    for s in "lr":
        arm(c, s, 0.3, 0.05, 0.1, w=w)


_CARRY = dict(flex=0.5, abd=0.0, elbow=1.4)


def _reach_down(c: Ctx, carry_before: bool) -> None:
    """Bend to the floor and back; the arms carry after the bottom (pick up) or before it (put down).

    ``put_down`` is the exact time mirror of ``pick_up`` (same trajectory at phase ``1 - u``), so the two
    differ only in temporal order.
    """
    u = 1.0 - c.u if carry_before else c.u
    down = np.sin(np.pi * np.clip((u - 0.1) / 0.8, 0, 1)) ** 2
    hinge(c, 1.0 * down)
    for s in "lr":
        c.add(f"{s}_knee", 0.7 * down)
        c.add(f"{s}_hip_flex", 0.35 * down)
    foot_flat(c)
    c.add("neck_bend", 0.3 * down)
    carry = np.where(u < 0.5, 0.0, smoothstep((u - 0.5) / 0.4))
    for s in "lr":
        arm(
            c,
            s,
            0.9 * down + _CARRY["flex"] * carry * (1 - down),
            0.0,
            _CARRY["elbow"] * carry * (1 - down) + 0.1,
            w=np.maximum(down, carry),
        )


def pick_up(c: Ctx) -> None:
    _reach_down(c, carry_before=False)


def put_down(c: Ctx) -> None:
    _reach_down(c, carry_before=True)


P = Primitive
PRIMITIVES: dict[str, Primitive] = {
    p.name: p
    for p in (
        P("walk", walk, (2.0, 4.5), STAND),
        P("walk_backward", walk_backward, (1.5, 3.0), STAND),
        P("run", run, (2.0, 4.0), STAND),
        P("march", march, (2.0, 4.0), STAND),
        P("side_step_left", side_step_left, (1.2, 2.5), STAND),
        P("side_step_right", side_step_right, (1.2, 2.5), STAND),
        P("turn_left", turn_left, (1.0, 2.0), STAND),
        P("turn_right", turn_right, (1.0, 2.0), STAND),
        P("jump", jump, (1.0, 2.5), STAND),
        P("jump_forward", jump_forward, (1.0, 2.2), STAND),
        P("hop", hop, (1.5, 3.0), STAND),
        P("kick", kick, (0.9, 1.6), STAND),
        P("jumping_jack", jumping_jack, (1.8, 4.0), STAND),
        P("sit_down", _posture_change("sit", lean=0.5), (1.2, 2.2), STAND, "sit"),
        P("stand_up", _posture_change("stand", lean=0.6), (1.2, 2.2), frozenset({"sit"}), "stand"),
        P("crouch_down", _posture_change("crouch"), (1.0, 2.0), STAND, "crouch"),
        P("rise", _posture_change("stand", lean=0.2), (1.0, 2.0), frozenset({"crouch"}), "stand"),
        P("lie_down", lie_down, (2.0, 3.5), STAND, "lie"),
        P("get_up", get_up, (2.0, 3.5), frozenset({"lie"}), "stand"),
        P("sit_up", sit_up, (2.0, 4.0), frozenset({"lie"})),
        P("squat", squat, (1.8, 3.5), STAND),
        P("stand", stand_still, (1.0, 3.0), STAND),
        P("sit_still", sit_still, (1.5, 4.0), frozenset({"sit"})),
        P("lie_still", lie_still, (2.0, 5.0), frozenset({"lie"})),
        P("raise_left_arm", raise_left_arm, (1.2, 2.5)),
        P("raise_right_arm", raise_right_arm, (1.2, 2.5)),
        P("raise_both_arms", raise_both_arms, (1.2, 2.5)),
        P("wave", wave, (1.5, 3.0)),
        P("wave_both", wave_both, (1.5, 3.0), STAND),
        P("clap", clap, (1.2, 2.5)),
        P("punch", punch, (1.2, 2.5), STAND),
        P("throw", throw, (1.0, 1.8), STAND),
        P("drink", drink, (1.5, 3.0)),
        P("eat", eat, (2.0, 4.0)),
        P("phone_call", phone_call, (2.0, 4.5)),
        P("scratch_head", scratch_head, (1.0, 2.0)),
        P("salute", salute, (1.2, 2.5)),
        P("check_watch", check_watch, (1.0, 2.0)),
        P("look_around", look_around, (1.5, 3.5)),
        P("nod", nod, (0.8, 1.8)),
        P("shake_head", shake_head, (0.8, 1.8)),
        P("reach_forward", reach_forward, (1.0, 2.0)),
        P("push", push, (1.0, 2.0), STAND),
        P("pull", pull, (1.0, 2.0), STAND),
        P("point", point, (1.0, 2.2)),
        P("stretch", stretch, (1.5, 3.0), STAND),
        P("arm_circles", arm_circles, (1.8, 3.5), STAND),
        P("twist_torso", twist_torso, (1.5, 3.0), STAND),
        P("side_bend", side_bend, (1.8, 3.5), STAND),
        P("fold_arms", fold_arms, (1.2, 3.0)),
        P("hands_on_hips", hands_on_hips, (1.2, 3.0), STAND),
        P("type", type_keyboard, (2.0, 4.0), frozenset({"sit"})),
        P("wipe", wipe, (1.5, 3.5), STAND),
        P("bow", bow, (1.0, 2.0), STAND),
        P("bend_forward", bend_forward, (1.2, 2.5), STAND),
        P("pick_up", pick_up, (1.2, 2.2), STAND),
        P("put_down", put_down, (1.2, 2.2), STAND),
    )
}
