"""CTR-GCN: exact official parameter counts, the A.x topology convention, initialisation, shapes."""

from __future__ import annotations

import pytest
import torch

from sasi_zoo import create_model
from sasi_zoo.models import tiny_config
from sasi_zoo.models.backbones._stages import GCNTCNBlock
from sasi_zoo.models.backbones.base import count_parameters
from sasi_zoo.models.backbones.ctrgcn import CTRGC, UnitGCN
from sasi_zoo.models.backbones.ctrgcn_fused import max_pool_t3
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


def _randomise_eval_state(model: torch.nn.Module) -> None:
    """Non-trivial BN statistics and affine terms, and alpha != 0, so that every fold is exercised."""
    g = torch.Generator().manual_seed(1)
    for m in model.modules():
        if isinstance(m, torch.nn.BatchNorm2d | torch.nn.BatchNorm1d):
            m.running_mean.copy_(torch.rand(m.num_features, generator=g) - 0.5)
            m.running_var.copy_(torch.rand(m.num_features, generator=g) + 0.5)
            m.weight.data.copy_(torch.rand(m.num_features, generator=g) + 0.5)
            m.bias.data.copy_(torch.rand(m.num_features, generator=g) - 0.5)
        if isinstance(m, UnitGCN):
            m.alpha.data.fill_(0.7)


def test_eval_fused_block_equals_the_module_path() -> None:
    # stage_blocks [2, 1, 1]: the input block (no residual, rel 8), an identity residual, two strided blocks
    model = create_model("ctrgcn", in_channels=4, base_channels=8, stage_blocks=[2, 1, 1]).eval()
    _randomise_eval_state(model)
    x = torch.randn(2, 4, 13, 25)  # odd T: the strided max-pool and 1x1 branches sample frames 0, 2, ...
    with torch.no_grad():
        for block in model.blocks:
            expected = GCNTCNBlock.forward(block, x)  # the plain module path
            got = model.blocks[0].__class__.forward(block, x)  # eval: fused_block
            torch.testing.assert_close(got, expected, rtol=1e-5, atol=1e-5 * float(expected.abs().max()))
            x = expected


@pytest.mark.parametrize(("t", "stride"), [(7, 1), (8, 1), (7, 2), (8, 2)])
def test_max_pool_of_three_frames_matches_torch(t: int, stride: int) -> None:
    x = torch.randn(2, 3, t, 5)
    pool = torch.nn.MaxPool2d((3, 1), stride=(stride, 1), padding=(1, 0))
    torch.testing.assert_close(max_pool_t3(x, stride), pool(x), rtol=0, atol=0)


def test_eval_logits_match_training_mode_module_path_of_full_model() -> None:
    model = create_model("ctrgcn", base_channels=8, stage_blocks=[1, 1, 1]).eval()
    _randomise_eval_state(model)
    x = torch.randn(1, 3, 20, 25, 1)
    with torch.no_grad():
        fused = model(x)
        for block in model.blocks:  # blocks take the module path, BN stays in eval
            block.training = True
        plain = model(x)
    torch.testing.assert_close(fused, plain, rtol=1e-5, atol=1e-5 * float(plain.abs().max()))


def test_eval_with_autograd_takes_the_module_path_and_has_gradients() -> None:
    model = create_model("ctrgcn", **tiny_config("ctrgcn")).eval()
    x = torch.randn(1, 3, 16, 25, 1, requires_grad=True)
    model(x).sum().backward()  # the fused path works in place: it must not run under autograd
    assert x.grad is not None and float(x.grad.abs().sum()) > 0
