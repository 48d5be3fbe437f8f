"""``Recognizer``: a loaded artifact applied to one's own recordings with its own preprocessing.

``Recognizer.from_pretrained(SRC).predict(joints, fps, ratio=0.5)`` returns the top-k class names with
probabilities (and, for SASI, the sub-action texts its segmenter predicted on the observed prefix). What a
module is decides how it is called (``README``'s contracts): a ``SASIPipeline`` ``forward_with_details(x,
valid_len)``, a segmenter ``predict_sub_actions(x, valid_len)`` (sub-actions only), any other network
``net(x)``. The device is the module's own; nothing is moved unless ``device`` is given.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from typing import Any

import numpy as np
import torch
from torch import Tensor, nn

from sasi_zoo.core.batch import NONE_INDEX
from sasi_zoo.inference.preprocess import Preprocessing, center, model_input, to_30fps
from sasi_zoo.models.sasi_pipeline import SASIPipeline


def module_device(module: nn.Module) -> torch.device:
    """The device of a module's first parameter or buffer (CPU for a module with neither)."""
    for tensor in itertools.chain(module.parameters(), module.buffers()):  # lazily: the first one only
        return tensor.device
    return torch.device("cpu")


def is_segmenter(module: nn.Module) -> bool:
    return hasattr(module, "predict_sub_actions") and not isinstance(module, SASIPipeline)


class Recognizer:
    """Preprocessing + network + label names; see the module docstring.

    Args:
        model: an eval-mode module as ``sasi_zoo.from_pretrained`` returns it.
        preprocessing: the artifact's ``preprocessing`` dict (default: ``model.preprocessing``).
        label_maps: ``{"actions": [...], "sub_actions": [...]}`` (default: ``model.label_maps``).
        device: move the model there (default: leave it where it is).
    """

    def __init__(
        self,
        model: nn.Module,
        preprocessing: dict[str, Any] | None = None,
        label_maps: dict[str, list[str]] | None = None,
        device: str | torch.device | None = None,
    ) -> None:
        self.model = model.eval() if device is None else model.to(device).eval()
        raw = preprocessing if preprocessing is not None else getattr(model, "preprocessing", None)
        self.preprocessing_dict = raw
        self.pre = Preprocessing.from_dict(raw, type(model).__name__)
        self.label_maps = label_maps if label_maps is not None else getattr(model, "label_maps", None)
        self.segmenter_only = is_segmenter(model)

    @classmethod
    def from_pretrained(cls, source: str, device: str | None = None, **kwargs: Any) -> Recognizer:
        """Load ``source`` (folder, Hub id, ``.ckpt``, ``name.tag``) with ``sasi_zoo.from_pretrained``."""
        from sasi_zoo import from_pretrained

        return cls(from_pretrained(source), device=device, **kwargs)

    @property
    def device(self) -> torch.device:
        return module_device(self.model)

    # --- names ---------------------------------------------------------------------------------------------
    def action_name(self, index: int) -> str:
        actions = (self.label_maps or {}).get("actions")
        return actions[index] if actions and index < len(actions) else f"class_{index}"

    def sub_action_name(self, index: int) -> str:
        subs = (self.label_maps or {}).get("sub_actions")
        return subs[index] if subs and index < len(subs) else f"sub_action_{index}"

    # --- tensors -------------------------------------------------------------------------------------------
    def prepare(self, joints: np.ndarray, fps: float, what: str = "joints") -> np.ndarray:
        """The centred 30-fps recording (what the preprocessing cache holds for a training sequence)."""
        return center(to_30fps(joints, fps, what), self.pre)

    def batch(self, centred: np.ndarray, ratios: Sequence[float]) -> tuple[Tensor, Tensor, list[np.ndarray]]:
        """``x (R, C, T, V, 1)``, ``valid_len (R,)`` and each row's observed 30-fps source frames."""
        items = [model_input(centred, self.pre, r) for r in ratios]
        x = torch.stack([i[0] for i in items]).to(self.device)
        valid = torch.tensor([i[1] for i in items], device=self.device)
        return x, valid, [i[2] for i in items]

    @torch.inference_mode()
    def run(self, x: Tensor, valid_len: Tensor) -> dict[str, Tensor | None]:
        """``{logits, sub_labels, sub_mask, frame_labels}`` (absent parts None) for a model-layout batch."""
        m = self.model
        if isinstance(m, SASIPipeline):
            out = m.forward_with_details(x, valid_len)
            return {k: out[k] for k in ("logits", "sub_labels", "sub_mask", "frame_labels")}
        if self.segmenter_only:
            return {"logits": None, **m.predict_sub_actions(x, valid_len)}
        return {"logits": m(x), "sub_labels": None, "sub_mask": None, "frame_labels": None}

    # --- readable predictions ------------------------------------------------------------------------------
    def describe(self, out: dict[str, Tensor | None], row: int, top_k: int) -> dict[str, Any]:
        """Row ``row`` of :meth:`run`'s output as names: ``label, prob, top_k`` and ``sub_actions``."""
        result: dict[str, Any] = {}
        if out["logits"] is not None:
            probs = out["logits"][row].float().softmax(-1)
            p, i = probs.topk(min(top_k, probs.numel()))
            top = [(self.action_name(int(k)), float(v)) for k, v in zip(i.tolist(), p.tolist())]
            result.update(label=top[0][0], prob=top[0][1], top_k=top)
        if out["sub_labels"] is not None:
            ids = out["sub_labels"][row][out["sub_mask"][row].bool()].tolist()
            result["sub_actions"] = [self.sub_action_name(k) for k in ids if k != NONE_INDEX]
        return result

    def predict(
        self, joints: np.ndarray, fps: float, ratio: float | Sequence[float] = 1.0, top_k: int = 5
    ) -> dict[str, Any] | list[dict[str, Any]]:
        """Predict on a ``(n, 25, 3)`` NTU-25 recording at ``fps`` observed up to ``ratio`` (a list of ratios
        gives a list of results): ``{ratio, label, prob, top_k: [(name, prob), ...], sub_actions}``."""
        ratios = [ratio] if isinstance(ratio, (int, float)) else list(ratio)
        results = self.predict_prepared(self.prepare(joints, fps), ratios, top_k)
        return results[0] if isinstance(ratio, (int, float)) else results

    def predict_prepared(self, centred: np.ndarray, ratios: Sequence[float], top_k: int = 5) -> list[dict]:
        """:meth:`predict` on a recording already through :meth:`prepare` (or the data cache)."""
        x, valid, _ = self.batch(centred, ratios)
        out = self.run(x, valid)
        return [{"ratio": float(r), **self.describe(out, i, top_k)} for i, r in enumerate(ratios)]
