"""InfoGCN++: parameter count, shapes, loss terms, causality, the early-recognition readout, the ODE."""

from __future__ import annotations

import math

import pytest
import torch

from sasi_zoo.models import create_model, tiny_config
from sasi_zoo.models.backbones.base import count_parameters
from sasi_zoo.models.backbones.infogcnpp import LatentODE
from sasi_zoo.models.graph import symmetric_normalized_adjacency

UNUSED_HEADS = 9 * (128 * 60 + 60)  # c1 .. c9 of the official model, never used with num_cls = 1


@pytest.mark.parametrize(("num_classes", "official"), [(60, 613_747), (120, 691_147)])
def test_parameter_count_is_official_minus_unused_heads(num_classes: int, official: int) -> None:
    unused = 9 * (128 * num_classes + num_classes)
    assert count_parameters(create_model("infogcnpp", num_classes=num_classes)) == official - unused
    assert unused == UNUSED_HEADS * num_classes // 60


def _tiny(**kw: object) -> torch.nn.Module:
    torch.manual_seed(0)
    return create_model("infogcnpp", **{**tiny_config("infogcnpp"), **kw})


def test_tiny_shapes_two_persons_and_timestamp_channel() -> None:
    model = _tiny(in_channels=4, num_persons=2, num_classes=5).eval()
    x = torch.randn(2, 4, 16, 25, 2)
    assert model.forward_features(x).shape == (2, 2, model.feature_dim, 16, 25)
    assert model(x).shape == (2, 5)
    assert model.forward_frames(x).shape == (2, 5, 16)
    assert model(torch.randn(2, 4, 40, 25, 2)).shape == (2, 5)  # resampled to num_frames


def test_every_loss_term_is_finite_and_has_gradients() -> None:
    model = _tiny(num_persons=2).train()
    x = torch.randn(3, 3, 16, 25, 2)
    x[0, :, 10:] = 0  # an observed prefix of 10 frames
    logits, losses = model.forward_train(x, torch.tensor([0, 1, 2]), label_smoothing=0.1)
    assert logits.shape == (3, 60) and set(losses) == {"cls", "recon", "feat"}
    for name, loss in losses.items():
        assert torch.isfinite(loss), name
        grads = torch.autograd.grad(loss, list(model.parameters()), retain_graph=True, allow_unused=True)
        assert any(g is not None and g.abs().sum() > 0 for g in grads), name
    # the reconstruction term reaches the decoder, the feature term the ODE
    (g_rec,) = torch.autograd.grad(losses["recon"], [model.recon_decoder[2].weight], retain_graph=True)
    (g_ode,) = torch.autograd.grad(losses["feat"], [model.ode.proj.weight])
    assert g_rec.abs().sum() > 0 and g_ode.abs().sum() > 0


def test_loss_weights_scale_the_terms() -> None:
    x, y = torch.randn(2, 3, 16, 25, 1), torch.tensor([0, 1])
    base = _tiny().train().forward_train(x, y)[1]
    scaled = _tiny(lambda_recon=0.2, lambda_feat=0.0).train().forward_train(x, y)[1]
    assert torch.allclose(scaled["recon"], 2 * base["recon"]) and scaled["feat"] == 0
    assert torch.allclose(scaled["cls"], base["cls"])


def test_causal_per_frame_logits() -> None:
    model = _tiny().eval()
    x = torch.randn(1, 3, 16, 25, 1)
    changed = x.clone()
    changed[:, :, 9:] = torch.randn_like(changed[:, :, 9:])
    with torch.no_grad():
        a, b = model.forward_frames(x), model.forward_frames(changed)
    assert torch.allclose(a[..., :9], b[..., :9], atol=1e-5)
    assert not torch.allclose(a[..., 9:], b[..., 9:], atol=1e-3)


def test_prefix_readout_is_the_logit_at_the_last_observed_frame() -> None:
    model = _tiny().eval()
    full = torch.randn(2, 3, 16, 25, 1)
    prefix = full.clone()
    prefix[0, :, 4:] = 0  # 4 observed frames
    prefix[1, :, 12:] = 0  # 12 observed frames
    with torch.no_grad():
        frames = model.forward_frames(full)
        logits = model(prefix)
    assert torch.allclose(logits[0], frames[0, :, 3], atol=1e-5)
    assert torch.allclose(logits[1], frames[1, :, 11], atol=1e-5)


@pytest.mark.parametrize(("observed", "expected"), [(500, 63), (250, 31), (125, 15)])
def test_resampled_readout_frame(observed: int, expected: int) -> None:
    # 500 -> 64 frames: official ratio r is read at ceil(64 r) - 1
    model = create_model("infogcnpp", num_frames=64)
    x = torch.zeros(1, 3, 500, 25, 1)
    x[:, :, :observed] = 1.0
    resampled, last = model.resample(x)
    assert resampled.shape == (1, 3, 64, 25, 1) and int(last) == expected
    assert torch.all(resampled[:, :, : expected + 1] == 1.0)  # the readout sees observed frames only


def test_symmetric_normalized_adjacency_hand_entries() -> None:
    a = symmetric_normalized_adjacency("ntu25")
    # joint 1 (idx 0): neighbours 2, 13, 17 -> degree 3 + 2; joint 2 (idx 1): 1, 21 -> 2 + 2
    assert a[0, 0] == pytest.approx(2 / 5)
    assert a[0, 1] == pytest.approx(1 / math.sqrt(5 * 4))
    assert a[0, 2] == 0 and (a == a.T).all()


def test_ode_takes_one_euler_step_per_unit_time() -> None:
    ode = LatentODE(4, torch.eye(3))
    with torch.no_grad():
        ode.proj.weight.zero_()
        ode.proj.bias.copy_(torch.tensor([1.0, -2.0, 0.5, 0.0]))
    z0 = torch.randn(2, 5, 4, 3)
    zs = ode(z0, 3)  # f == proj.bias, so z_k = z_0 + k * bias
    for k, z in enumerate(zs, start=1):
        assert torch.allclose(z, z0 + k * ode.proj.bias.view(1, 1, 4, 1))
