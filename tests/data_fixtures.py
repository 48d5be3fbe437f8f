"""Helpers that write tiny BABEL-format datasets (annotation JSON + joints ``.npz``) for the data tests."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

FIXTURES = Path(__file__).parent / "fixtures" / "babel"


def frame_label(text: str, start: float, end: float, cat: str | None = None) -> dict:
    return {
        "seg_id": f"seg-{text}-{start}",
        "raw_label": text,
        "proc_label": text,
        "act_cat": [cat or text.split()[0]],
        "start_t": start,
        "end_t": end,
    }


def record(sid: int, dur: float, action: str, frames: list[dict] | None, feat_p: str | None = None) -> dict:
    """A dense BABEL record; ``frames=None`` gives ``frame_ann: null``."""
    return {
        "babel_sid": sid,
        "url": f"https://babel-renders.s3.eu-central-1.amazonaws.com/{sid:06d}.mp4",
        "feat_p": feat_p or f"SYN/SYN/{sid}_poses.npz",
        "dur": dur,
        "seq_ann": {
            "babel_lid": f"s{sid}",
            "anntr_id": "a",
            "mul_act": bool(frames),
            "labels": [
                {
                    "seg_id": f"s{sid}",
                    "raw_label": action,
                    "proc_label": action,
                    "act_cat": [action.split()[0]],
                }
            ],
        },
        "frame_ann": None
        if frames is None
        else {"babel_lid": f"f{sid}", "anntr_id": "a", "mul_act": True, "labels": frames},
    }


def ramp_joints(num_frames: int, seed: int = 0) -> np.ndarray:
    """``(T, 25, 3)`` joints whose every value is far from zero (1 + frame index + small noise)."""
    rng = np.random.default_rng(seed)
    base = 1.0 + np.arange(num_frames, dtype=np.float32)[:, None, None]
    return (base + 0.1 * rng.random((num_frames, 25, 3))).astype(np.float32)


def write_motion(motion_root: Path, feat_p: str, joints: np.ndarray, fps: float = 30.0) -> Path:
    path = motion_root / feat_p
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez(path, joints=joints, fps=np.float64(fps))
    return path


def write_split(root: Path, name: str, records: dict | str) -> Path:
    path = root / "babel_v1.0_release" / name
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(
        records if isinstance(records, str) else json.dumps({str(k): v for k, v in records.items()})
    )
    return path


# sub-action scripts of the tiny dataset: holistic action -> [(sub-action, seconds), ...]
SCRIPTS = {
    "pick up box": [("walk", 0.5), ("bend down", 0.7), ("stand up", 0.8)],
    "wave hello": [("stand", 0.6), ("raise arm", 0.5), ("wave", 0.9)],
    "sit on chair": [("walk", 0.6), ("turn", 0.4), ("sit down", 1.0)],
}


def write_tiny_dataset(root: Path, n_train: int = 12, n_val: int = 6, with_transition: bool = True) -> Path:
    """A clean dataset: 3 holistic actions with 3 sub-actions each, joints at 30/60/100/120 fps."""
    rng = np.random.default_rng(0)
    fps_cycle = (30.0, 60.0, 100.0, 120.0)
    splits: dict[str, dict] = {"train.json": {}, "val.json": {}, "test.json": {}}
    actions = list(SCRIPTS)
    sid = 100
    for split, n in (("train.json", n_train), ("val.json", n_val), ("test.json", 2)):
        for k in range(n):
            sid += 1
            action = actions[k % len(actions)]
            t, frames = 0.0, []
            for sub, length in SCRIPTS[action]:
                length = length * float(rng.uniform(0.8, 1.2))
                frames.append(frame_label(sub, round(t, 3), round(t + length, 3)))
                t += length
            dur = round(t, 3)
            if with_transition and k % 2:
                frames.append(frame_label("transition", frames[0]["end_t"] - 0.1, frames[1]["start_t"] + 0.1))
            rec = record(sid, dur, action, frames[::-1])  # unsorted on purpose
            if split == "test.json":
                for lab in rec["seq_ann"]["labels"] + rec["frame_ann"]["labels"]:
                    lab.update(raw_label=None, proc_label=None, act_cat=None)
            splits[split][sid] = rec
            fps = fps_cycle[k % len(fps_cycle)]
            write_motion(root / "motion", rec["feat_p"], ramp_joints(int(round(dur * fps)), seed=sid), fps)
    for name, recs in splits.items():
        write_split(root, name, recs)
    return root
