"""BlockGCN: block-diagonal graph convolution with hop and persistent-homology topology encodings.

Paper: Y. Zhou, X. Yan, Z.-Q. Cheng, Y. Yan, Q. Dai, X.-S. Hua, "BlockGCN: Redefine Topology Awareness
for Skeleton-Based Action Recognition", CVPR 2024.
Official code: https://github.com/ZhouYuxuanYX/BlockGCN (``model/BlockGCN.py::Model``, Apache-2.0); this
is an independent re-implementation from notes (``shared/research/baselines_b.md`` section 2), checked
against the official file.

The network as the official code builds it: a per-joint Linear(C -> 128) embedding plus a ``randn``
positional embedding, data BN over (M, V, 128), ten ``TCN_GCN_unit`` s (128 x4, 256 x6, stride 2 at
blocks 5 and 8, every block residual), each fed ``x + TopoTrans_i(topology)``, and a mean-pool head
(classifier ~ N(0, sqrt(2 / classes))). 1,366,380 parameters with 60 classes, 3 channels, 25 joints and
one person (1,381,800 with 120), exactly the official count.

* **BlockGC** (``unit_gcn``): 8 heads; per subset k (3 of them) a learnable topology initialised to
  the identity and a hop-distance bias table (zeros, one entry per hop 0..11), both column-normalised
  (L2 over the source joint, + 1e-4), aggregate each contiguous channel group with its own ``V x V``
  map; a grouped 1x1 conv (groups = heads) mixes channels inside the group; the subsets are summed,
  then BN (gamma 1e-6), residual, ReLU. The hop distances come from the official graph's edges
  (``graph.ntu25_hyperformer_layout``: hand tips and thumbs on the hand), as the official code does.
* **Temporal**: CTR-GCN's multi-scale TCN (imported from ``ctrgcn``; same code and init upstream).
* **Topology encoding** (``Topo``): persons averaged (zero-padded ones too, as upstream), distances
  between the time-averaged joint positions (``V x V``), min-max normalised with the extremes of the
  whole batch (so the encoding depends on the batch, as upstream), then the 0-dim Vietoris-Rips
  persistence of the *rows* of that matrix taken as 25 points in R^25 (as the official code calls
  ``VietorisRipsComplex`` without ``treat_as_distances``), then a 64-element structure element layer
  ``f_k = sum_i exp(-sum_d s_kd^2 (c_kd - p_id)^2)`` over the (birth, death) pairs.

Input transform: the official joint feeder (not the model) makes every joint relative to the spine
shoulder (joint 21) in each frame, joint 21 keeping its absolute trajectory; the topology branch gets
the raw joints. Here the model does both from the raw input ``x``: the relative transform on the xyz
channels (a timestamp channel passes through unchanged), the topology from all channels (a timestamp
is equal on all joints of a frame, so it adds nothing to the joint distances).

Deviations:

* **Persistent homology without ripser/giotto-ph**: the 0-dim VR persistence of a point cloud is 24
  bars born at 0 that die at the 24 edge lengths of its Euclidean minimum spanning tree, computed here
  by a batched Prim's algorithm in pure PyTorch. Identical bars; one corner case differs: ripser drops
  zero-length bars (coincident rows) and the official padding then lets each contribute exp(0) = 1,
  a batch-dependent effect; here a zero bar contributes like any other bar.
* **Two-person bug not reproduced**: the official ``TopoTrans`` expands the per-sample feature to the
  ``N * M`` rows with ``x.repeat(2, 1)``, hard-coding two persons and tiling, which gives row
  ``n * M + m`` the feature of sample ``(n * M + m) mod N``. Here each sample's feature goes to its own
  persons (``repeat_interleave(M)``), for any ``M``, before the Linear + BN as upstream.
* The min-max denominator is clamped at 1e-6 (upstream divides by zero on an all-constant batch).
* ``base_channels`` and ``stage_blocks`` are options (official: 128 and ``[4, 3, 3]``, widths
  ``base * (1, 2, 2)``) so that test-sized versions exist; ``num_persons`` defaults to 1 (BABEL).
* The official ``forward(x, y, joint)`` returns ``(logits, y)``; here ``forward(x)`` returns logits
  and ``forward_features`` the last block's map ``(N, M, D, T', V)``.
"""

