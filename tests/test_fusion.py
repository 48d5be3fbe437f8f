"""Cross-modal fusion: the paper's equation against a hand-written computation, masking, MLP_1, and
the Table IV alternatives."""

from __future__ import annotations

import math

import pytest
import torch

from sasi_zoo.models.fusion.cross_attention import CrossAttentionFusion
from sasi_zoo.models.fusion.mlp import SubActionMLP, TokenMLP, masked_mean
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


@pytest.mark.parametrize("training", [False, True])
def test_every_fusion_runs_under_bf16_autocast_close_to_fp32(training):
    """Mixed precision (``--trainer.precision bf16-mixed``, bench ``--precision bf16``): the sub-action MLP
    once wrote bf16 features into a float32 buffer and failed."""
    torch.manual_seed(0)
    x, t = torch.randn(2, 3, 8), torch.randn(2, 2, 6)
    mask = torch.tensor([[True, True], [True, False]])
    for name in FUSIONS:
        fusion = build_fusion(name, 8, 6, num_heads=2, dropout=0.0).train(training)
        expect, _ = fusion(x, t, mask)
        with torch.autocast("cpu", dtype=torch.bfloat16):
            fused, _ = fusion(x, t, mask)
        assert fused.shape == expect.shape, name
        torch.testing.assert_close(fused.float(), expect, atol=0.1, rtol=0.05, msg=name)


def test_masked_mean_uses_real_slots():
    t = torch.tensor([[[1.0], [3.0], [100.0]]])
    assert masked_mean(t, torch.tensor([[True, True, False]])).item() == 2.0


# --- token-level key/value side (SASI text_features="tokens") ---------------------------------------------


def _token_inputs(n: int = 2, l: int = 3, s: int = 5, d_text: int = 6, t: int = 4, d: int = 8):
    g = torch.Generator().manual_seed(0)
    x = torch.randn(n, t, d, generator=g)
    t_tok = torch.randn(n, l, s, d_text, generator=g)
    lengths = torch.tensor([[3, 5, 2], [4, 1, 5]])
    token_mask = torch.arange(s) < lengths[..., None]
    sub_mask = torch.tensor([[True, True, False], [True, True, True]])
    return x, t_tok, sub_mask, token_mask


def test_token_mlp_stretches_the_context_axis_to_the_sequence_length_by_hand():
    torch.manual_seed(0)
    mlp = TokenMLP(6, 8, context_length=77, seq_len=4, hidden_dim=8, dropout=0.0).eval()
    _, t_tok, sub_mask, token_mask = _token_inputs()
    out = mlp(t_tok, sub_mask, token_mask)
    assert out.shape == (2, 3, 4, 8)
    w, b = mlp.stretch.weight, mlp.stretch.bias  # (77 -> 4)
    n, l = 1, 0
    feats = mlp.features(t_tok[n, l][None], token_mask[n, l][None])[0]  # (S, 8), zero on padding
    expect = torch.stack([sum(w[t, s] * feats[s] for s in range(5)) + b[t] for t in range(4)])
    torch.testing.assert_close(out[n, l], expect)
    assert out[0, 2].abs().sum() == 0  # a "none" slot


@pytest.mark.parametrize("name", FUSIONS)
def test_token_fusion_shapes_and_padding_tokens_cannot_change_the_output(name):
    torch.manual_seed(0)
    fusion = build_fusion(name, 8, 6, text_features="tokens", seq_len=4, dropout=0.0)
    x, t_tok, sub_mask, token_mask = _token_inputs()
    noisy = t_tok.clone()
    noisy[~token_mask] = 1e3 * torch.randn(int((~token_mask).sum()), 6)  # garbage in every padding token
    noisy[0, 2] = -50.0  # and in the "none" slot
    longer = torch.cat([t_tok, torch.randn(2, 3, 7, 6)], dim=2)  # more padding positions (S = 12)
    longer_mask = torch.cat([token_mask, torch.zeros(2, 3, 7, dtype=torch.bool)], dim=2)
    for mode in ("train", "eval"):  # train: batch-norm statistics over the real tokens only
        getattr(fusion, mode)()
        out, attn = fusion(x, t_tok, sub_mask, token_mask)
        assert out.shape == (2, 4, 8)
        torch.testing.assert_close(fusion(x, noisy, sub_mask, token_mask)[0], out)
        torch.testing.assert_close(fusion(x, longer, sub_mask, longer_mask)[0], out)
    if name.startswith("xattn"):
        assert attn.shape == (2, 1, 4, 3) and attn[0, :, :, 2].abs().sum() == 0
        torch.testing.assert_close(attn.sum(-1), torch.ones(2, 1, 4))


