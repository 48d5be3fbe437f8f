"""DeGCN: official parameter counts, shapes, the two streams' losses and the deformable temporal sampling."""

from __future__ import annotations

import pytest
import torch
import torch.nn.functional as F

from sasi_zoo.models import create_model, tiny_config
from sasi_zoo.models.backbones.base import count_parameters
from sasi_zoo.models.backbones.degcn import DeTGC, deformable_temporal_sample


def _tiny(**kw):
    torch.manual_seed(0)
    return create_model("degcn", **{**tiny_config("degcn"), **kw})


@pytest.mark.parametrize(
    ("kwargs", "official"),
    [({"num_classes": 60}, 1_380_604), ({"num_classes": 120}, 1_411_444), ({"num_persons": 2}, 1_380_754)],
)
def test_parameter_counts_match_official(kwargs, official):
    assert count_parameters(create_model("degcn", **kwargs)) == official


def test_shapes_persons_timestamp_and_odd_length():
    model = _tiny().eval()
    x = torch.randn(2, 3, 16, 25, 1)
    assert model.forward_features(x).shape == (2, 1, 128, 8, 25) and model.feature_dim == 128
    assert model(x).shape == (2, 60)
    two = _tiny(num_persons=2).eval()
    assert two(torch.randn(2, 3, 16, 25, 2)).shape == (2, 60)
    with pytest.raises(ValueError, match="num_persons=2"):
        two(x)
    four = _tiny(in_channels=4).eval()
    assert four.forward_features(torch.randn(1, 4, 15, 25, 1)).shape == (1, 1, 128, 8, 25)
    with pytest.raises(ValueError, match="multiple of 32"):
        create_model("degcn", base_channels=16)


def test_two_stream_losses_fused_logits_and_gradients():
    model = _tiny().train()
    x, y = torch.randn(3, 3, 16, 25, 1), torch.tensor([0, 5, 7])
    logits, losses = model.forward_train(x, y, label_smoothing=0.1)
    assert set(losses) == {"ce_stream0", "ce_stream1"}
    assert all(torch.isfinite(v) for v in losses.values())
    features = model.forward_features(x)  # same batch, same BN batch statistics
    per_stream = [fc(p) for fc, p in zip(model.fc, model.pool_features(features).split(64, dim=1))]
    assert torch.allclose(logits, per_stream[0] + per_stream[1], atol=1e-5)
    assert torch.allclose(
        losses["ce_stream1"], F.cross_entropy(per_stream[1], y, label_smoothing=0.1), atol=1e-6
    )
    losses["ce_stream0"].backward()
    assert model.streams[0][0].gcn.A.grad is not None and model.fc[0].weight.grad is not None
    assert all(p.grad is None or not p.grad.any() for p in model.streams[1].parameters())  # independent
    offsets = model.streams[0][1].tcn.branches[1][-1].offsets
    assert offsets.grad is not None and torch.isfinite(offsets.grad).all() and offsets.grad.abs().sum() > 0


def test_offsets_initialised_to_official_linspace():
    branches = _tiny().streams[0][0].tcn.branches
    assert torch.allclose(branches[0][-1].offsets.data, torch.tensor([-2.0, -2 / 3, 2 / 3, 2.0]))
    assert torch.allclose(branches[1][-1].offsets.data, torch.tensor([-4.0, -4 / 3, 4 / 3, 4.0]))


def test_sampling_identity_shift_interpolation_and_edges():
    x = torch.arange(100.0).reshape(1, 1, 100, 1).expand(2, 3, 100, 4)
    frames = torch.arange(100.0)
    assert torch.equal(deformable_temporal_sample(x, frames), x)  # zero offsets: the identity
    shifted = deformable_temporal_sample(x, frames + 3)
    assert torch.equal(shifted[:, :, :97], x[:, :, 3:])  # integer offset: a shift ...
    assert torch.equal(shifted[:, :, 97:], x[:, :, 99:].expand(2, 3, 3, 4))  # ... repeating the last frame
    mixed = deformable_temporal_sample(x, torch.tensor([2.25, -1.5, 80.5, 99.75]))
    assert torch.allclose(mixed[0, 0, :, 0], torch.tensor([2.25, 0.0, 80.5, 99.0]))
    # beyond frame 63 (the official hard-coded clamp for a 64-frame stage) frames are read, not clamped
    assert mixed[0, 0, 2, 0].item() == 80.5


def test_detgc_with_integer_offsets_equals_replicate_padded_conv():
    torch.manual_seed(0)
    layer = DeTGC(channels=3, eta=4, stride=2).eval()
    with torch.no_grad():
        layer.offsets.copy_(torch.tensor([-1.0, 0.0, 1.0, 2.0]))
    x = torch.randn(2, 3, 70, 5)
    conv, bn = layer.conv_out
    padded = F.pad(x, (0, 0, 1, 2), mode="replicate")  # frames -1 .. T+1 read as the edge frames
    expected = bn(F.conv2d(padded, conv.weight.squeeze(-1), conv.bias, stride=(2, 1)).unsqueeze(2)).squeeze(2)
    assert torch.allclose(layer(x), expected, atol=1e-5)


def test_detgc_fast_path_equals_its_conv3d():
    torch.manual_seed(3)
    layer = DeTGC(channels=8, eta=4, stride=2).eval()
    with torch.no_grad():
        layer.conv_out[1].running_mean.normal_()
        layer.conv_out[1].running_var.uniform_(0.5, 2.0)
    x = torch.randn(2, 8, 20, 5)
    positions = (torch.arange(0, 20, 2.0)[None] + layer.offsets[:, None]).reshape(-1)
    sampled = deformable_temporal_sample(x, positions).reshape(2, 8, 4, 10, 5)
    assert torch.allclose(layer(x), layer.conv_out(sampled).squeeze(2), atol=1e-5)