from __future__ import annotations

import math

import torch
from torch import Tensor, nn

from sasi_zoo.models.backbones._stages import check_graph, person_data_bn
from sasi_zoo.models.backbones.base import (
    SkeletonBackbone,
    bn_init,
    check_input,
    conv_bn,
    conv_init,
)
from sasi_zoo.models.backbones.ctrgcn import MultiScaleTCN
from sasi_zoo.models.graph import get_layout, hop_distance, ntu25_hyperformer_layout
from sasi_zoo.models.registry import register_model


def mst_edge_lengths(points: Tensor) -> Tensor:
    """Edge lengths of the Euclidean minimum spanning tree of each point cloud: ``(N, P, D) -> (N, P-1)``.

    These are the deaths of the ``P - 1`` finite 0-dim Vietoris-Rips persistence bars (all born at 0).
    Prim's algorithm, batched: grow the tree from point 0, each step adding the closest outside point.
    """
    dist = torch.cdist(points, points)
    n, p, _ = dist.shape
    rows = torch.arange(n, device=points.device)
    in_tree = torch.zeros(n, p, dtype=torch.bool, device=points.device)
    in_tree[:, 0] = True
    to_tree = dist[:, 0].clone()
    lengths = []
    for _ in range(p - 1):
        nearest = to_tree.masked_fill(in_tree, math.inf).argmin(dim=1)
        lengths.append(to_tree[rows, nearest])
        in_tree[rows, nearest] = True
        to_tree = torch.minimum(to_tree, dist[rows, nearest])
    return torch.stack(lengths, dim=1)


def joint_distance_matrix(x: Tensor) -> Tensor:
    """``(N, C, T, V, M) -> (N, V, V)``: distances between the person- and time-averaged joint positions,
    min-max normalised with the extremes of the whole batch (the official ``Topo`` preprocessing)."""
    centre = x.mean(dim=(2, 4))  # (N, C, V); the mean of pairwise differences is the difference of means
    dist = (centre.unsqueeze(-1) - centre.unsqueeze(-2)).norm(dim=1)
    low, high = dist.min(), dist.max()
    return (dist - low) / (high - low).clamp_min(1e-6)


class PersistenceEncoding(nn.Module):
    """The dynamic topology encoding: 0-dim persistence of the distance rows, then a structure element
    layer with ``num_elements`` learnable centres (~U(0, 1)) and sharpness (3) over (birth, death)."""

    def __init__(self, num_elements: int = 64) -> None:
        super().__init__()
        self.centres = nn.Parameter(torch.rand(num_elements, 2))
        self.sharpness = nn.Parameter(torch.full((num_elements, 2), 3.0))

    def forward(self, x: Tensor) -> Tensor:
        with torch.no_grad():  # nothing learnable upstream of the diagram: the input is raw joints
            deaths = mst_edge_lengths(joint_distance_matrix(x))  # (N, V-1)
        diagram = torch.stack([torch.zeros_like(deaths), deaths], dim=-1)  # (N, V-1, 2) (birth, death)
        sq = (self.centres[None, :, None] - diagram[:, None]).pow(2)  # (N, K, V-1, 2)
        return torch.exp(-(sq * self.sharpness.pow(2)[None, :, None]).sum(-1)).sum(-1)  # (N, K)


class TopoTrans(nn.Module):
    """Per-block projection of the topology feature to a per-channel bias: Linear -> BN1d -> ReLU."""

    def __init__(self, num_elements: int, channels: int) -> None:
        super().__init__()
        self.mlp = nn.Linear(num_elements, channels)
        self.bn = nn.BatchNorm1d(channels)
        self.relu = nn.ReLU()

    def forward(self, topo: Tensor, num_persons: int) -> Tensor:
        rows = topo.repeat_interleave(num_persons, dim=0)  # sample n -> rows n*M .. n*M+M-1
        return self.relu(self.bn(self.mlp(rows)))[:, :, None, None]


