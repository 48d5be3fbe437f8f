"""From a sub-action chain to a timed plan, and from a plan to joints.

A :class:`Plan` is everything the annotation needs (segments in seconds, the source frame rate); it is
cheap and drawn first, so that a resumed run rebuilds the JSON without rendering. :func:`render` turns a
plan into ``(T, 25, 3)`` joints at the plan's frame rate:

1. each primitive fills its frames (:mod:`.primitives`), starting from the posture the chain is in;
2. the gap between two primitives is a transition that blends the last pose of one into the first pose
   of the next (smoothstep), as BABEL's "transition" segments are;
3. angles, velocities and jump heights are smoothed with a Gaussian of 50 ms (no kinks at joins);
4. forward kinematics (:mod:`.skeleton`); the heading integrates turns, the ground position integrates
   the body-frame velocity along the heading, and the body is grounded (lowest joint on the floor) plus
   its jump height; a random initial heading and floor position;
5. Gaussian sensor noise (2-8 mm per joint and frame).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.ndimage import gaussian_filter1d

from sasi_zoo.data.synthetic.primitives import POSTURES, PRIMITIVES, Ctx, smoothstep
from sasi_zoo.data.synthetic.skeleton import DOF, NUM_DOFS, Body, forward_kinematics

FPS_CHOICES: tuple[int, ...] = (30, 60, 100, 120, 250)
FPS_WEIGHTS: tuple[float, ...] = (0.2, 0.2, 0.3, 0.25, 0.05)
TRANSITION_S = (0.25, 0.7)
SINGLE_STRETCH = (1.5, 2.5)  # single-primitive sequences last longer, as BABEL's one-action clips do
SMOOTH_S = 0.05
NOISE_M = (0.002, 0.008)


@dataclass(frozen=True)
class Style:
    """A subject: body proportions, movement amplitude and tempo (duration factor)."""

    body: Body
    amp: float
    tempo: float


@dataclass(frozen=True)
class Plan:
    """A timed chain: ``segments[i] = (primitive, start_s, end_s)``; the gaps are transitions."""

    segments: tuple[tuple[str, float, float], ...]
    fps: int
    num_frames: int

    @property
    def duration(self) -> float:
        return self.num_frames / self.fps


def check_chain(chain: list[str]) -> None:
    """Raise if a chain asks a primitive to start in a posture it cannot start in."""
    posture = "stand"
    for name in chain:
        prim = PRIMITIVES[name]
        if posture not in prim.pre:
            raise ValueError(f"primitive {name!r} cannot start in posture {posture!r} (chain {chain})")
        posture = prim.post or posture


def make_plan(chain: list[str], style: Style, rng: np.random.Generator, single: bool = False) -> Plan:
    check_chain(chain)
    fps = int(rng.choice(FPS_CHOICES, p=FPS_WEIGHTS))
    t, segments = 0.0, []
    for i, name in enumerate(chain):
        lo, hi = PRIMITIVES[name].duration
        d = rng.uniform(lo, hi) * style.tempo * (rng.uniform(*SINGLE_STRETCH) if single else 1.0)
        segments.append((name, t, t + d))
        t += d
        if i < len(chain) - 1:
            t += rng.uniform(*TRANSITION_S) * style.tempo
    return Plan(segments=tuple(segments), fps=fps, num_frames=max(1, round(t * fps)))


def _angles(plan: Plan, style: Style, rng: np.random.Generator):
    n, fps = plan.num_frames, plan.fps
    tf = np.arange(n) / fps
    pose = np.zeros((n, NUM_DOFS))
    yaw, air = np.zeros(n), np.zeros(n)
    vel = np.zeros((n, 2))
    posture, heading = "stand", 0.0
    spans: list[tuple[int, int]] = []
    for name, start, end in plan.segments:
        idx = np.nonzero((tf >= start) & (tf < end))[0]
        lo, hi = (int(idx[0]), int(idx[-1]) + 1) if len(idx) else (min(round(start * fps), n - 1),) * 2
        if hi == lo:
            hi = lo + 1
        t = tf[lo:hi] - start
        ctx = Ctx(
            t=t,
            u=np.clip(t / (end - start), 0.0, 1.0 - 1e-9),
            dur=end - start,
            rng=rng,
            amp=style.amp,
            start=POSTURES[posture],
        )
        PRIMITIVES[name].fn(ctx)
        pose[lo:hi], vel[lo:hi], air[lo:hi] = ctx.pose, ctx.vel, ctx.air
        yaw[lo:hi] = heading + ctx.dyaw
        heading += float(ctx.dyaw[-1])
        posture = PRIMITIVES[name].post or posture
        spans.append((lo, hi))
    for (_, a_end), (b_start, _) in zip(spans[:-1], spans[1:]):
        if b_start > a_end:  # transition frames
            w = smoothstep((np.arange(a_end, b_start) - a_end + 1) / (b_start - a_end + 1))[:, None]
            pose[a_end:b_start] = pose[a_end - 1] * (1 - w) + pose[b_start] * w
            yaw[a_end:b_start] = yaw[a_end - 1]
    tail = spans[-1][1]
    if tail < n:
        pose[tail:], yaw[tail:] = pose[tail - 1], yaw[tail - 1]
    return pose, yaw, vel, air


def render(plan: Plan, style: Style, rng: np.random.Generator, noise: bool = True) -> np.ndarray:
    """The plan's joints, ``(num_frames, 25, 3)`` float32, metres, z up."""
    pose, yaw, vel, air = _angles(plan, style, rng)
    sigma = SMOOTH_S * plan.fps
    if plan.num_frames > 1:
        pose, yaw, vel, air = (
            gaussian_filter1d(a, sigma, axis=0, mode="nearest") for a in (pose, yaw, vel, air)
        )
    yaw = yaw + rng.uniform(0.0, 2.0 * np.pi)
    pose[:, DOF["root_yaw"]] = yaw
    joints = forward_kinematics(pose, style.body, np.zeros((plan.num_frames, 3)))
    right = np.stack([np.cos(yaw), np.sin(yaw)], axis=1)
    forward = np.stack([-np.sin(yaw), np.cos(yaw)], axis=1)
    step = (vel[:, :1] * right + vel[:, 1:] * forward) / plan.fps
    xy = rng.uniform(-2.0, 2.0, size=2) + np.cumsum(step, axis=0)
    z = air - joints[..., 2].min(axis=1)
    joints += np.concatenate([xy, z[:, None]], axis=1)[:, None, :]
    if noise:
        joints += rng.normal(0.0, rng.uniform(*NOISE_M), size=joints.shape)
    return joints.astype(np.float32)
