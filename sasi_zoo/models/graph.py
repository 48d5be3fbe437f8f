"""One skeleton-graph utility for every model (PYSKL style).

Layouts are edge lists; strategies turn a layout into the stacked adjacency ``A`` of shape
``(K, V, V)`` that each baseline expects. Two conventions exist upstream (see
``shared/research/baselines_a.md`` section 0.3):

* ``A[j, i] = 1`` for an edge ``(i, j)`` (child i -> parent j) is what ``edge2mat`` builds; models that
  contract ``x @ A`` (ST-GCN, 2s-AGCN) and models that contract ``A @ x`` (CTR-GCN, InfoGCN) both use
  the same matrices, so we return them unchanged and each model applies its own einsum.
"""

from __future__ import annotations

import numpy as np

from sasi_zoo.core.skeleton import NTU25_INWARD_1BASED, Layout, get_layout


def edge2mat(edges: tuple[tuple[int, int], ...], num_nodes: int) -> np.ndarray:
    """``A[j, i] = 1`` for every edge ``(i, j)``."""
    a = np.zeros((num_nodes, num_nodes), dtype=np.float32)
    for i, j in edges:
        a[j, i] = 1.0
    return a


def normalize_digraph(a: np.ndarray) -> np.ndarray:
    """Column-normalise: ``A @ diag(1 / colsum)`` (columns that sum to zero stay zero)."""
    col = a.sum(0)
    inv = np.zeros_like(col)
    inv[col > 0] = 1.0 / col[col > 0]
    return (a @ np.diag(inv)).astype(np.float32)


def hop_distance(num_nodes: int, edges: tuple[tuple[int, int], ...], max_hop: int = 1) -> np.ndarray:
    """Shortest-path hop count between joints, ``inf`` beyond ``max_hop``."""
    a = np.zeros((num_nodes, num_nodes))
    for i, j in edges:
        a[i, j] = a[j, i] = 1
    dist = np.full((num_nodes, num_nodes), np.inf)
    powers = [np.linalg.matrix_power(a, d) for d in range(max_hop + 1)]
    reach = np.stack(powers) > 0
    for d in range(max_hop, -1, -1):
        dist[reach[d]] = d
    return dist


def spatial_graph(layout: Layout | str = "ntu25") -> np.ndarray:
    """The 3-subset ``{I, In, Out}`` adjacency of 2s-AGCN / CTR-GCN / DeGCN / Skeleton-MixFormer,
    shape ``(3, V, V)``."""
    layout = get_layout(layout) if isinstance(layout, str) else layout
    v = layout.num_joints
    eye = edge2mat(tuple((i, i) for i in range(v)), v)
    inward = normalize_digraph(edge2mat(layout.inward, v))
    outward = normalize_digraph(edge2mat(layout.outward, v))
    return np.stack([eye, inward, outward])


def stgcn_graph(layout: Layout | str = "ntu25", strategy: str = "spatial", max_hop: int = 1) -> np.ndarray:
    """ST-GCN partitions (``uniform`` K=1, ``distance`` K=max_hop+1, ``spatial`` K=3), shape ``(K, V, V)``."""
    layout = get_layout(layout) if isinstance(layout, str) else layout
    v = layout.num_joints
    dist = hop_distance(v, layout.inward, max_hop)
    adjacency = (dist <= max_hop).astype(np.float32)
    norm = normalize_digraph(adjacency)
    hops = range(max_hop + 1)
    if strategy == "uniform":
        return norm[None]
    if strategy == "distance":
        return np.stack([np.where(dist == h, norm, 0.0) for h in hops]).astype(np.float32)
    if strategy != "spatial":
        raise ValueError(f"unknown ST-GCN strategy {strategy!r}; use uniform, distance or spatial")
    c = layout.center
    parts: list[np.ndarray] = []
    for h in hops:
        root, close, further = (np.zeros((v, v), np.float32) for _ in range(3))
        for i in range(v):
            for j in range(v):
                if dist[j, i] != h:
                    continue
                if dist[j, c] == dist[i, c]:
                    root[j, i] = norm[j, i]
                elif dist[j, c] > dist[i, c]:
                    close[j, i] = norm[j, i]
                else:
                    further[j, i] = norm[j, i]
        if h == 0:
            parts.append(root)
        else:
            parts.extend([root + close, further])
    return np.stack(parts)


