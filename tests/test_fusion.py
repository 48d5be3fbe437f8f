"""Cross-modal fusion: the paper's equation against a hand-written computation, masking, MLP_1, and
the Table IV alternatives."""

from __future__ import annotations

import math

import pytest
import torch

from sasi_zoo.models.fusion.cross_attention import CrossAttentionFusion
from sasi_zoo.models.fusion.mlp import SubActionMLP, masked_mean
from sasi_zoo.models.fusion.simple import FUSIONS, build_fusion


def layer_norm(v: list[float], eps: float = 1e-5) -> list[float]:
    mu = sum(v) / len(v)
    var = sum((a - mu) ** 2 for a in v) / len(v)
    return [(a - mu) / math.sqrt(var + eps) for a in v]


def test_mlp1_is_linear_bn_relu_dropout_twice_on_real_slots_only():
    torch.manual_seed(0)
    mlp = SubActionMLP(3, 2, hidden_dim=4, dropout=0.0).eval()
    t = torch.randn(1, 3, 3)
    mask = torch.tensor([[True, True, False]])
    out = mlp(t, mask)
    lin1, bn1, _, _, lin2, bn2, _, _ = mlp.net
    eps = bn1.eps
    for j in range(2):  # eval BN with fresh running stats (mean 0, var 1): x / sqrt(1 + eps)
        h = torch.relu((t[0, j] @ lin1.weight.T + lin1.bias) / math.sqrt(1 + eps))
        expect = torch.relu((h @ lin2.weight.T + lin2.bias) / math.sqrt(1 + eps))
        torch.testing.assert_close(out[0, j], expect)
    assert out[0, 2].abs().sum() == 0
    mlp.train()
    padded_changed = t.clone()
    padded_changed[0, 2] = 100.0
    torch.testing.assert_close(mlp(t, mask), mlp(padded_changed, mask))  # padding not in BN statistics


def test_cross_attention_matches_the_equation_by_hand():
    torch.manual_seed(0)
    fusion = CrossAttentionFusion(x_dim=2, text_dim=2).eval()
    fusion.mlp1 = torch.nn.Identity()
    fusion.mlp1.forward = lambda t, m: t  # isolate the attention equation (MLP_1 is tested above)
    with torch.no_grad():
        fusion.w_q.weight.copy_(torch.tensor([[1.0, 0.0], [0.0, 2.0]]))
        fusion.w_k.weight.copy_(torch.tensor([[1.0, 1.0], [0.0, 1.0]]))
        fusion.w_v.weight.copy_(torch.tensor([[2.0, 0.0], [1.0, -1.0]]))
    x = torch.tensor([[[1.0, 0.0], [0.5, -1.0]]])  # (N=1, T'=2, D=2)
    t = torch.tensor([[[1.0, 2.0], [0.0, 1.0], [3.0, 3.0]]])  # (N=1, L=3, D=2), slot 2 padding
    mask = torch.tensor([[True, True, False]])
    fused, attn = fusion(x, t, mask)

    wq, wk, wv = [[1, 0], [0, 2]], [[1, 1], [0, 1]], [[2, 0], [1, -1]]

    def apply(w, v):  # nn.Linear: y_i = sum_j W_ij v_j
        return [sum(w[i][j] * v[j] for j in range(2)) for i in range(2)]

    keys = [apply(wk, t[0, l].tolist()) for l in range(2)]
    values = [apply(wv, t[0, l].tolist()) for l in range(2)]
    for i in range(2):
        q = apply(wq, x[0, i].tolist())
        s = [sum(a * b for a, b in zip(q, k)) / math.sqrt(2) for k in keys]
        e = [math.exp(v - max(s)) for v in s]
        a = [v / sum(e) for v in e]
        out = [x[0, i, d].item() + sum(a[l] * values[l][d] for l in range(2)) for d in range(2)]
        assert attn[0, 0, i, :2].tolist() == pytest.approx(a, abs=1e-6)
        assert fused[0, i].tolist() == pytest.approx(layer_norm(out), abs=1e-4)
    assert attn[0, 0, :, 2].abs().sum() == 0  # padded slot: exactly zero attention


def test_padded_slots_get_zero_attention_and_do_not_change_the_output():
    torch.manual_seed(0)
    fusion = CrossAttentionFusion(x_dim=8, text_dim=6, num_heads=2).eval()
    x = torch.randn(3, 5, 8)
    t = torch.randn(3, 4, 6)
    mask = torch.tensor([[True, True, True, True], [True, False, False, False], [True, True, False, False]])
    fused, attn = fusion(x, t, mask)
    assert attn.shape == (3, 2, 5, 4)
    torch.testing.assert_close(attn.sum(-1), torch.ones(3, 2, 5))
    assert attn.masked_select(~mask[:, None, None, :].expand_as(attn)).abs().sum() == 0
    t2 = t.clone()
    t2[~mask] = torch.randn(int((~mask).sum()), 6)
    torch.testing.assert_close(fusion(x, t2, mask)[0], fused)


def test_without_residual_the_input_only_enters_through_the_queries():
    torch.manual_seed(0)
    res = CrossAttentionFusion(4, 4, residual=True).eval()
    nores = CrossAttentionFusion(4, 4, residual=False).eval()
    nores.load_state_dict(res.state_dict())
    x, t, mask = torch.randn(2, 3, 4), torch.randn(2, 1, 4), torch.ones(2, 1, dtype=torch.bool)
    # one key: softmax is 1, so without residual every time step gets the same output
    out = nores(x, t, mask)[0]
    torch.testing.assert_close(out[:, 0], out[:, 2])
    v = res.w_v(res.mlp1(t, mask))
    torch.testing.assert_close(res(x, t, mask)[0], torch.nn.functional.layer_norm(x + v, (4,)))


@pytest.mark.parametrize("name", ["add", "mul", "mul_res", "concat"])
def test_elementwise_fusions_follow_their_formula(name):
    torch.manual_seed(0)
    fusion = build_fusion(name, 4, 6).eval()
    x, t = torch.randn(2, 3, 4), torch.randn(2, 2, 6)
    mask = torch.tensor([[True, True], [True, False]])
    fused, attn = fusion(x, t, mask)
    assert attn is None
    text = fusion.mlp1(t, mask)
    tbar = torch.stack([text[0].mean(0), text[1, 0]])[:, None, :].expand_as(x)  # real slots only
    expect = {
        "add": lambda: x + tbar,
        "mul": lambda: x * tbar,
        "mul_res": lambda: x + x * tbar,
        "concat": lambda: torch.cat([x, tbar], -1) @ fusion.proj.weight.T + fusion.proj.bias,
    }[name]()
    torch.testing.assert_close(fused, torch.nn.functional.layer_norm(expect, (4,)))


def test_every_table_iv_fusion_builds_and_backpropagates():
    for name in FUSIONS:
        fusion = build_fusion(name, 8, 6, num_heads=2, dropout=0.0)
        x = torch.randn(2, 3, 8, requires_grad=True)
        fused, _ = fusion(x, torch.randn(2, 2, 6), torch.ones(2, 2, dtype=torch.bool))
        fused.sum().backward()
        assert x.grad is not None
    with pytest.raises(ValueError, match="unknown fusion"):
        build_fusion("sum", 8, 6)


def test_masked_mean_uses_real_slots():
    t = torch.tensor([[[1.0], [3.0], [100.0]]])
    assert masked_mean(t, torch.tensor([[True, True, False]])).item() == 2.0
