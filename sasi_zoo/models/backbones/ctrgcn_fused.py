"""CTR-GCN's eval-mode block as a few large kernels: the same function as the module path, fewer ops.

Built from the block's own parameters at every call (no cached copy can go stale), exact in real
arithmetic and equal to the module path to float rounding (``tests/test_ctrgcn.py``); used only when the
block is not training (training-mode BN normalises with batch statistics, which cannot be folded) and
autograd is off (the path works in place).

* Eval BN is an affine map per channel: it is folded into the conv before it (weights and bias).
* Every 1x1 conv that reads the block input (``conv3`` of the three subsets, the GCN's ``down``, the
  block's strided residual) is one matrix product; a temporally strided 1x1 conv is the unstrided one
  sampled every ``stride`` frames.
* ``conv1`` / ``conv2`` are linear and pooled over time right after, so they are applied to the
  time-pooled input: ``mean_t(W x_t + b) = W mean_t(x_t) + b`` (T times fewer multiply-adds).
* The three subset contractions ``sum_k sum_v Q_k[c, u, v] x3_k[c, t, v]`` are one batched product over
  ``(k, v)``, with the GCN's BN scale folded into ``Q``.
* The MS-TCN's four entry 1x1 convs (and their BN) are one matrix product; its max-pool (3 frames,
  padding 1) is two elementwise maxima of shifted views (the library kernel also computes indices).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import torch
import torch.nn.functional as F
from torch import Tensor, nn

if TYPE_CHECKING:  # pragma: no cover
    from sasi_zoo.models.backbones.ctrgcn import MultiScaleTCN, TCNGCNBlock


def bn_affine(bn: nn.BatchNorm2d) -> tuple[Tensor, Tensor]:
    """Eval BN as ``y = x * scale + shift`` per channel."""
    scale = bn.weight * torch.rsqrt(bn.running_var + bn.eps)
    return scale, bn.bias - bn.running_mean * scale


def fold(conv: nn.Conv2d, bn: nn.BatchNorm2d | None) -> tuple[Tensor, Tensor]:
    """``bn(conv(x))`` as one conv: ``(weight, bias)``; a 1x1 conv's weight is returned ``(O, C)``."""
    w = conv.weight.flatten(1) if conv.kernel_size == (1, 1) else conv.weight
    b = conv.bias if conv.bias is not None else w.new_zeros(w.shape[0])
    if bn is None:
        return w, b
    scale, shift = bn_affine(bn)
    return w * scale.view(-1, *([1] * (w.dim() - 1))), b * scale + shift


def pointwise(w: Tensor, x: Tensor) -> Tensor:
    """A bias-free 1x1 conv (weight ``(O, C)``) on ``(N, C, T, V)`` as one matrix product (the biases
    are added later, fused into other elementwise passes)."""
    n, c, t, v = x.shape
    return torch.matmul(w, x.reshape(n, c, t * v)).view(n, -1, t, v)


def max_pool_t3(x: Tensor, stride: int) -> Tensor:
    """``MaxPool2d((3, 1), stride=(stride, 1), padding=(1, 0))`` (padding never wins: -inf)."""
    pad = F.pad(x, (0, 0, 1, 1), value=float("-inf"))
    t_out = (x.shape[2] - 1) // stride + 1
    end = 1 + stride * (t_out - 1)
    out = torch.maximum(pad[:, :, 0:end:stride], pad[:, :, 1 : end + 1 : stride])
    return torch.maximum(out, pad[:, :, 2 : end + 2 : stride])


def fused_tcn(tcn: MultiScaleTCN, z: Tensor, stride: int) -> Tensor:
    """MS-TCN of ``z``: one product for the four entry 1x1 convs, then each branch's rest."""
    heads = [fold(branch[0], branch[1]) for branch in tcn.branches]
    y = pointwise(torch.cat([h[0] for h in heads]), z)
    width = y.shape[1] // len(heads)
    parts = [y.narrow(1, i * width, width) for i in range(len(heads))]  # (not chunk: modified in place)
    outs = []
    for branch, part, (_, b) in zip(tcn.branches[:-2], parts, heads):  # relu, dilated temporal conv + BN
        conv = branch[3]
        wt, bt = fold(conv, branch[4])
        part = part.add_(b.view(-1, 1, 1)).relu_()
        outs.append(F.conv2d(part, wt, bt, conv.stride, conv.padding, conv.dilation))
    scale, shift = bn_affine(tcn.branches[-2][4])  # relu, max-pool, BN
    pooled = max_pool_t3(parts[-2].add_(heads[-2][1].view(-1, 1, 1)).relu_(), stride)
    outs.append(torch.addcmul(shift.view(-1, 1, 1), pooled, scale.view(-1, 1, 1)))
    outs.append(parts[-1][:, :, ::stride] + heads[-1][1].view(-1, 1, 1))  # the strided 1x1 branch
    return torch.cat([o.to(outs[0].dtype) for o in outs], dim=1)