def ntu25_hyperformer_layout() -> Layout:
    """NTU-25 with each hand tip and thumb attached to its hand joint (Hyperformer / BlockGCN edges).

    The official BlockGCN graph uses ``(22, 8), (23, 8), (24, 12), (25, 12)`` (1-based) where CTR-GCN uses
    ``(22, 23), (23, 8), (24, 25), (25, 12)``; the other 20 edges are shared. Its hop distances reach 11
    (CTR-GCN's graph: 12), which sizes BlockGCN's hop-encoding table.
    """
    hand_edges = ((22, 8), (23, 8), (24, 12), (25, 12))
    shared = tuple(e for e in NTU25_INWARD_1BASED if e[0] not in (22, 23, 24, 25))
    return Layout(
        name="ntu25_hyperformer",
        num_joints=25,
        inward=tuple((i - 1, j - 1) for i, j in shared + hand_edges),
        center=20,
    )


# Skeleton-MixFormer's own ``graph/ntu_rgb_d.py`` (1-based): the same 24 bones as CTR-GCN's NTU graph but
# written root-to-leaf, i.e. reversed, except (2, 21), which both files point from spine-mid to
# spine-shoulder (so spine-mid is a source with edges to 1 and 21). These are InfoGCN's edges too (GAP's
# ``graph/ntu_rgb_d.py`` keeps them as ``inward_ori_index_infogcn``).
NTU25_MIXFORMER_INWARD_1BASED: tuple[tuple[int, int], ...] = (
    (2, 1), (2, 21), (21, 3), (3, 4), (21, 5), (5, 6), (6, 7), (7, 8), (8, 23), (23, 22), (21, 9),
    (9, 10), (10, 11), (11, 12), (12, 25), (25, 24), (1, 13), (13, 14), (14, 15), (15, 16), (1, 17),
    (17, 18), (18, 19), (19, 20),
)  # fmt: skip


def ntu25_mixformer_layout() -> Layout:
    """NTU-25 with the edge directions of the official Skeleton-MixFormer graph.

    Its binary In / Out patterns are CTR-GCN's Out / In except for the spine-mid -> spine-shoulder bone
    (the column normalisation then differs as well). Only meant for ``spatial_graph``: spine-mid has two
    out-edges, so ``parents`` is no skeleton tree and bone features keep using ``ntu25``.
    """
    return Layout(
        name="ntu25_mixformer",
        num_joints=25,
        inward=tuple((i - 1, j - 1) for i, j in NTU25_MIXFORMER_INWARD_1BASED),
        center=20,
    )


def random_graph(
    num_joints: int, num_subsets: int = 8, std: float = 0.02, offset: float = 0.04
) -> np.ndarray:
    """PYSKL's ``mode='random'`` graph (DG-STGCN, ProtoGCN): ``offset + std * N(0, 1)``, ``(K, V, V)``.

    It has no skeleton prior at all; like upstream it is drawn from NumPy's global generator, which
    ``lightning.seed_everything`` seeds.
    """
    return (np.random.randn(num_subsets, num_joints, num_joints) * std + offset).astype(np.float32)


def symmetric_normalized_adjacency(layout: Layout | str = "ntu25", self_weight: float = 2.0) -> np.ndarray:
    """``D^-1/2 (A + w I) D^-1/2`` of the undirected skeleton, degrees counting the self weight ``w``.

    InfoGCN / InfoGCN++'s ``A_norm`` (``w = 2``); symmetric, so the ``x A`` / ``A x`` conventions agree.
    """
    layout = get_layout(layout) if isinstance(layout, str) else layout
    v = layout.num_joints
    a = edge2mat(layout.neighbor, v) + self_weight * np.eye(v, dtype=np.float32)
    d = 1.0 / np.sqrt(a.sum(1))
    return (d[:, None] * a * d[None, :]).astype(np.float32)
