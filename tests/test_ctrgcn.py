"""CTR-GCN: exact official parameter counts, the A.x topology convention, initialisation, shapes."""

from __future__ import annotations

import pytest
import torch

from sasi_zoo import create_model
from sasi_zoo.models import tiny_config
from sasi_zoo.models.backbones.base import count_parameters
from sasi_zoo.models.backbones.ctrgcn import CTRGC
from sasi_zoo.models.graph import spatial_graph


@pytest.mark.parametrize(
    ("kwargs", "expected"),
    [
        ({}, 1_446_522),  # official_counts.md: 60 classes, 3 channels, 25 joints, 1 person
        ({"num_classes": 120}, 1_461_942),  # + 60 * (256 + 1)
        ({"num_persons": 2}, 1_446_672),  # the repo's NTU default: data BN grows by 2 * 75
        # timestamp, by hand: data BN +2*25; per subset conv1/conv2 +8 each and conv3 +64 (x3 subsets);
        # the input block's 1x1 down-projection +64  ->  50 + 240 + 64 = 354
        ({"in_channels": 4}, 1_446_522 + 354),
    ],
)
def test_official_parameter_counts(kwargs: dict, expected: int) -> None:
    assert count_parameters(create_model("ctrgcn", **kwargs)) == expected


def test_ctrgc_at_init_applies_the_subset_adjacency_as_a_times_x() -> None:
    torch.manual_seed(0)
    gc = CTRGC(4, 8, rel_channels=8)
    a = torch.from_numpy(spatial_graph()[1])  # the "inward" subset
    x = torch.randn(2, 4, 5, 25)
    out = gc(x, a, torch.zeros(1))  # alpha = 0: the refinement vanishes, only A remains
    x3 = gc.conv3(x)
    expected = torch.zeros_like(x3)
    for u in range(25):  # out[n, c, t, u] = sum_v A[u, v] x3[n, c, t, v]
        for v in range(25):
            expected[..., u] += a[u, v] * x3[..., v]
    torch.testing.assert_close(out, expected)


def test_initialisation_follows_the_official_code() -> None:
    model = create_model("ctrgcn")
    gcn = model.blocks[0].gcn
    torch.testing.assert_close(gcn.PA.detach(), torch.from_numpy(spatial_graph()))
    assert float(gcn.alpha) == 0.0
    assert torch.all(gcn.bn.weight == 1e-6)
    assert len(model.blocks) == 10 and model.feature_dim == 256
    tcn_bn = model.blocks[3].tcn.branches[0][1].weight
    assert not torch.all(tcn_bn == 1.0) and abs(float(tcn_bn.mean()) - 1.0) < 0.02  # ~ N(1, 0.02)
    assert 0.1 < float(model.fc.weight.std()) / (2 / 60) ** 0.5 < 1.2


def test_tiny_shapes_with_timestamp_channel() -> None:
    model = create_model("ctrgcn", num_classes=7, in_channels=4, **tiny_config("ctrgcn"))
    (x,) = model.example_inputs(batch_size=2, num_frames=16)
    assert x.shape == (2, 4, 16, 25, 1)
    feats = model.forward_features(x)
    assert feats.shape == (2, 1, model.feature_dim, 4, 25)  # two stride-2 stages: T 16 -> 4
    assert model.forward_head(feats).shape == (2, 7)


def test_full_size_forward_at_small_t() -> None:
    model = create_model("ctrgcn").eval()
    with torch.no_grad():
        assert model(torch.randn(1, 3, 8, 25, 1)).shape == (1, 60)


def test_bad_inputs_give_clear_errors() -> None:
    model = create_model("ctrgcn", **tiny_config("ctrgcn"))
    with pytest.raises(ValueError, match="V=25"):
        model(torch.randn(2, 3, 16, 24, 1))
    with pytest.raises(ValueError, match="build the model with num_persons=2"):
        model(torch.randn(2, 3, 16, 25, 2))
    with pytest.raises(ValueError, match="divisible by 4"):
        create_model("ctrgcn", base_channels=6)