class BlockGC(nn.Module):
    """Block-diagonal graph convolution (the official ``unit_gcn``) with the hop-distance encoding."""

    def __init__(self, in_channels: int, out_channels: int, hops: Tensor, num_subsets: int = 3) -> None:
        super().__init__()
        self.num_heads = 8 if in_channels > 8 else 1
        if in_channels % self.num_heads or out_channels % self.num_heads:
            raise ValueError(
                f"BlockGC needs channels divisible by {self.num_heads}: {in_channels}->{out_channels}"
            )
        v = hops.shape[0]
        eye = torch.eye(v).expand(num_subsets, self.num_heads, v, v)
        self.topology = nn.Parameter(eye.clone())
        self.register_buffer("hops", hops.long(), persistent=False)
        self.hop_bias = nn.Parameter(torch.zeros(num_subsets, self.num_heads, int(hops.max()) + 1))
        self.mix = nn.ModuleList(
            nn.Conv2d(in_channels, out_channels, 1, groups=self.num_heads) for _ in range(num_subsets)
        )
        for conv in self.mix:
            conv_init(conv)
        self.down: nn.Module = (
            conv_bn(in_channels, out_channels) if in_channels != out_channels else nn.Identity()
        )
        self.bn = nn.BatchNorm2d(out_channels)
        bn_init(self.bn, 1e-6)
        self.relu = nn.ReLU(inplace=True)

    @staticmethod
    def _col_normalise(w: Tensor) -> Tensor:
        return w / (w.norm(dim=-2, keepdim=True) + 1e-4)

    def topologies(self) -> Tensor:
        """``(K, H, V, V)``: normalised learnable topology + normalised hop bias, per subset and head."""
        hop = self.hop_bias[:, :, self.hops]  # (K, H, V, V)
        return self._col_normalise(self.topology) + self._col_normalise(hop)

    def forward(self, x: Tensor) -> Tensor:
        n, c, t, v = x.shape
        groups = x.reshape(n, self.num_heads, c // self.num_heads, t, v)
        y = 0
        for w, mix in zip(self.topologies(), self.mix):
            z = torch.einsum("nhctv,hvw->nhctw", groups, w).reshape(n, c, t, v)
            y = y + mix(z)
        return self.relu(self.bn(y) + self.down(x))


class BlockGCNUnit(nn.Module):
    """``ReLU(MS-TCN(BlockGC(x)) + residual(x))`` with an identity or strided 1x1 conv + BN residual."""

    def __init__(self, in_channels: int, out_channels: int, hops: Tensor, stride: int = 1) -> None:
        super().__init__()
        self.gcn = BlockGC(in_channels, out_channels, hops)
        self.tcn = MultiScaleTCN(out_channels, stride=stride)
        self.relu = nn.ReLU(inplace=True)
        self.residual: nn.Module = (
            nn.Identity()
            if in_channels == out_channels and stride == 1
            else conv_bn(in_channels, out_channels, stride)
        )

    def forward(self, x: Tensor) -> Tensor:
        return self.relu(self.tcn(self.gcn(x)) + self.residual(x))


class BlockGCN(SkeletonBackbone):
    """BlockGCN backbone: joint embedding, ten BlockGC + MS-TCN units with topology biases, mean-pool."""

    def __init__(
        self,
        num_classes: int = 60,
        in_channels: int = 3,
        num_joints: int = 25,
        num_persons: int = 1,
        graph: str = "ntu25",
        base_channels: int = 128,
        stage_blocks: tuple[int, ...] | list[int] = (4, 3, 3),
        num_topo_elements: int = 64,
        drop_out: float = 0.0,
    ) -> None:
        super().__init__()
        layout = ntu25_hyperformer_layout() if graph == "ntu25" else get_layout(graph)
        check_graph(num_joints, layout.num_joints, graph)
        if len(stage_blocks) != 3 or min(stage_blocks) < 1:
            raise ValueError(f"stage_blocks must give three stages of >= 1 block, got {list(stage_blocks)}")
        self.num_classes = num_classes
        self.in_channels = in_channels
        self.num_joints = num_joints
        self.num_persons = num_persons
        self.center = layout.center
        hops = torch.from_numpy(hop_distance(num_joints, layout.inward, max_hop=num_joints))

        self.joint_embed = nn.Linear(in_channels, base_channels)
        self.pos_embed = nn.Parameter(torch.randn(1, num_joints, base_channels))
        self.data_bn = nn.BatchNorm1d(num_persons * base_channels * num_joints)
        bn_init(self.data_bn, 1)
        self.topo = PersistenceEncoding(num_topo_elements)
        widths = (base_channels, 2 * base_channels, 2 * base_channels)
        blocks, topo_trans = [], []
        c_in = base_channels
        for stage, (n_blocks, c_out) in enumerate(zip(stage_blocks, widths)):
            for i in range(n_blocks):
                topo_trans.append(TopoTrans(num_topo_elements, c_in))
                blocks.append(BlockGCNUnit(c_in, c_out, hops, stride=2 if stage > 0 and i == 0 else 1))
                c_in = c_out
        self.blocks = nn.ModuleList(blocks)
        self.topo_trans = nn.ModuleList(topo_trans)
        self.feature_dim = c_in
        self.drop_out = nn.Dropout(drop_out) if drop_out else nn.Identity()
        self.fc = nn.Linear(c_in, num_classes)
        nn.init.normal_(self.fc.weight, 0, math.sqrt(2.0 / num_classes))

    def relative_joints(self, x: Tensor) -> Tensor:
        """The official joint feeder's transform: xyz relative to the centre joint in each frame, the
        centre keeping its absolute trajectory; further channels (timestamp) unchanged."""
        xyz = x[:, :3] - x[:, :3, :, self.center : self.center + 1]
        xyz[:, :, :, self.center] = x[:, :3, :, self.center]
        return torch.cat([xyz, x[:, 3:]], dim=1)

    def forward_features(self, x: Tensor) -> Tensor:
        check_input(x, self.in_channels, self.num_joints)
        n, m = x.shape[0], x.shape[-1]
        if m != self.num_persons:
            raise ValueError(f"BlockGCN was built for num_persons={self.num_persons}, got M={m}")
        topo = self.topo(x)
        h = self.joint_embed(self.relative_joints(x).permute(0, 4, 2, 3, 1)) + self.pos_embed  # (N,M,T,V,D)
        h = person_data_bn(h.permute(0, 4, 2, 3, 1), self.data_bn)  # (N*M, D, T, V)
        for block, trans in zip(self.blocks, self.topo_trans):
            h = block(h + trans(topo, m))
        return h.reshape(n, m, *h.shape[1:])


@register_model(tiny={"base_channels": 16, "stage_blocks": [1, 1, 1], "num_topo_elements": 8})
def blockgcn(
    num_classes: int = 60,
    in_channels: int = 3,
    num_joints: int = 25,
    num_persons: int = 1,
    graph: str = "ntu25",
    base_channels: int = 128,
    stage_blocks: list[int] | None = None,
    num_topo_elements: int = 64,
    drop_out: float = 0.0,
) -> BlockGCN:
    """BlockGCN (CVPR 2024) with the official ten-block layout unless ``stage_blocks`` says otherwise."""
    return BlockGCN(
        num_classes=num_classes,
        in_channels=in_channels,
        num_joints=num_joints,
        num_persons=num_persons,
        graph=graph,
        base_channels=base_channels,
        stage_blocks=tuple(stage_blocks) if stage_blocks is not None else (4, 3, 3),
        num_topo_elements=num_topo_elements,
        drop_out=drop_out,
    )
