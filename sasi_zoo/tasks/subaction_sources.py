"""Where SASI's sub-action sequence comes from: the frozen segmenter, or ground truth with errors.

* ``SegmenterSource``: the paper's pipeline. A FACT checkpoint (a file, a segmenter model folder, or a
  run folder: its newest best checkpoint) trained on the same data and split (``python -m sasi_zoo fit
  recipes/segmenter/fact.yaml``) is loaded with ``sasi_zoo.tasks.segmentation.load_segmenter`` and
  frozen (``requires_grad=False``; ``predict_sub_actions`` runs it in eval mode whatever the task's
  mode); ``predict_sub_actions(x, valid_len)`` gives the ordered sub-action labels of the observed prefix
  ("we use the sub-action label outputs without action boundaries").
* ``GroundTruthSource``: Table III. The batch's ground-truth sequence with action-level errors injected by
  ``inject_errors`` so that a chosen fraction of the sub-actions is correctly recognised.

Error model of ``inject_errors`` (the paper: errors "applied at the action level to preserve the
continuity of segmentation outputs ... both the number and class of sub-actions in each sample may
deviate from the ground truth"): every real ground-truth sub-action is independently wrong with
probability ``1 - accuracy``; a wrong one is, with probability 1/3 each,

* substituted: replaced by a different, uniformly drawn sub-action class (never ``"none"``);
* deleted: missed, the sequence gets shorter;
* over-segmented: replaced by two wrong sub-actions (a substitution plus an insertion), longer.

So the per-action accuracy (the paper's Table II metric: ground-truth sub-actions correctly recognised
out of all of them) is ``accuracy`` in expectation and the expected length is unchanged. The draws are
seeded per sample by ``(seed, sid)`` and made slot by slot, so a sample gets the same errors at every
epoch (a deterministic simulated segmenter) and its shorter observed prefixes get the same errors on
the slots they share.
"""

from __future__ import annotations

import warnings
from pathlib import Path
from typing import Any

import torch
from torch import Tensor, nn

from sasi_zoo.core.batch import NONE_INDEX
from sasi_zoo.models.sasi_pipeline import segment_prefix

SEED_STRIDE = 1_000_003
SEGMENTER_HELP = (
    "train the segmenter first with `python -m sasi_zoo fit recipes/segmenter/fact.yaml` (same data and "
    "split), then pass its checkpoint as --model.init_args.segmenter_checkpoint PATH; or use "
    "--model.init_args.sub_action_source ground_truth"
)


def corrupt_sequence(labels: list[int], accuracy: float, num_sub_actions: int, seed: int) -> list[int]:
    """One sample's ground-truth sub-action list with action-level errors (see the module doc)."""
    if accuracy >= 1.0 or not labels:
        return list(labels)
    g = torch.Generator().manual_seed(seed)
    num_real = num_sub_actions - 1
    out: list[int] = []
    for label in labels:  # four uniforms per slot, so a prefix gets the same draws as the whole
        u_wrong, u_kind, u_a, u_b = torch.rand(4, generator=g).tolist()
        if u_wrong < accuracy:
            out.append(label)
            continue
        kind = min(int(u_kind * 3), 2)
        if kind == 1 or num_real < 2:  # deleted (also when no other class exists)
            continue
        out.append(_other_class(label, u_a, num_real))
        if kind == 2:
            out.append(_other_class(label, u_b, num_real))
    return out


def _other_class(label: int, u: float, num_real: int) -> int:
    """A real class (1 .. num_real) other than ``label``, uniform over them for ``u`` uniform in [0, 1)."""
    c = 1 + min(int(u * (num_real - 1)), num_real - 2)
    return c + 1 if c >= label else c


def inject_errors(
    sub_labels: Tensor, sub_mask: Tensor, accuracy: float, num_sub_actions: int, sample_seeds: Tensor
) -> tuple[Tensor, Tensor]:
    """Corrupt a batch ``(N, L)`` of sub-action sequences; the result is padded to its own longest."""
    if not 0.0 <= accuracy <= 1.0:
        raise ValueError(f"segmentation accuracy must be in [0, 1], got {accuracy}")
    if accuracy >= 1.0:
        return sub_labels, sub_mask
    seqs = [
        corrupt_sequence(row[mask].tolist(), accuracy, num_sub_actions, int(seed))
        for row, mask, seed in zip(sub_labels.cpu(), sub_mask.cpu(), sample_seeds.cpu())
    ]
    width = max(1, max(len(s) for s in seqs))
    labels = torch.full((len(seqs), width), NONE_INDEX, dtype=torch.long)
    mask = torch.zeros(len(seqs), width, dtype=torch.bool)
    for i, s in enumerate(seqs):
        labels[i, : len(s)] = torch.tensor(s, dtype=torch.long)
        mask[i, : len(s)] = True
    return labels.to(sub_labels.device), mask.to(sub_labels.device)


class GroundTruthSource(nn.Module):
    """The batch's ground-truth sub-actions, at simulated segmentation ``accuracy`` (Table III)."""

    def __init__(self, num_sub_actions: int, accuracy: float = 1.0, seed: int = 0) -> None:
        super().__init__()
        if not 0.0 <= accuracy <= 1.0:
            raise ValueError(f"segmentation_accuracy must be in [0, 1], got {accuracy}")
        self.num_sub_actions = num_sub_actions
        self.accuracy = accuracy
        self.seed = seed

    def forward(self, batch: dict[str, Tensor]) -> dict[str, Tensor]:
        seeds = self.seed * SEED_STRIDE + batch["sid"]
        labels, mask = inject_errors(
            batch["sub_labels"], batch["sub_mask"], self.accuracy, self.num_sub_actions, seeds
        )
        return {"sub_labels": labels, "sub_mask": mask, "frame_labels": batch["frame_labels"]}


