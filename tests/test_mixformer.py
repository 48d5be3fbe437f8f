"""Skeleton-MixFormer: parameter counts, shapes, the 64-frame resampling and the mix operators."""

from __future__ import annotations

import pytest
import torch

from sasi_zoo.models import create_model, tiny_config
from sasi_zoo.models.backbones._resample import resample_frames
from sasi_zoo.models.backbones.base import count_parameters
from sasi_zoo.models.backbones.mixformer import SpatialMixFormer, TemporalTransformer
from sasi_zoo.models.graph import spatial_graph

# Parameters the official modules create but never use, per block of width C:
# alpha (1) + Linear(50, 25) (1,275) + Spa_Atten.bn (2 * C/4) + Tem_Seq_h.bn (2 * C/5).
WIDTHS = [80] * 4 + [160] * 3 + [320] * 3
UNUSED = sum(1 + 50 * 25 + 25 + 2 * (c // 4) + 2 * (c // 5) for c in WIDTHS)


@pytest.mark.parametrize(("num_classes", "official"), [(60, 2_061_048), (120, 2_080_308)])
def test_parameter_count_is_official_minus_unused(num_classes: int, official: int) -> None:
    assert UNUSED == 14_344
    assert count_parameters(create_model("mixformer", num_classes=num_classes)) == official - UNUSED


def test_official_two_person_count() -> None:
    assert count_parameters(create_model("mixformer", num_persons=2)) == 2_065_048 - UNUSED


def _tiny(**kw: object) -> torch.nn.Module:
    return create_model("mixformer", **{**tiny_config("mixformer"), **kw})


@pytest.mark.parametrize(("channels", "persons", "frames"), [(3, 1, 16), (4, 1, 16), (3, 2, 40)])
def test_shapes(channels: int, persons: int, frames: int) -> None:
    torch.manual_seed(0)
    model = _tiny(in_channels=channels, num_persons=persons, num_classes=6)
    x = torch.randn(2, channels, frames, 25, persons)
    assert model.fixed_num_frames == 16 and model.example_inputs(2)[0].shape[2] == 16
    feats = model.forward_features(x)
    assert feats.shape == (2, persons, model.feature_dim, 4, 25)
    logits = model(x)
    assert logits.shape == (2, 6)
    logits.sum().backward()


def test_full_size_is_fixed_at_64_frames() -> None:
    model = create_model("mixformer")
    assert model.fixed_num_frames == 64
    with pytest.raises(ValueError, match="multiple of 4"):
        create_model("mixformer", num_frames=50)


def test_resample_by_hand() -> None:
    # x[t] = t, 4 -> 8 frames, align_corners=False: source (i + 0.5) / 2 - 0.5, clamped to [0, 3]
    x = torch.arange(4.0).reshape(1, 1, 4, 1, 1)
    out = resample_frames(x, 8).flatten().tolist()
    assert out == pytest.approx([0.0, 0.25, 0.75, 1.25, 1.75, 2.25, 2.75, 3.0])


def test_any_input_length_is_resampled_to_the_fixed_one() -> None:
    torch.manual_seed(0)
    model = _tiny().eval()
    pose = torch.randn(1, 3, 1, 25, 1)  # a still pose: resampling to 16 frames gives the same input
    with torch.no_grad():
        assert torch.allclose(model(pose.expand(-1, -1, 500, -1, -1)), model(pose.expand(-1, -1, 16, -1, -1)))


def test_temporal_attention_is_an_unnormalised_sigmoid() -> None:
    torch.manual_seed(0)
    tt = TemporalTransformer(4, 4, frames=5, stride=1).eval()
    x = torch.randn(2, 4, 5, 3)
    z = tt.conv(x)
    q = torch.relu(tt.linear(z[:, :2].mean(dim=(1, 3))))  # mean of the first channel half per frame
    k = torch.relu(tt.linear(z[:, 2:].amax(dim=(1, 3))))  # max of the second half
    att = torch.sigmoid(q[:, :, None] * k[:, None, :])
    expected = tt.bn(torch.stack([z[..., v] @ att for v in range(3)], dim=-1))
    assert torch.allclose(tt(x), expected, atol=1e-5)
    with pytest.raises(ValueError, match="built for 5 frames"):
        tt(torch.randn(1, 4, 6, 3))


def test_group_maps_mixing_weights() -> None:
    torch.manual_seed(0)
    spatial = SpatialMixFormer(8, 16, torch.from_numpy(spatial_graph()))
    maps = spatial.group_maps(torch.randn(2, 16, 5, 25))
    # softmax rows sum to 1: S1/2 + M12/4 -> 0.75, S2/2 + M12/4 + M23/4 -> 1, ..., S4/2 + M34/4 -> 0.75
    sums = maps.sum(-1)
    for g, total in enumerate([0.75, 1.0, 1.0, 0.75]):
        assert torch.allclose(sums[:, g], torch.full_like(sums[:, g], total))


def test_spatial_aggregation_matches_the_materialised_map() -> None:
    torch.manual_seed(0)
    a = torch.from_numpy(spatial_graph())
    spatial = SpatialMixFormer(8, 16, a).eval()
    with torch.no_grad():
        spatial.A_learn.add_(torch.randn_like(spatial.A_learn))  # distinct topology per group
        spatial.bn.weight.fill_(1.0)
    x = torch.randn(2, 8, 5, 25)
    # upstream's formula: A_final[n, k, c] = 0.5 * atten (group c // 4 of 4) + (A + A_learn)[k, c mod 8]
    feats = spatial.conv(x).reshape(2, 3, 16, 5, 25)
    learned = (a[:, None] + spatial.A_learn).repeat(1, 2, 1, 1)  # (3, 16, V, V), channel c -> c mod 8
    finals = []
    for k in range(3):
        att = spatial.group_maps(feats[:, k]).repeat_interleave(4, dim=1)  # (N, 16, V, V)
        finals.append(0.5 * att + learned[k])
    y = torch.einsum("nkctv,nkcvw->nctw", feats, torch.stack(finals, dim=1))
    gate = torch.sigmoid(spatial.reform(y.mean(dim=(2, 3))[:, None]))[:, 0, :, None, None]
    expected = torch.relu(spatial.bn(y + y * gate) + spatial.down(x))
    assert torch.allclose(spatial(x), expected, atol=1e-5)
