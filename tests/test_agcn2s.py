"""2s-AGCN: parameter count, shapes and the adaptive graph A + B + C."""

from __future__ import annotations

import pytest
import torch

from sasi_zoo.models import create_model, tiny_config
from sasi_zoo.models.backbones.agcn2s import AdaptiveGCN
from sasi_zoo.models.backbones.base import count_parameters


@pytest.mark.parametrize(
    ("num_classes", "num_persons", "expected"),
    [(60, 1, 3_469_360), (120, 1, 3_484_780), (60, 2, 3_469_510)],
)
def test_parameter_count_matches_official(num_classes: int, num_persons: int, expected: int) -> None:
    model = create_model("agcn2s", num_classes=num_classes, num_persons=num_persons)
    assert count_parameters(model) == expected


def test_tiny_shapes_two_persons_and_timestamp_channel() -> None:
    model = create_model("agcn2s", **tiny_config("agcn2s"), in_channels=4, num_persons=2).eval()
    x = torch.randn(2, 4, 16, 25, 2)
    assert model.forward_features(x).shape == (2, 2, model.feature_dim, 4, 25)
    assert model(x).shape == (2, 60)
    with pytest.raises(ValueError, match="num_persons=1"):
        model(torch.randn(2, 4, 16, 25, 1))


def test_adaptive_graph_shapes_and_init() -> None:
    gcn = create_model("agcn2s").blocks[4].gcn  # 64 -> 128
    assert gcn.A.shape == gcn.PA.shape == (3, 25, 25)
    assert torch.all(gcn.PA == 1e-6)
    assert "A" not in dict(gcn.named_parameters())
    assert torch.all(gcn.bn.weight == 1e-6)
    assert gcn.inter_channels == 32 and gcn.conv_a[0].out_channels == 32


def test_attention_is_column_softmax_of_embedded_similarity() -> None:
    torch.manual_seed(0)
    gcn = AdaptiveGCN(2, 4, torch.zeros(1, 3, 3))  # inter channels 1
    x = torch.randn(1, 2, 5, 3)
    c = gcn.attention(x, 0)[0]
    theta = gcn.conv_a[0](x)[0, 0]  # (T, V)
    phi = gcn.conv_b[0](x)[0, 0]
    s = torch.tensor([[float((theta[:, i] * phi[:, j]).sum()) / 5 for j in range(3)] for i in range(3)])
    expected = torch.exp(s) / torch.exp(s).sum(dim=0, keepdim=True)  # softmax over the source i
    assert torch.allclose(c, expected, atol=1e-6)
    assert torch.allclose(c.sum(dim=0), torch.ones(3))
