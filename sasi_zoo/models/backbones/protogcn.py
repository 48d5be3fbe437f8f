"""ProtoGCN: prototype reconstruction on top of a DG-STGCN-style backbone with motion-topology enhancement.

Paper: H. Liu, Y. Liu, M. Ren, H. Wang, Y. Wang, Z. Sun, "Revealing Key Details to See Differences: A Novel
Prototypical Perspective for Skeleton-based Action Recognition", CVPR 2025.
Official code: https://github.com/firework8/ProtoGCN (``protogcn/models/gcns/protogcn.py``,
``gcns/utils/{gcn,tcn}.py``, ``heads/{base,simple_head}.py``, ``losses/Class_Specific_Contrastive_Loss.py``;
MIT, built on PYSKL). Independent re-implementation from ``shared/research/baselines_b.md`` section 5.

The network as the official ``j`` config builds it: ``data_bn`` over (V, C) shared by the persons, ten
``GCN_Block`` s (96 x 4, 192 x 3, 384 x 3 channels, stride 2 at blocks 5 and 8) on a random 8-subset graph
(``0.04 + 0.02 N(0, 1)``, no skeleton prior, one draw copied into every block), PyTorch default
initialisation everywhere except the classifier (``N(0, 0.01)``, zero bias), 400 prototypes.
With 60 classes, 3 channels, 25 joints and one person it has 4,344,860 parameters, 4,184,604 without the
contrastive layer (the official counts).

Training loss (``forward_train``): ``CE(logits, y) + csc_weight * L_CSC`` with ``csc_weight = 0.2`` (the
``j`` / ``jm`` configs; 0.3 for bones, 0.1 for K-bones). The Prototype Reconstruction Network turns the
last block's dynamic graph into a reconstructed ``V x V`` graph; the class-specific contrastive loss
projects it (``Linear(V*V, 256)``), updates a momentum-0.9 class memory with the mean projection of the
correctly classified samples of each class, and takes the cross entropy of the cosine scores to every
class memory at temperature 0.125.

Deviations, none of which changes the logits or the training loss:

* The PRN, its post conv/BN and the contrastive layer run only in ``forward_train``: the official backbone
  computes the reconstructed graph on every forward and the test path throws it away. So ``forward`` and
  ``forward_features`` leave those parameters without gradient.
* The class memory is a registered buffer (it follows ``.to(device)`` and is saved in checkpoints, so a
  resumed run keeps it); upstream it is a plain tensor attribute, on no device and in no checkpoint. It is
  updated only in training mode; in eval mode ``forward_train`` computes the loss without updating it.
  Under DDP, Lightning's buffer broadcast gives every rank rank 0's memory each step (upstream: one
  independent memory per rank).
* The PRN loops over the batch upstream; one batched linear layer computes the same thing.
* The prediction-confidence threshold of the memory update is 0 upstream (softmax > 0 always holds), so
  only "argmax == label" is kept.
* Widths come from ``base_channels`` (the PRN width is the last block's width; upstream hard-codes 384,
  equal at the default) and the depth from ``num_stages`` / ``inflate_stages`` / ``down_stages`` so that
  test-sized versions exist; ``add_coeff`` of the MS-TCN has ``num_joints`` entries (upstream: always 25).
* The MS-TCN's dropout (0 in every official config) is omitted; ``drop_out`` is the classifier dropout
  (0 upstream).
* ``graph`` only names the layout (for ``V``): the topology is random, as upstream.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from sasi_zoo.models.backbones._stages import check_graph, shared_data_bn
from sasi_zoo.models.backbones.base import SkeletonBackbone, check_input
from sasi_zoo.models.graph import get_layout, random_graph
from sasi_zoo.models.registry import register_model

# PYSKL's DG-STGCN temporal branches: (kernel, dilation) convs, a 3x1 max-pool and a strided 1x1 conv.
MS_TCN_CFG: tuple[tuple[int, int], ...] = ((3, 1), (3, 2), (3, 3), (3, 4))


class MotionTopologyGCN(nn.Module):
    """``unit_gcn``: K subsets of ``out/8`` channels aggregated over a per-sample, per-channel topology
    ``A + alpha_0 tanh(x1_v - x2_w) + beta_0 softmax_v(x1 . x2)``.

    Returns ``ReLU(BN(post(aggregated)) + down(x))`` and the dynamic graph (inter + intra), shape
    ``(N, K * mid, V, V)``, that the prototype network reconstructs.
    """

    def __init__(self, in_channels: int, out_channels: int, adjacency: Tensor, ratio: float = 0.125) -> None:
        super().__init__()
        self.num_subsets = adjacency.shape[0]
        self.mid_channels = int(ratio * out_channels)
        if self.mid_channels < 1:
            raise ValueError(
                f"ProtoGCN needs at least {int(1 / ratio)} channels per block, got {out_channels}"
            )
        inner = self.mid_channels * self.num_subsets
        self.A = nn.Parameter(adjacency.clone())
        self.pre = nn.Sequential(nn.Conv2d(in_channels, inner, 1), nn.BatchNorm2d(inner), nn.ReLU())
        self.post = nn.Conv2d(inner, out_channels, 1)
        self.alpha = nn.Parameter(torch.zeros(self.num_subsets))  # only alpha[0] is used, as upstream
        self.beta = nn.Parameter(torch.zeros(self.num_subsets))
        self.conv1 = nn.Conv2d(in_channels, inner, 1)
        self.conv2 = nn.Conv2d(in_channels, inner, 1)
        self.down: nn.Module = (
            nn.Sequential(nn.Conv2d(in_channels, out_channels, 1), nn.BatchNorm2d(out_channels))
            if in_channels != out_channels
            else nn.Identity()
        )
        self.bn = nn.BatchNorm2d(out_channels)
        self.relu = nn.ReLU()

    def forward(self, x: Tensor) -> tuple[Tensor, Tensor]:
        n, _, t, v = x.shape
        k, mid = self.num_subsets, self.mid_channels
        pre = self.pre(x).reshape(n, k, mid, t, v)
        x1 = self.conv1(x).reshape(n, k, mid, t, v).mean(dim=3)  # (N, K, C, V)
        x2 = self.conv2(x).reshape(n, k, mid, t, v).mean(dim=3)
        inter = torch.tanh(x1.unsqueeze(-1) - x2.unsqueeze(-2)) * self.alpha[0]  # (N, K, C, V, V)
        intra = torch.einsum("nkcv,nkcw->nkvw", x1, x2).softmax(dim=-2).unsqueeze(2) * self.beta[0]
        dynamic = inter + intra  # (N, K, C, V, V)
        y = torch.matmul(pre, self.A[None, :, None] + dynamic)  # y[..., t, w] = sum_v pre[t, v] A[v, w]
        y = self.post(y.reshape(n, k * mid, t, v))
        return self.relu(self.bn(y) + self.down(x)), dynamic.reshape(n, k * mid, v, v)


class GlobalJointMSTCN(nn.Module):
    """PYSKL ``mstcn``: six temporal branches over the joints plus a virtual mean joint, whose output is
    added back to every joint with a learnable per-joint coefficient; then BN-ReLU-1x1 conv and BN."""

    def __init__(self, channels: int, num_joints: int, stride: int = 1) -> None:
        super().__init__()
        num_branches = len(MS_TCN_CFG) + 2
        mid = channels // num_branches
        if mid < 1:
            raise ValueError(f"ProtoGCN's MS-TCN needs at least {num_branches} channels, got {channels}")
        widths = [channels - mid * (num_branches - 1)] + [mid] * (num_branches - 1)  # branch 0: remainder

        def entry(width: int) -> list[nn.Module]:
            return [nn.Conv2d(channels, width, 1), nn.BatchNorm2d(width), nn.ReLU()]

        branches: list[nn.Module] = []
        for (kernel, dilation), width in zip(MS_TCN_CFG, widths):
            pad = (kernel + (kernel - 1) * (dilation - 1) - 1) // 2
            conv = nn.Conv2d(width, width, (kernel, 1), (stride, 1), (pad, 0), (dilation, 1))
            branches.append(nn.Sequential(*entry(width), conv))
        pool = nn.MaxPool2d((3, 1), stride=(stride, 1), padding=(1, 0))
        branches.append(nn.Sequential(*entry(widths[-2]), pool))
        branches.append(nn.Conv2d(channels, widths[-1], 1, stride=(stride, 1)))
        self.branches = nn.ModuleList(branches)
        self.add_coeff = nn.Parameter(torch.zeros(num_joints))
        self.transform = nn.Sequential(nn.BatchNorm2d(channels), nn.ReLU(), nn.Conv2d(channels, channels, 1))
        self.bn = nn.BatchNorm2d(channels)

    def forward(self, x: Tensor) -> Tensor:
        v = x.shape[-1]
        x = torch.cat([x, x.mean(dim=-1, keepdim=True)], dim=-1)
        out = torch.cat([branch(x) for branch in self.branches], dim=1)
        out = out[..., :v] + out[..., v:] * self.add_coeff[:v]
        return self.bn(self.transform(out))


class ProtoGCNBlock(nn.Module):
    """``GCN_Block``: ``ReLU(mstcn(unit_gcn(x)) + residual(x))``; residual none, identity or 1x1 conv + BN."""

    def __init__(
        self,
        in_channels: int,
        out_channels: int,
        adjacency: Tensor,
        num_joints: int,
        stride: int,
        residual: bool,
    ) -> None:
        super().__init__()
        self.gcn = MotionTopologyGCN(in_channels, out_channels, adjacency)
        self.tcn = GlobalJointMSTCN(out_channels, num_joints, stride=stride)
        self.relu = nn.ReLU()
        self.residual: nn.Module | None
        if not residual:
            self.residual = None
        elif in_channels == out_channels and stride == 1:
            self.residual = nn.Identity()
        else:
            self.residual = nn.Sequential(
                nn.Conv2d(in_channels, out_channels, 1, stride=(stride, 1)), nn.BatchNorm2d(out_channels)
            )

    def forward(self, x: Tensor) -> tuple[Tensor, Tensor]:
        y, graph = self.gcn(x)
        y = self.tcn(y)
        if self.residual is not None:
            y = y + self.residual(x)
        return self.relu(y), graph


class PrototypeReconstruction(nn.Module):
    """PRN: each of the ``V*V`` graph entries (a ``D``-vector) becomes a softmax mixture of ``P`` learnable
    prototypes (dropout 0.1); then a 1x1 conv, BN, ReLU and the mean over channels give ``(N, V*V)``."""

    def __init__(self, dim: int, num_prototypes: int, dropout: float = 0.1) -> None:
        super().__init__()
        self.query = nn.Linear(dim, num_prototypes, bias=False)
        self.memory = nn.Linear(num_prototypes, dim, bias=False)
        self.dropout = nn.Dropout(dropout)
        self.post = nn.Conv2d(dim, dim, 1)
        self.bn = nn.BatchNorm2d(dim)
        self.relu = nn.ReLU()

    def forward(self, graph: Tensor) -> Tensor:
        n, d, v, _ = graph.shape
        tokens = graph.reshape(n, d, v * v).transpose(1, 2)  # (N, V*V, D)
        z = self.dropout(self.memory(self.query(tokens).softmax(dim=-1)))
        z = z.transpose(1, 2).reshape(n, d, v, v)
        return self.relu(self.bn(self.post(z))).mean(dim=1).reshape(n, v * v)


class ClassSpecificContrastiveLoss(nn.Module):
    """CSC loss: cosine scores of ``Linear(V*V, 256)(R)`` to a momentum class memory, CE at ``tau``.

    The memory (``hidden x num_classes``, initialised ``N(0, 1)``) moves each class seen correctly
    classified in the batch to ``mom * old + (1 - mom) * mean(projections)``; within the step the new
    value keeps its graph (so the loss also pulls through the batch mean), the stored one does not.
    Samples labelled ``IGNORE_INDEX`` (-100) neither update the memory nor enter the loss.
    """

    def __init__(
        self, in_features: int, num_classes: int, hidden: int = 256, tau: float = 0.125, momentum: float = 0.9
    ) -> None:
        super().__init__()
        self.fc = nn.Linear(in_features, hidden)
        self.tau = tau
        self.momentum = momentum
        self.register_buffer("class_memory", torch.randn(hidden, num_classes))

    def forward(self, reconstructed: Tensor, y: Tensor, logits: Tensor) -> Tensor:
        h = self.fc(reconstructed)  # (N, H)
        num_classes = self.class_memory.shape[1]
        correct = ((logits.detach().argmax(dim=1) == y) & (y >= 0)).to(h.dtype)
        mask = F.one_hot(y.clamp(min=0), num_classes).to(h.dtype) * correct[:, None]  # (N, K)
        count = mask.sum(dim=0)
        batch_mean = (h.t() @ mask) / (count + 1e-12)  # (H, K)
        keep = torch.where(count > 1e-8, self.momentum, 1.0).to(h.dtype)
        memory = self.class_memory.to(h.dtype) * keep + (1 - keep) * batch_mean
        if self.training:
            with torch.no_grad():
                self.class_memory.copy_(memory)
        h = h / (h.norm(dim=1, keepdim=True) + 1e-12)
        memory = memory / (memory.norm(dim=0, keepdim=True) + 1e-12)
        return F.cross_entropy(h @ memory / self.tau, y)  # ignores -100, the batch format's IGNORE_INDEX


class ProtoGCN(SkeletonBackbone):
    """ProtoGCN backbone (``forward_features`` is the last block's map) with its PRN and CSC loss."""

    def __init__(
        self,
        num_classes: int = 60,
        in_channels: int = 3,
        num_joints: int = 25,
        num_persons: int = 1,
        graph: str = "ntu25",
        base_channels: int = 96,
        num_stages: int = 10,
        inflate_stages: tuple[int, ...] = (5, 8),
        down_stages: tuple[int, ...] = (5, 8),
        num_subsets: int = 8,
        num_prototypes: int = 400,
        csc_weight: float = 0.2,
        drop_out: float = 0.0,
    ) -> None:
        super().__init__()
        layout = get_layout(graph)
        check_graph(num_joints, layout.num_joints, graph)
        if num_stages < 1:
            raise ValueError(f"num_stages must be at least 1, got {num_stages}")
        self.num_classes = num_classes
        self.in_channels = in_channels
        self.num_joints = num_joints
        self.num_persons = num_persons
        self.csc_weight = csc_weight
        adjacency = torch.from_numpy(random_graph(num_joints, num_subsets))

        self.data_bn = nn.BatchNorm1d(in_channels * num_joints)  # 'VC': shared by the persons
        blocks = [ProtoGCNBlock(in_channels, base_channels, adjacency, num_joints, 1, residual=False)]
        channels = base_channels
        for stage in range(2, num_stages + 1):
            out = channels * 2 if stage in inflate_stages else channels
            stride = 2 if stage in down_stages else 1
            blocks.append(ProtoGCNBlock(channels, out, adjacency, num_joints, stride, residual=True))
            channels = out
        self.blocks = nn.ModuleList(blocks)
        self.feature_dim = channels
        self.prn = PrototypeReconstruction(channels, num_prototypes)
        self.csc = ClassSpecificContrastiveLoss(num_joints * num_joints, num_classes)
        self.drop_out = nn.Dropout(drop_out) if drop_out else nn.Identity()
        self.fc = nn.Linear(channels, num_classes)
        nn.init.normal_(self.fc.weight, 0, 0.01)
        nn.init.zeros_(self.fc.bias)

    def _encode(self, x: Tensor) -> tuple[Tensor, Tensor]:
        """Features ``(N, M, D, T', V)`` and the last block's dynamic graph averaged over persons."""
        check_input(x, self.in_channels, self.num_joints)
        n, m = x.shape[0], x.shape[-1]
        x = shared_data_bn(x, self.data_bn)
        graph = x
        for block in self.blocks:
            x, graph = block(x)
        return x.reshape(n, m, *x.shape[1:]), graph.reshape(n, m, *graph.shape[1:]).mean(dim=1)

    def forward_features(self, x: Tensor) -> Tensor:
        return self._encode(x)[0]

    def forward_train(
        self, x: Tensor, y: Tensor, label_smoothing: float = 0.0
    ) -> tuple[Tensor, dict[str, Tensor]]:
        features, graph = self._encode(x)
        logits = self.forward_head(features)
        ce = F.cross_entropy(logits, y, label_smoothing=label_smoothing)
        csc = self.csc(self.prn(graph), y, logits)
        return logits, {"ce": ce, "csc": self.csc_weight * csc}


@register_model(
    tiny={
        "base_channels": 16,
        "num_stages": 3,
        "inflate_stages": [3],
        "down_stages": [3],
        "num_prototypes": 8,
    }
)
def protogcn(
    num_classes: int = 60,
    in_channels: int = 3,
    num_joints: int = 25,
    num_persons: int = 1,
    graph: str = "ntu25",
    base_channels: int = 96,
    num_stages: int = 10,
    inflate_stages: list[int] | None = None,
    down_stages: list[int] | None = None,
    num_prototypes: int = 400,
    csc_weight: float = 0.2,
    drop_out: float = 0.0,
) -> ProtoGCN:
    """ProtoGCN (CVPR 2025), the official joint-stream (``j``) configuration unless overridden."""
    return ProtoGCN(
        num_classes=num_classes,
        in_channels=in_channels,
        num_joints=num_joints,
        num_persons=num_persons,
        graph=graph,
        base_channels=base_channels,
        num_stages=num_stages,
        inflate_stages=tuple(inflate_stages) if inflate_stages is not None else (5, 8),
        down_stages=tuple(down_stages) if down_stages is not None else (5, 8),
        num_prototypes=num_prototypes,
        csc_weight=csc_weight,
        drop_out=drop_out,
    )
