"""Shift-GCN: parameter count, the spatial shift, the pure-PyTorch temporal shift and its gradient rule."""

from __future__ import annotations

import pytest
import torch

from sasi_zoo.models import create_model, tiny_config
from sasi_zoo.models.backbones.base import count_parameters
from sasi_zoo.models.backbones.shiftgcn import TemporalShift, shift_index, temporal_shift

DEAD_XPOS = 2 * (4 * 64 + 3 * 128 + 3 * 256)  # the CUDA op's never-learning joint-axis offsets


@pytest.mark.parametrize(("num_classes", "official"), [(60, 692_957), (120, 708_377)])
def test_parameter_count_is_official_minus_dead_offsets(num_classes: int, official: int) -> None:
    model = create_model("shiftgcn", num_classes=num_classes)
    assert count_parameters(model) == official - DEAD_XPOS
    assert abs(count_parameters(model) / official - 1) < 0.005
    assert count_parameters(model, trainable_only=False) == official - DEAD_XPOS  # index tables: buffers


def test_tiny_shapes_two_persons_timestamp_and_odd_length() -> None:
    model = create_model("shiftgcn", **tiny_config("shiftgcn"), in_channels=4, num_persons=2).eval()
    x = torch.randn(2, 4, 17, 25, 2)
    assert model.forward_features(x).shape == (2, 2, model.feature_dim, 5, 25)
    assert model(x).shape == (2, 60)


def test_spatial_shift_hand_example() -> None:
    # X[v, c] flattened v-major; V=3 joints, C=2 channels: a_v = channel 0, b_v = channel 1
    names = ["a0", "b0", "a1", "b1", "a2", "b2"]
    shifted_in = [names[i] for i in shift_index(3, 2, +1).tolist()]
    assert shifted_in == ["a0", "b1", "a1", "b2", "a2", "b0"]  # X'[v, c] = X[(v + c) mod V, c]
    shifted_out = [names[i] for i in shift_index(3, 2, -1).tolist()]
    assert shifted_out == ["a0", "b2", "a1", "b0", "a2", "b1"]  # Y'[v, c] = Y[(v - c) mod V, c]


@pytest.mark.parametrize(
    ("shift", "stride", "length", "expected"),
    [
        (0.5, 1, 4, [1.5, 2.5, 3.5, 2.0]),
        (-1.25, 1, 4, [0.0, 0.75, 1.75, 2.75]),
        (0.5, 2, 4, [1.5, 3.5]),  # the +0.5 of a strided shift, starting at 0
        (0.5, 2, 5, [1.5, 3.5, 2.5]),
        (2.0, 1, 4, [3.0, 4.0, 0.0, 0.0]),
    ],
)
def test_temporal_shift_hand_examples(shift: float, stride: int, length: int, expected: list[float]) -> None:
    x = torch.arange(1.0, length + 1).view(1, 1, length, 1)
    out = temporal_shift(x, torch.tensor([shift]), stride)
    assert torch.allclose(out.flatten(), torch.tensor(expected))


def test_temporal_shift_input_gradient_is_the_adjoint() -> None:
    x = torch.randn(2, 3, 7, 2, dtype=torch.float64, requires_grad=True)
    s = torch.tensor([0.3, -1.6, 2.2], dtype=torch.float64)
    assert torch.autograd.gradcheck(lambda t: temporal_shift(t, s, 2), (x,))


def test_shift_position_gradient_is_constrained() -> None:
    shift = TemporalShift(4, stride=2)
    with torch.no_grad():
        shift.ypos.copy_(torch.tensor([0.2, -0.7, 0.4, 20.0]))
    x = torch.arange(8.0).view(1, 1, 8, 1).repeat(1, 4, 1, 1)
    (shift(x) * torch.tensor([1.0, -1.0, 3.0, 1.0]).view(1, 4, 1, 1)).sum().backward()
    # true gradients: +, -, + (the ramp's slope times the weight) and exactly 0 for channel 3, which
    # reads only the zero padding -> 0.01 sign(g), or 1e-4 where g == 0
    assert torch.allclose(shift.ypos.grad, torch.tensor([0.01, -0.01, 0.01, 1e-4]))


def test_weight_decay_groups_follow_upstream() -> None:
    model = create_model("shiftgcn", **tiny_config("shiftgcn"))
    groups = {g["weight_decay"]: g["params"] for g in model.weight_decay_groups(1e-4)}
    assert set(groups) == {1e-3, 0.0, 1e-4}
    assert len(groups[1e-3]) == len(groups[0.0]) == len(model.blocks)
    assert sum(len(p) for p in groups.values()) == len(list(model.parameters()))
