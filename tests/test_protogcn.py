"""ProtoGCN: official parameter counts, shapes, and the CSC loss and class memory checked by hand."""

from __future__ import annotations

import numpy as np
import pytest
import torch
import torch.nn.functional as F

from sasi_zoo.models import create_model, tiny_config
from sasi_zoo.models.backbones.base import count_parameters
from sasi_zoo.models.backbones.protogcn import ClassSpecificContrastiveLoss, MotionTopologyGCN


def _tiny(**kw):
    torch.manual_seed(0)
    return create_model("protogcn", **{**tiny_config("protogcn"), **kw})


@pytest.mark.parametrize(
    ("num_classes", "total", "inference"), [(60, 4_344_860, 4_184_604), (120, 4_367_960, None)]
)
def test_parameter_counts_match_official(num_classes, total, inference):
    model = create_model("protogcn", num_classes=num_classes)
    assert count_parameters(model) == total
    if inference is not None:
        assert count_parameters(model) - count_parameters(model.csc) == inference


def test_shapes_persons_and_timestamp_channel():
    model = _tiny().eval()
    x = torch.randn(2, 3, 16, 25, 1)
    features = model.forward_features(x)
    assert features.shape == (2, 1, model.feature_dim, 8, 25) and model.feature_dim == 32
    assert model(x).shape == (2, 60)
    two = _tiny(num_persons=2).eval()
    assert two.forward_features(torch.randn(2, 3, 16, 25, 2)).shape == (2, 2, 32, 8, 25)
    four = _tiny(in_channels=4).eval()
    assert four(torch.randn(3, 4, 16, 25, 1)).shape == (3, 60)
    with pytest.raises(ValueError, match="C=4"):
        four(torch.randn(3, 3, 16, 25, 1))


def test_losses_finite_with_gradients_and_weighted():
    model = _tiny(csc_weight=0.2).train()
    x, y = torch.randn(4, 3, 16, 25, 2), torch.tensor([0, 1, 2, 1])
    logits, losses = model.forward_train(x, y)
    assert set(losses) == {"ce", "csc"} and logits.shape == (4, 60)
    assert all(torch.isfinite(v) for v in losses.values())
    assert torch.allclose(losses["ce"], F.cross_entropy(logits, y))
    losses["csc"].backward()
    for p in (model.prn.query.weight, model.prn.post.weight, model.csc.fc.weight, model.blocks[-1].gcn.alpha):
        assert p.grad is not None and torch.isfinite(p.grad).all()
    assert model.fc.weight.grad is None  # the contrastive term does not touch the classifier
    weighted = _tiny(csc_weight=0.5).eval()  # eval: no PRN dropout, no memory update
    weighted.load_state_dict(model.state_dict())
    plain = model.eval().forward_train(x, y)[1]["csc"]
    assert torch.allclose(weighted.forward_train(x, y)[1]["csc"] / 0.5, plain / 0.2, atol=1e-5)


def test_forward_leaves_training_only_parameters_without_gradient():
    model = _tiny().train()
    model(torch.randn(2, 3, 16, 25, 1)).sum().backward()
    assert all(p.grad is None for p in [*model.prn.parameters(), *model.csc.parameters()])
    assert model.fc.weight.grad is not None and model.blocks[0].gcn.pre[0].weight.grad is not None


def test_random_graph_copied_into_every_block():
    model = _tiny()
    a0 = model.blocks[0].gcn.A
    assert a0.shape == (8, 25, 25)
    assert all(torch.equal(block.gcn.A, a0) for block in model.blocks)
    assert abs(a0.mean().item() - 0.04) < 0.005 and abs(a0.std().item() - 0.02) < 0.005