def fused_block(block: TCNGCNBlock, x: Tensor) -> Tensor:
    """``relu(tcn(gcn(x)) + residual(x))`` of one CTR-GCN block in eval mode."""
    gcn, stride = block.gcn, block.stride
    n, _, t, v = x.shape
    convs = gcn.convs
    k, c_out = len(convs), convs[0].conv3.out_channels
    # topology Q_k (N, K, C_out, V, V) from the time-pooled input, GCN BN scale folded in
    rel = torch.cat([torch.cat([c.conv1.weight, c.conv2.weight]) for c in convs]).flatten(1)
    rel_b = torch.cat([torch.cat([c.conv1.bias, c.conv2.bias]) for c in convs])
    pooled = torch.baddbmm(rel_b[None, :, None], rel.expand(n, -1, -1), x.mean(dim=2))
    x1, x2 = pooled.view(n, k, 2, -1, v).unbind(2)
    relation = torch.tanh(x1.unsqueeze(-1) - x2.unsqueeze(-2))  # (N, K, R, V, V)
    w4 = torch.stack([c.conv4.weight.flatten(1) for c in convs])  # (K, C_out, R)
    b4 = torch.stack([c.conv4.bias for c in convs])
    topology = torch.einsum("kor,nkruv->nkouv", w4, relation) + b4[None, :, :, None, None]
    topology = topology * gcn.alpha + gcn.PA[None, :, None]
    scale, shift = bn_affine(gcn.bn)
    topology = topology * scale.view(1, 1, -1, 1, 1)
    # every 1x1 conv on x in one bias-free product: conv3 of the K subsets, down, the residual projection
    ws = [c.conv3.weight.flatten(1) for c in convs]
    b3 = torch.stack([c.conv3.bias for c in convs])  # (K, C_out): reaches out[c, u] as b3 * sum_v Q[c, u, v]
    bias = shift[:, None] + torch.einsum("kc,nkcu->ncu", b3, topology.sum(-1))  # (N, C_out, U)
    down = res = None
    if isinstance(gcn.down, nn.Sequential):
        w, b = fold(gcn.down[0], gcn.down[1])
        ws.append(w)
        bias = bias + b[:, None]
    if isinstance(block.residual, nn.Sequential):
        w, res_b = fold(block.residual[0], block.residual[1])
        ws.append(w)
    y = pointwise(torch.cat(ws), x)
    x3 = y[:, : k * c_out].reshape(n, k, c_out, t, v)
    rest = list(y[:, k * c_out :].split(c_out, dim=1))
    down = rest.pop(0) if isinstance(gcn.down, nn.Sequential) else x
    if isinstance(block.residual, nn.Sequential):
        res = rest.pop(0)[:, :, ::stride] + res_b.view(-1, 1, 1)
    elif block.residual is not None:
        res = x
    topology = topology.to(x3.dtype)  # under autocast the products run in bf16
    g = x3.new_empty(0)
    for i in range(k):  # out[n, c, t, u] += sum_v x3_k[n, c, t, v] Q_k[n, c, u, v]
        q = topology[:, i].reshape(n * c_out, v, v).transpose(1, 2)
        xi = x3[:, i].reshape(n * c_out, t, v)
        g = torch.bmm(xi, q) if i == 0 else g.baddbmm_(xi, q)
    g = g.view(n, c_out, t, v).add_(down).add_(bias[:, :, None]).relu_()
    z = fused_tcn(block.tcn, g, stride)
    return z.relu_() if res is None else z.add_(res).relu_()