def test_token_cross_attention_matches_the_equation_by_hand():
    """Each time step t attends over the slots with its own stretched key K_{l,t} and value V_{l,t}."""
    torch.manual_seed(0)
    fusion = build_fusion("xattn_res", 8, 6, text_features="tokens", seq_len=4, dropout=0.0).eval()
    x, t_tok, sub_mask, token_mask = _token_inputs()
    out, attn = fusion(x, t_tok, sub_mask, token_mask)
    text = fusion.mlp1(t_tok, sub_mask, token_mask)  # (N, L, T', D)
    for n in range(2):
        for t in range(4):
            q = x[n, t] @ fusion.w_q.weight.T
            slots = [l for l in range(3) if sub_mask[n, l]]
            scores = torch.stack([q @ (text[n, l, t] @ fusion.w_k.weight.T) for l in slots]) / math.sqrt(8)
            a = scores.softmax(0)
            mixed = sum(a[i] * (text[n, l, t] @ fusion.w_v.weight.T) for i, l in enumerate(slots))
            expect = torch.tensor(layer_norm((x[n, t] + mixed).tolist()))
            torch.testing.assert_close(
                out[n, t], expect * fusion.norm.weight + fusion.norm.bias, atol=1e-5, rtol=0
            )
            torch.testing.assert_close(attn[n, 0, t, slots], a)


@pytest.mark.parametrize("name", ["xattn_res", "add"])
def test_token_fusion_gradients_reach_real_tokens_and_the_stretch_only(name):
    torch.manual_seed(0)
    fusion = build_fusion(name, 8, 6, text_features="tokens", seq_len=4, num_heads=1, dropout=0.0)
    x, t_tok, sub_mask, token_mask = _token_inputs()
    t_tok.requires_grad_(True)
    out, _ = fusion(x, t_tok, sub_mask, token_mask)
    (out * torch.randn_like(out)).sum().backward()
    real = token_mask & sub_mask[..., None]
    assert t_tok.grad[real].abs().sum(-1).gt(0).all()
    assert t_tok.grad[~real].abs().sum() == 0
    assert fusion.mlp1.stretch.weight.grad[:, :5].abs().sum() > 0
    assert fusion.mlp1.stretch.weight.grad[:, 5:].abs().sum() == 0  # context positions no text reaches


def test_token_fusion_refuses_a_wrong_sequence_length_or_context():
    fusion = build_fusion("xattn_res", 8, 6, text_features="tokens", seq_len=4, context_length=5)
    x, t_tok, sub_mask, token_mask = _token_inputs()
    with pytest.raises(ValueError, match="built for T'=4 backbone time steps but X"):
        fusion(x[:, :3], t_tok, sub_mask, token_mask)
    long = torch.cat([t_tok, t_tok], dim=2)
    with pytest.raises(ValueError, match="more than the context length 5"):
        fusion(x, long, sub_mask, torch.cat([token_mask, token_mask], dim=2))
    with pytest.raises(ValueError, match="text_features must be one of"):
        build_fusion("add", 8, 6, text_features="words")
    with pytest.raises(ValueError, match="need seq_len"):
        build_fusion("add", 8, 6, text_features="tokens")