def test_csc_memory_update_and_loss_by_hand():
    csc = ClassSpecificContrastiveLoss(in_features=2, num_classes=3, hidden=2)
    with torch.no_grad():
        csc.fc.weight.copy_(torch.eye(2))
        csc.fc.bias.zero_()
    memory = np.array([[1.0, 0.0, -1.0], [0.0, 1.0, 1.0]])
    csc.class_memory.copy_(torch.tensor(memory))
    h = np.array([[1.0, 0.0], [0.0, 2.0], [3.0, 4.0]])
    y = torch.tensor([0, 0, 1])
    logits = torch.tensor([[5.0, 0, 0], [0, 5.0, 0], [0, 5.0, 0]])  # sample 1 is misclassified
    expected = memory.copy()
    expected[:, 0] = 0.9 * memory[:, 0] + 0.1 * h[0]  # class 0: only sample 0 is correct
    expected[:, 1] = 0.9 * memory[:, 1] + 0.1 * h[2]
    hn = h / np.linalg.norm(h, axis=1, keepdims=True)
    mn = expected / np.linalg.norm(expected, axis=0, keepdims=True)
    scores = hn @ mn / 0.125
    log_p = scores - np.log(np.exp(scores).sum(1, keepdims=True))
    golden = -log_p[np.arange(3), y.numpy()].mean()

    csc.eval()
    loss = csc(torch.tensor(h, dtype=torch.float32), y, logits)
    assert loss.item() == pytest.approx(golden, rel=1e-5)
    assert np.allclose(csc.class_memory.numpy(), memory)  # eval: the memory is not updated
    csc.train()
    assert csc(torch.tensor(h, dtype=torch.float32), y, logits).item() == pytest.approx(golden, rel=1e-5)
    assert np.allclose(csc.class_memory.numpy(), expected, atol=1e-6)
    assert "csc.class_memory" in _tiny().state_dict()


def test_motion_topology_gcn_matches_formula():
    torch.manual_seed(1)
    adjacency = torch.rand(8, 5, 5)
    gcn = MotionTopologyGCN(4, 16, adjacency).eval()
    with torch.no_grad():
        gcn.alpha.copy_(torch.tensor([0.5, 9, 9, 9, 9, 9, 9, 9.0]))  # only element 0 is used
        gcn.beta.copy_(torch.tensor([0.7, 9, 9, 9, 9, 9, 9, 9.0]))
    x = torch.randn(2, 4, 6, 5)
    out, graph = gcn(x)
    k, c = 8, 2
    pre = gcn.pre(x).reshape(2, k, c, 6, 5)
    x1 = gcn.conv1(x).reshape(2, k, c, 6, 5).mean(3)
    x2 = gcn.conv2(x).reshape(2, k, c, 6, 5).mean(3)
    inter = torch.stack(
        [torch.tanh(x1[..., i, None] - x2[..., None, j]) for i in range(5) for j in range(5)], -1
    ).reshape(2, k, c, 5, 5)
    dots = (x1[..., :, None] * x2[..., None, :]).sum(2)  # (N, K, V, W)
    intra = torch.exp(dots) / torch.exp(dots).sum(2, keepdim=True)  # softmax over the first joint index
    topo = adjacency[:, None] + 0.5 * inter + 0.7 * intra[:, :, None]
    agg = torch.einsum("nkctv,nkcvw->nkctw", pre, topo).reshape(2, 16, 6, 5)
    expected = torch.relu(gcn.bn(gcn.post(agg)) + gcn.down(x))
    assert torch.allclose(out, expected, atol=1e-5)
    assert torch.allclose(graph, (0.5 * inter + 0.7 * intra[:, :, None]).reshape(2, 16, 5, 5), atol=1e-6)


def test_csc_ignores_unlabelled_samples():
    torch.manual_seed(2)
    csc = ClassSpecificContrastiveLoss(in_features=4, num_classes=3).train()
    start = csc.class_memory.clone()
    r, logits = torch.randn(3, 4), torch.tensor([[5.0, 0, 0], [5.0, 0, 0], [0, 5.0, 0]])
    full = csc(r, torch.tensor([0, -100, 1]), logits)
    kept_memory = csc.class_memory.clone()
    csc.class_memory.copy_(start)
    reduced = csc(r[[0, 2]], torch.tensor([0, 1]), logits[[0, 2]])
    assert torch.allclose(full, reduced) and torch.allclose(kept_memory, csc.class_memory)
