"""BlockGCN: official parameter counts, shapes, and the pure-PyTorch topology encoding against hand values."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch
from scipy.sparse.csgraph import minimum_spanning_tree
from scipy.spatial.distance import cdist

from sasi_zoo.models import create_model, tiny_config
from sasi_zoo.models.backbones.base import count_parameters
from sasi_zoo.models.backbones.blockgcn import (
    PersistenceEncoding,
    TopoTrans,
    joint_distance_matrix,
    mst_edge_lengths,
)


@pytest.mark.parametrize(("num_classes", "expected"), [(60, 1_366_380), (120, 1_381_800)])
def test_parameter_count_matches_official(num_classes: int, expected: int) -> None:
    assert count_parameters(create_model("blockgcn", num_classes=num_classes)) == expected


def test_official_two_person_count() -> None:
    assert count_parameters(create_model("blockgcn", num_persons=2)) == 1_372_780


def test_hop_table_has_twelve_bins_on_the_official_graph() -> None:
    model = create_model("blockgcn")
    gcn = model.blocks[0].gcn
    assert gcn.hop_bias.shape == (3, 8, 12)
    # 1-based joints 22 (left hand tip) and 23 (left thumb) both hang on joint 8 (left hand)
    assert gcn.hops[21, 7] == 1 and gcn.hops[22, 7] == 1 and gcn.hops[21, 22] == 2


def _tiny(**kw: object) -> torch.nn.Module:
    return create_model("blockgcn", **{**tiny_config("blockgcn"), **kw})


@pytest.mark.parametrize(("channels", "persons"), [(3, 1), (4, 1), (3, 2)])
def test_shapes(channels: int, persons: int) -> None:
    torch.manual_seed(0)
    model = _tiny(in_channels=channels, num_persons=persons, num_classes=7)
    x = torch.randn(2, channels, 16, 25, persons)
    feats = model.forward_features(x)
    assert feats.shape == (2, persons, model.feature_dim, 4, 25)
    logits = model(x)
    assert logits.shape == (2, 7)
    logits.sum().backward()
    assert model.topo.centres.grad is not None and model.topo.centres.grad.abs().sum() > 0


def test_relative_joint_transform() -> None:
    model = _tiny(in_channels=4)
    x = torch.randn(1, 4, 3, 25, 1)
    out = model.relative_joints(x)
    centre = 20  # spine shoulder, 0-based
    assert torch.allclose(out[:, :3, :, 0], x[:, :3, :, 0] - x[:, :3, :, centre])
    assert torch.allclose(out[:, :3, :, centre], x[:, :3, :, centre])
    assert torch.equal(out[:, 3], x[:, 3])


def test_distance_matrix_and_mst_by_hand() -> None:
    # three joints fixed at x = 0, 3, 4: distances [[0,3,4],[3,0,1],[4,1,0]], normalised by the max 4
    pos = torch.tensor([0.0, 3.0, 4.0])
    x = torch.zeros(1, 3, 5, 3, 1)
    x[0, 0] = pos[None, :, None]
    d = joint_distance_matrix(x)[0]
    assert torch.allclose(d, torch.tensor([[0, 0.75, 1], [0.75, 0, 0.25], [1, 0.25, 0]]))
    # rows as points: |r1 - r2| = sqrt(3 * 0.25^2), |r0 - r1| = sqrt(3 * 0.75^2), |r0 - r2| = 1.5
    deaths = mst_edge_lengths(d[None]).sort().values[0]
    assert torch.allclose(deaths, torch.tensor([math.sqrt(3) * 0.25, math.sqrt(3) * 0.75]))


def test_mst_matches_scipy() -> None:
    rng = np.random.default_rng(0)
    points = rng.random((4, 25, 25))
    ours = mst_edge_lengths(torch.from_numpy(points)).sort(dim=1).values.numpy()
    for i in range(4):
        tree = minimum_spanning_tree(cdist(points[i], points[i])).toarray()
        np.testing.assert_allclose(ours[i], np.sort(tree[tree > 0]), rtol=1e-10)


def test_min_max_uses_whole_batch() -> None:
    x = torch.zeros(2, 3, 1, 2, 1)
    x[0, 0, 0, 1] = 1.0  # sample 0: joints 1 apart
    x[1, 0, 0, 1] = 2.0  # sample 1: joints 2 apart -> batch max 2
    d = joint_distance_matrix(x)
    assert d[0, 0, 1] == pytest.approx(0.5) and d[1, 0, 1] == pytest.approx(1.0)


def test_structure_element_by_hand() -> None:
    enc = PersistenceEncoding(num_elements=1)
    with torch.no_grad():
        enc.centres.copy_(torch.tensor([[0.0, 0.5]]))
        enc.sharpness.copy_(torch.tensor([[1.0, 2.0]]))
    # points at x = 0, 0.5, 1.5 on one axis -> normalised 0, 1/3, 1 -> rows give MST deaths we compute here
    x = torch.zeros(1, 3, 1, 3, 1)
    x[0, 0, 0] = torch.tensor([0.0, 0.5, 1.5])[:, None]
    rows = torch.tensor([[0, 1 / 3, 1], [1 / 3, 0, 2 / 3], [1, 2 / 3, 0]])
    d01, d12, d02 = (rows[0] - rows[1]).norm(), (rows[1] - rows[2]).norm(), (rows[0] - rows[2]).norm()
    deaths = sorted([d01, d12, d02])[:2]  # three points: the MST is the two shortest sides
    expected = sum(math.exp(-4.0 * (0.5 - float(d)) ** 2) for d in deaths)  # birth term: 1 * (0 - 0)^2
    assert enc(x).item() == pytest.approx(expected, rel=1e-5)


def test_topology_goes_to_each_samples_own_persons() -> None:
    torch.manual_seed(0)
    trans = TopoTrans(num_elements=4, channels=3).eval()
    topo = torch.randn(2, 4)
    out = trans(topo, num_persons=2)[:, :, 0, 0]
    single = trans(topo, num_persons=1)[:, :, 0, 0]
    assert torch.allclose(out[0], single[0]) and torch.allclose(out[1], single[0])
    assert torch.allclose(out[2], single[1]) and torch.allclose(out[3], single[1])
