"""ST-GCN: parameter count, shapes, the spatial partition and the ``x A`` graph convolution."""

from __future__ import annotations

import pytest
import torch

from sasi_zoo.models import create_model, tiny_config
from sasi_zoo.models.backbones.base import count_parameters
from sasi_zoo.models.backbones.stgcn import GraphConv


@pytest.mark.parametrize(("num_classes", "expected"), [(60, 3_098_832), (120, 3_114_252)])
def test_parameter_count_matches_official(num_classes: int, expected: int) -> None:
    assert count_parameters(create_model("stgcn", num_classes=num_classes)) == expected


def test_tiny_shapes_two_persons_and_timestamp_channel() -> None:
    model = create_model("stgcn", **tiny_config("stgcn"), num_classes=7, in_channels=4).eval()
    x = torch.randn(2, 4, 16, 25, 2)
    features = model.forward_features(x)
    assert features.shape == (2, 2, model.feature_dim, 4, 25)
    assert model.forward_head(features).shape == (2, 7)
    assert model(x).shape == (2, 7)


def test_spatial_partition_hand_checked_entries() -> None:
    a = create_model("stgcn").A  # (3, 25, 25), A[k, j, i]: node i receives from node j
    # joint 1 (idx 0): neighbours 2, 13, 17 + self -> degree 4; joint 2 (idx 1): 1, 21 + self -> 3;
    # centre joint 21 (idx 20): 2, 3, 5, 9 + self -> 5; joint 3 (idx 2): 21, 4 + self -> 3.
    assert a[0, 0, 0] == pytest.approx(1 / 4)
    assert a[0, 20, 20] == pytest.approx(1 / 5)
    assert a[1, 0, 1] == pytest.approx(1 / 3)  # idx 1 receives from the farther idx 0
    assert a[2, 1, 0] == pytest.approx(1 / 4)  # idx 0 receives from the closer idx 1
    assert a[1, 2, 20] == pytest.approx(1 / 5)
    assert a[2, 20, 2] == pytest.approx(1 / 3)
    assert a[1, 1, 0] == 0 and a[2, 0, 1] == 0
    assert torch.allclose(a.sum(dim=(0, 1)), torch.ones(25))  # normalised once, then split


def test_graph_conv_contracts_x_times_a() -> None:
    conv = GraphConv(1, 1, num_subsets=1)
    with torch.no_grad():
        conv.conv.weight.fill_(1.0)
        conv.conv.bias.zero_()
    a = torch.zeros(1, 3, 3)
    a[0, 0, 1] = 2.0  # out[1] = 2 * x[0]
    x = torch.tensor([3.0, 5.0, 7.0]).view(1, 1, 1, 3)
    assert torch.equal(conv(x, a).flatten(), torch.tensor([0.0, 6.0, 0.0]))


def test_dropout_and_edge_importance_per_block() -> None:
    model = create_model("stgcn")
    assert not any(isinstance(m, torch.nn.Dropout) for m in model.blocks[0].modules())
    assert all(isinstance(b.tcn[4], torch.nn.Dropout) and b.tcn[4].p == 0.5 for b in model.blocks[1:])
    assert all(torch.equal(b.edge_importance, torch.ones(3, 25, 25)) for b in model.blocks)
    assert "A" not in dict(model.named_parameters())
