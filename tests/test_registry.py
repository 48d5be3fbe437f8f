"""Every registered network builds at its tiny config, runs forward on ``example_inputs`` and backpropagates.

Parametrised over ``sasi_zoo.list_models()``, so a newly registered model is checked without editing this
file. Gradient check: every trainable parameter owned by a module that ran during the forward receives a
finite gradient (parameters of modules used only in ``forward_train``, or never, are not required to).
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import pytest
import torch
from torch import Tensor, nn

import sasi_zoo
from sasi_zoo.models import tiny_config
from sasi_zoo.models.backbones.base import SkeletonBackbone

MODELS = sasi_zoo.list_models()


def _float_tensors(out: Any) -> Iterator[Tensor]:
    if isinstance(out, Tensor):
        if out.is_floating_point() and out.requires_grad:
            yield out
    elif isinstance(out, dict):
        for value in out.values():
            yield from _float_tensors(value)
    elif isinstance(out, (list, tuple)):
        for value in out:
            yield from _float_tensors(value)


def test_registry_lists_ctrgcn_and_rejects_unknown_names() -> None:
    assert "ctrgcn" in MODELS
    assert sasi_zoo.list_models("ctr*") == ["ctrgcn"]
    with pytest.raises(KeyError, match="unknown model"):
        sasi_zoo.create_model("no_such_model")


@pytest.mark.parametrize("name", MODELS)
def test_tiny_forward_backward(name: str) -> None:
    torch.manual_seed(0)
    model = sasi_zoo.create_model(name, **tiny_config(name))
    assert model.model_name == name
    model.train()
    inputs = model.example_inputs(batch_size=2, num_frames=16)

    ran: set[nn.Module] = set()
    hooks = [m.register_forward_hook(lambda mod, *_: ran.add(mod)) for m in model.modules()]
    out = model(*inputs)
    for hook in hooks:
        hook.remove()

    if isinstance(model, SkeletonBackbone) and isinstance(out, Tensor):
        assert out.shape == (2, model.num_classes)
    floats = list(_float_tensors(out))
    assert floats, f"{name}: forward returned no differentiable float tensor"
    loss = sum(t.float().square().mean() for t in floats)
    assert torch.isfinite(loss), f"{name}: non-finite output"
    loss.backward()

    missing = [
        f"{mod_name}.{p_name}"
        for mod_name, mod in model.named_modules()
        if mod in ran
        for p_name, p in mod.named_parameters(recurse=False)
        if p.requires_grad and p.grad is None
    ]
    assert not missing, f"{name}: parameters of modules that ran got no gradient: {missing[:10]}"
    bad = [n for n, p in model.named_parameters() if p.grad is not None and not torch.isfinite(p.grad).all()]
    assert not bad, f"{name}: non-finite gradients in {bad[:10]}"


@pytest.mark.parametrize("name", MODELS)
def test_backbone_feature_contract(name: str) -> None:
    """``forward_features -> (N, M, D, T', V')`` with ``D = feature_dim``; ``forward = head(features)``."""
    model = sasi_zoo.create_model(name, **tiny_config(name)).eval()
    inputs = model.example_inputs(batch_size=2, num_frames=16)
    if not isinstance(model, SkeletonBackbone) or len(inputs) != 1:
        pytest.skip(f"{name} is not a single-input skeleton backbone")
    with torch.no_grad():
        feats = model.forward_features(inputs[0])
        assert feats.dim() == 5 and feats.shape[:3] == (2, model.num_persons, model.feature_dim)
        torch.testing.assert_close(model.forward_head(feats), model(inputs[0]))
