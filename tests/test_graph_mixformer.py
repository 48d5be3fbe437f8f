"""Skeleton-MixFormer's own NTU graph, pinned against the official ``graph/ntu_rgb_d.py``, and the check
that a fixed graph buffer in a state dict matches the one the code builds."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from sasi_zoo.models import create_model, tiny_config
from sasi_zoo.models.graph import spatial_graph

# Written down from ElricXin/Skeleton-MixFormer @ b4ebe3c, graph/ntu_rgb_d.py, ``inward_ori_index``
# (1-based), independently of sasi_zoo's layouts.
OFFICIAL_INWARD = [
    (2, 1), (2, 21), (21, 3), (3, 4), (21, 5), (5, 6), (6, 7), (7, 8), (8, 23), (23, 22), (21, 9), (9, 10),
    (10, 11), (11, 12), (12, 25), (25, 24), (1, 13), (13, 14), (14, 15), (15, 16), (1, 17), (17, 18),
    (18, 19), (19, 20),
]  # fmt: skip


def _official_subset(edges: list[tuple[int, int]]) -> np.ndarray:
    """tools.get_spatial_graph by loops: ``A[j, i] = 1`` per edge (i, j), each column divided by its sum."""
    a = np.zeros((25, 25))
    for i, j in edges:
        a[j - 1, i - 1] = 1.0
    for col in range(25):
        total = sum(a[row, col] for row in range(25))
        for row in range(25):
            if total:
                a[row, col] /= total
    return a


def _mixformer_graph() -> torch.Tensor:
    return create_model("mixformer", **tiny_config("mixformer")).stages[0][0].spatial.A


def test_mixformer_uses_the_official_graph() -> None:
    a = _mixformer_graph().numpy()
    assert a.shape == (3, 25, 25)
    np.testing.assert_array_equal(a[0], np.eye(25))
    np.testing.assert_allclose(a[1], _official_subset(OFFICIAL_INWARD), atol=1e-7)
    np.testing.assert_allclose(a[2], _official_subset([(j, i) for i, j in OFFICIAL_INWARD]), atol=1e-7)
    # hand-checked entries (0-based [row = target, column = source]): in In, spine-mid (2) points at
    # spine-base (1) and spine-shoulder (21) with weight 1/2 each, the left hand (8) at the thumb (23) and
    # the thumb at the hand tip (22); in Out, spine-base and spine-shoulder each point at spine-mid only.
    assert a[1][0, 1] == a[1][20, 1] == 0.5
    assert a[2][1, 0] == a[2][1, 20] == 1.0
    assert a[1][22, 7] == 1.0 and a[1][21, 22] == 1.0 and a[1][7, 22] == 0.0


def test_mixformer_graph_is_not_ctrgcns() -> None:
    """23 of the 24 bones point the other way; only spine-mid -> spine-shoulder agrees (issue 9)."""
    ours, ctr = _mixformer_graph().numpy() > 0, spatial_graph("ntu25") > 0
    assert (ours[1] & ctr[1]).sum() == 1 and ours[1][20, 1] and ctr[1][20, 1]
    assert (ours[1] & ctr[2]).sum() == 23
    np.testing.assert_array_equal(ours[1] | ours[2], ctr[1] | ctr[2])  # the same undirected bones


FIXED_GRAPH_MODELS = ["mixformer", "stgcn", "agcn2s", "infogcnpp"]


def _tiny(name: str) -> torch.nn.Module:
    torch.manual_seed(0)
    return create_model(name, num_classes=5, **tiny_config(name))


@pytest.mark.parametrize("name", FIXED_GRAPH_MODELS)
def test_fixed_graph_round_trip(name: str) -> None:
    state = _tiny(name).state_dict()
    graph_keys = [k for k in state if k == "A" or k.endswith(".A")]
    assert graph_keys, f"{name} keeps no fixed graph in its state dict"
    fresh = create_model(name, num_classes=5, **tiny_config(name))
    fresh.load_state_dict(state)
    for key in graph_keys:
        assert torch.equal(fresh.state_dict()[key], state[key])


@pytest.mark.parametrize("name", FIXED_GRAPH_MODELS)
def test_a_state_dict_with_another_graph_is_refused(name: str) -> None:
    state = _tiny(name).state_dict()
    key = next(k for k in state if k == "A" or k.endswith(".A"))
    state[key] = state[key].flip(-1)  # the same shape, other edges
    with pytest.raises(ValueError, match="another fixed graph"):
        create_model(name, num_classes=5, **tiny_config(name)).load_state_dict(state)
    with pytest.raises(ValueError, match="another fixed graph"):
        create_model(name, num_classes=5, **tiny_config(name)).load_state_dict(state, strict=False)
