"""The official CTR-GCN (``Uason-Chen/CTR-GCN``, ``model/ctrgcn.py``) from a user's checkout, with our
weights copied in, so that ``bench --official-ctrgcn PATH`` times both side by side on the same logits.

Nothing of the official code ships with the zoo (CC BY-NC 4.0): it is imported from ``PATH``.
"""

from __future__ import annotations

import importlib
import re
import sys
from pathlib import Path

import torch
from torch import nn


def official_key(ours: str) -> str:
    """Our CTR-GCN state-dict key -> the official one (``blocks.0.gcn.`` -> ``l1.gcn1.``, ...)."""
    m = re.match(r"blocks\.(\d+)\.(.*)", ours)
    if not m:
        return ours
    rest = m.group(2)
    rest = re.sub(r"^gcn\.", "gcn1.", rest)
    rest = re.sub(r"^tcn\.", "tcn1.", rest)
    rest = re.sub(r"^residual\.0\.", "residual.conv.", rest)
    rest = re.sub(r"^residual\.1\.", "residual.bn.", rest)
    rest = re.sub(r"(branches\.[01])\.3\.", r"\1.3.conv.", rest)
    rest = re.sub(r"(branches\.[01])\.4\.", r"\1.3.bn.", rest)
    return f"l{int(m.group(1)) + 1}.{rest}"


def load_official(path: str | Path, ours: nn.Module) -> nn.Module:
    """The official ``Model`` built like ``ours`` (a full-size ``ctrgcn``) with its weights, eval mode."""
    root = Path(path).expanduser().resolve()
    if not (root / "model" / "ctrgcn.py").is_file():
        raise SystemExit(f"bench: {root} has no model/ctrgcn.py; pass a checkout of Uason-Chen/CTR-GCN")
    if str(root) not in sys.path:
        sys.path.insert(0, str(root))
    module = importlib.import_module("model.ctrgcn")
    net = module.Model(
        num_class=ours.num_classes,
        num_point=ours.num_joints,
        num_person=ours.num_persons,
        graph="graph.ntu_rgb_d.Graph",
        graph_args={"labeling_mode": "spatial"},
        in_channels=ours.in_channels,
    )
    state = {official_key(k): v for k, v in ours.state_dict().items()}
    missing, unexpected = net.load_state_dict(state, strict=False)
    if missing or unexpected:
        raise SystemExit(
            f"bench: the official CTR-GCN at {root} does not take our weights (missing {missing[:3]}, "
            f"unexpected {unexpected[:3]}); it needs the full-size ctrgcn (no --tiny) with 3 or 9 channels"
        )
    return net.eval().requires_grad_(False)  # inference only (the FLOP counter trips over its lambdas else)


def max_logit_difference(a: nn.Module, b: nn.Module, x: torch.Tensor) -> float:
    with torch.inference_mode():
        return float((a(x) - b(x)).abs().max())
