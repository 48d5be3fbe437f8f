"""SkateFormer: official parameter counts, shapes, partitions and relative bias against hand-built goldens."""

from __future__ import annotations

import itertools

import pytest
import torch

from sasi_zoo.models import create_model, tiny_config
from sasi_zoo.models.backbones.base import count_parameters
from sasi_zoo.models.backbones.skateformer import (
    PARTITION_TYPES,
    PartitionAttention,
    partition,
    reverse_partition,
)


@pytest.mark.parametrize(("num_classes", "expected"), [(60, 3_503_187), (120, 3_514_767)])
def test_parameter_count_matches_official(num_classes: int, expected: int) -> None:
    assert count_parameters(create_model("skateformer", num_classes=num_classes)) == expected


def test_official_two_person_count() -> None:
    assert count_parameters(create_model("skateformer", num_persons=2)) == 3_616_083


def _tiny(**kw: object) -> torch.nn.Module:
    return create_model("skateformer", **{**tiny_config("skateformer"), **kw})


@pytest.mark.parametrize(("channels", "persons"), [(3, 1), (4, 1), (3, 2)])
def test_shapes(channels: int, persons: int) -> None:
    torch.manual_seed(0)
    model = _tiny(in_channels=channels, num_persons=persons, num_classes=5)
    x = torch.randn(2, channels, 16, 25, persons)
    feats = model.forward_features(x)
    assert feats.shape == (2, persons, model.feature_dim, 8, 24)
    logits = model(x)
    assert logits.shape == (2, 5)
    logits.sum().backward()


def test_frames_resampled_to_the_partition_multiple() -> None:
    model = create_model("skateformer")
    assert model.frame_multiple == 64
    assert (
        model.target_frames(500) == 512 and model.target_frames(64) == 64 and model.target_frames(65) == 128
    )
    assert create_model("skateformer", num_frames=64).target_frames(500) == 64
    with pytest.raises(ValueError, match="multiple of 64"):
        create_model("skateformer", num_frames=100)
    tiny = _tiny()  # two stages, temporal windows of 2: multiples of 4
    assert tiny.forward_features(torch.randn(1, 3, 13, 25, 1)).shape[3] == 8  # 13 -> 16 -> 8


def test_joint_order_drops_spine_shoulder_and_folds_persons() -> None:
    model = _tiny(num_persons=2)
    x = torch.zeros(1, 1, 1, 25, 2)
    x[0, 0, 0, :, 0] = torch.arange(25) + 1.0  # 1-based joint ids, person 0
    x[0, 0, 0, :, 1] = torch.arange(25) + 101.0  # person 1
    points = model.to_points(x)[0, 0, 0].tolist()
    parts = [7, 8, 22, 23, 11, 12, 24, 25, 13, 14, 15, 16, 17, 18, 19, 20, 5, 9, 6, 10, 2, 3, 1, 4]
    assert points == [float(j) for j in parts] + [100.0 + j for j in parts]


@pytest.mark.parametrize(("t_strided", "p_strided"), PARTITION_TYPES)
def test_partition_windows_by_hand(t_strided: bool, p_strided: bool) -> None:
    t, p, st, sp = 8, 6, 2, 3
    x = torch.zeros(1, 1, t, p)
    for ti, pi in itertools.product(range(t), range(p)):
        x[0, 0, ti, pi] = 100 * ti + pi
    windows = partition(x, (st, sp), t_strided, p_strided)[..., 0]
    assert windows.shape == (t // st * (p // sp), st * sp)
    # the window sets written out from the definitions: consecutive (a*size + i) or strided (i*(n/size) + a)
    t_sets = [[i * (t // st) + a for i in range(st)] if t_strided else [a * st + i for i in range(st)]
              for a in range(t // st)]  # fmt: skip
    p_sets = [[i * (p // sp) + a for i in range(sp)] if p_strided else [a * sp + i for i in range(sp)]
              for a in range(p // sp)]  # fmt: skip
    expected = [[100 * ti + pi for ti in ts for pi in ps] for ts in t_sets for ps in p_sets]  # time-major
    assert windows.tolist() == [[float(e) for e in w] for w in expected]
    back = reverse_partition(
        partition(x, (st, sp), t_strided, p_strided), (1, 1, t, p), (st, sp), t_strided, p_strided
    )
    assert torch.equal(back, x)


def test_reverse_partition_is_the_inverse_with_channels() -> None:
    x = torch.randn(2, 5, 16, 24)
    for size, (ts, ps) in zip([(8, 8), (8, 12), (8, 8), (8, 12)], PARTITION_TYPES):
        assert torch.equal(reverse_partition(partition(x, size, ts, ps), x.shape, size, ts, ps), x)


@pytest.mark.parametrize("distant", [False, True])
def test_attention_against_loops(distant: bool) -> None:
    torch.manual_seed(0)
    st, sp, heads, dim = 3, 2, 2, 4
    attn = PartitionAttention(heads * dim, heads, (st, sp), distant_joints=distant, attn_drop=0.0)
    tokens = torch.randn(1, st * sp, 3 * heads * dim)
    out = attn(tokens)[0]
    table = attn.bias_table
    for h in range(heads):
        q = tokens[0, :, h * dim : (h + 1) * dim] * heads**-0.5  # q scaled by heads^-0.5, as upstream
        k = tokens[0, :, heads * dim + h * dim : heads * dim + (h + 1) * dim]
        v = tokens[0, :, 2 * heads * dim + h * dim : 2 * heads * dim + (h + 1) * dim]
        logits = q @ k.T
        for a, b in itertools.product(range(st * sp), repeat=2):
            (i1, j1), (i2, j2) = divmod(a, sp), divmod(b, sp)
            if distant:  # temporal offset of the two tokens and their two points
                logits[a, b] += table[i1 - i2 + st - 1, j1, j2, h]
            else:  # the official tiled expansion: token index modulo the window's frame count
                logits[a, b] += table[a % st - b % st + st - 1, h]
        expected = logits.softmax(-1) @ v
        assert torch.allclose(out[:, h * dim : (h + 1) * dim], expected, atol=1e-6)