def resolve_segmenter_checkpoint(path: str | None) -> Path:
    """A checkpoint file or a segmenter model folder (``config.json``) as given, or in a run folder
    (``runs/segmenter/fact``) the newest ``*/checkpoints/best-*.ckpt`` (``last.ckpt`` when there is no
    best one)."""
    if path:
        p = Path(path)
        if p.is_file() or (p / "config.json").is_file():
            return p
        if p.is_dir():
            for pattern in ("**/best*.ckpt", "**/last.ckpt", "**/*.ckpt"):
                found = sorted(p.glob(pattern), key=lambda f: f.stat().st_mtime)
                if found:
                    return found[-1]
    raise FileNotFoundError(
        f"segmenter checkpoint {path!r} not found (no file, no .ckpt under it): {SEGMENTER_HELP}"
    )


def segmenter_run_frames(checkpoint: Path) -> int | None:
    """The frame count the segmenter was trained on: ``preprocessing.num_frames`` of a model folder, or
    ``data.init_args.num_frames`` of the run that wrote ``checkpoint`` (its LightningCLI ``config.yaml``,
    one or two folders up); None when neither says."""
    import json

    import yaml

    if (checkpoint / "config.json").is_file():
        preprocessing = json.loads((checkpoint / "config.json").read_text()).get("preprocessing") or {}
        frames = preprocessing.get("num_frames")
        return int(frames) if frames else None
    for folder in (checkpoint.parent, checkpoint.parent.parent):
        config = folder / "config.yaml"
        if config.is_file():
            data = (yaml.safe_load(config.read_text()) or {}).get("data") or {}
            frames = (data.get("init_args") or {}).get("num_frames")
            return int(frames) if frames else None
    return None


class SegmenterSource(nn.Module):
    """The frozen segmenter's predicted sub-actions on the observed prefix of every sample.

    When the segmenter was trained on another frame count than the SASI data (``num_frames``, by default
    read from the segmenter run's ``config.yaml``), the input is resampled to it (``segment_prefix``).

    The segmenter's architecture and frame count travel in the state dict (``get_extra_state``, next to
    its weights ``segmenter.*``), so a SASI checkpoint is complete: when ``checkpoint`` no longer exists (a
    moved run folder), the source is built from the state dict being loaded; used before that, it fails
    with the file-not-found message.
    """

    def __init__(self, checkpoint: str | None, num_sub_actions: int, num_frames: int | None = None) -> None:
        super().__init__()
        self.num_sub_actions = num_sub_actions
        self.num_frames = num_frames
        self.segmenter: nn.Module | None = None
        try:
            path = resolve_segmenter_checkpoint(checkpoint)
        except FileNotFoundError as err:
            self.checkpoint = str(checkpoint)
            self._missing = str(err)
            warnings.warn(
                f"{err}. Continuing only to load a SASI checkpoint that holds its segmenter; anything else "
                "fails at the first batch",
                UserWarning,
                stacklevel=2,
            )
            return
        from sasi_zoo.tasks.segmentation import load_segmenter

        self.checkpoint = str(path)
        self._install(load_segmenter(path), num_frames or segmenter_run_frames(path))

    def _install(self, segmenter: nn.Module, num_frames: int | None) -> None:
        classes = getattr(segmenter, "num_sub_actions", None)
        if classes is not None and int(classes) != self.num_sub_actions:
            raise ValueError(
                f"segmenter {self.checkpoint} predicts {classes} sub-action classes but the data has "
                f"{self.num_sub_actions}: it was trained on other data or label settings; {SEGMENTER_HELP}"
            )
        self.segmenter = segmenter.requires_grad_(False).eval()
        self.num_frames = num_frames

    def get_extra_state(self) -> dict[str, Any]:
        if self.segmenter is None:
            raise FileNotFoundError(self._missing)
        return {
            "architecture": self.segmenter.model_name,
            "model_args": dict(self.segmenter.model_args),
            "num_frames": self.num_frames,
            "source": self.checkpoint,
        }

    def set_extra_state(self, state: dict[str, Any]) -> None:
        """Rebuild the segmenter from a checkpoint's spec when its file was not found (weights load next)."""
        if self.segmenter is None:
            from sasi_zoo.models.registry import create_model

            self._install(create_model(state["architecture"], **state["model_args"]), state.get("num_frames"))
        self.num_frames = state.get("num_frames")

    def _load_from_state_dict(
        self, state_dict: dict[str, Any], prefix: str, *args: Any, **kwargs: Any
    ) -> None:
        key = prefix + "_extra_state"
        if key not in state_dict and self.segmenter is not None:  # written before the spec was stored
            state_dict[key] = self.get_extra_state()
        super()._load_from_state_dict(state_dict, prefix, *args, **kwargs)

    def forward(self, batch: dict[str, Tensor]) -> dict[str, Tensor]:
        if self.segmenter is None:
            raise FileNotFoundError(self._missing)
        return segment_prefix(self.segmenter, batch["x"], batch["valid_len"], self.num_frames)
