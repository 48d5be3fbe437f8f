"""``python -m sasi_zoo export``: ONNX (run in onnxruntime) and ``torch.export`` of the inference path."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch
import torch.nn.functional as F

import sasi_zoo
from sasi_zoo.core.batch import NONE_INDEX
from sasi_zoo.inference.export import (
    ExportableSASI,
    ExportableTDU,
    check_onnx,
    export_onnx,
    fact_probs,
    sub_action_slots,
)
from sasi_zoo.models.registry import create_model, tiny_config
from sasi_zoo.models.sasi_pipeline import SASIPipeline

onnx = pytest.importorskip("onnx")
ort = pytest.importorskip("onnxruntime")
T = 16
PRE = {"num_frames": T, "use_timestamp": True, "or_policy": "pad", "fps": 30, "layout": "ntu25"}


def tiny_sasi(segmenter_frames: int | None = None, blocks: str = "iu") -> SASIPipeline:
    torch.manual_seed(0)
    sasi = create_model("sasi_ctrgcn", **{**tiny_config("sasi_ctrgcn"), "in_channels": 4})
    seg = create_model("fact", **{**tiny_config("fact"), "num_sub_actions": 6, "blocks": blocks})
    pipe = SASIPipeline(sasi, seg, segmenter_frames).eval()
    pipe.preprocessing, pipe.label_maps = PRE, None
    return pipe


def tiny_ctrgcn() -> torch.nn.Module:
    torch.manual_seed(0)
    net = create_model("ctrgcn", **{**tiny_config("ctrgcn"), "in_channels": 4}).eval()
    net.preprocessing, net.label_maps = PRE, {"actions": [f"a{i}" for i in range(net.fc.out_features)]}
    return net


def test_sub_action_slots_match_predict_sub_actions_golden():
    labels = torch.tensor([0, 2, 2, 0, 2, 3, 3, 1, 4, 5, 5])  # runs 2, 2, 3, 1, 4, 5 ("none" runs dropped)
    slots, mask = sub_action_slots(labels, 4)
    assert slots.tolist() == [2, 2, 3, 1] and mask.tolist() == [True] * 4
    slots, mask = sub_action_slots(torch.tensor([0, 0, 3]), 3)
    assert slots.tolist() == [3, NONE_INDEX, NONE_INDEX] and mask.tolist() == [True, False, False]
    slots, mask = sub_action_slots(torch.zeros(5, dtype=torch.long), 2)
    assert slots.tolist() == [0, 0] and not mask.any()


def test_traceable_fact_probs_equal_fact_inference():
    seg = tiny_sasi().segmenter
    g = torch.Generator().manual_seed(1)
    for length in (3, 9, 16):
        x = torch.randn(1, 4, length, 25, 1, generator=g)
        with torch.no_grad():
            f = seg.encoder(x, torch.tensor([length]))[0]
            outs = seg._run(f)
            assert torch.equal(fact_probs(seg, outs), seg._probs(outs))
            outs[-1].action_clogit[:, -1] = 1e3  # every token "null": the frame branch alone
            assert torch.equal(fact_probs(seg, outs), seg._probs(outs))


@pytest.mark.parametrize(("segmenter_frames", "blocks"), [(None, "iu"), (8, "iu"), (None, "iuU"), (8, "iuU")])
def test_exportable_sasi_is_the_pipeline_in_eager_mode(segmenter_frames, blocks):
    pipe = tiny_sasi(segmenter_frames, blocks)
    wrapper = ExportableSASI(pipe, T)
    g = torch.Generator().manual_seed(2)
    with torch.no_grad():
        for length in (2, 7, 16):
            x = torch.randn(1, 4, length, 25, 1, generator=g)
            ref = pipe.forward_with_details(F.pad(x, (0, 0, 0, 0, 0, T - length)), torch.tensor([length]))
            logits, sub_labels, sub_mask = wrapper(x)
            torch.testing.assert_close(logits, ref["logits"], rtol=0, atol=1e-6)
            assert torch.equal(sub_labels, ref["sub_labels"]) and torch.equal(sub_mask, ref["sub_mask"])


def test_exportable_tdu_block_gives_the_blocks_outputs_on_many_and_one_segment():
    seg = create_model("fact", **{**tiny_config("fact"), "num_sub_actions": 6, "blocks": "iuU"}).eval()
    tdu = seg.blocks[-1]
    exportable = ExportableTDU(tdu).eval()
    g = torch.Generator().manual_seed(3)
    with torch.no_grad():
        for length in (1, 9, 40):
            prev = seg.blocks[1](
                seg.blocks[0](
                    torch.randn(length, seg.blocks[0].frame_branch.in_map.in_channels, generator=g),
                    seg.action_query,
                ),
                seg.action_query,
            )
            for frame_feat in (
                prev.frame_feat,
                prev.frame_feat.clone().index_fill_(1, torch.tensor([prev.frame_feat.shape[1] - 1]), 1e3),
            ):
                prev.frame_feat = frame_feat  # random labels (many segments), then one class on every frame
                ref, got = tdu(prev, seg.action_query), exportable(prev, seg.action_query)
                for name in ("frame_feat", "frame_clogit", "action_feat", "action_clogit", "a2f_attn"):
                    torch.testing.assert_close(getattr(got, name), getattr(ref, name), rtol=0, atol=1e-6)
                assert torch.equal(got.seg_id, ref.seg_id)


def test_sasi_onnx_via_the_cli_matches_eager_in_onnxruntime(tmp_path, monkeypatch, capsys):
    from sasi_zoo.cli import export

    pipe = tiny_sasi(blocks="iuU")  # the default recipe's blocks: the last one is a TDU
    monkeypatch.setattr(sasi_zoo, "from_pretrained", lambda source, **kw: pipe)
    out = tmp_path / "sasi.onnx"
    assert export.main(["tiny", "--out", str(out), "--no-optimize"]) == 0
    assert "onnxruntime vs eager" in capsys.readouterr().out
    model = onnx.load(str(out))
    props = {p.key: p.value for p in model.metadata_props}
    assert json.loads(props["preprocessing"]) == PRE and json.loads(props["outputs"])[0] == "logits"
    session = ort.InferenceSession(str(out), providers=["CPUExecutionProvider"])
    x = torch.randn(1, 4, 11, 25, 1)
    logits, sub_labels, _ = session.run(None, {"x_observed": x.numpy()})
    with torch.no_grad():
        ref = pipe.forward_with_details(F.pad(x, (0, 0, 0, 0, 0, T - 11)), torch.tensor([11]))
    np.testing.assert_allclose(logits, ref["logits"].numpy(), rtol=0, atol=1e-4)
    np.testing.assert_array_equal(sub_labels, ref["sub_labels"].numpy())


def test_ctrgcn_onnx_and_torch_export(tmp_path, monkeypatch):
    from sasi_zoo.cli import export

    net = tiny_ctrgcn()
    path = export_onnx(net, tmp_path / "ctrgcn.onnx", T, optimize=False)
    assert check_onnx(net, path, T, [1, 3]) < 1e-4
    monkeypatch.setattr(sasi_zoo, "from_pretrained", lambda source, **kw: net)
    out = tmp_path / "ctrgcn.pt2"
    assert export.main(["tiny", "--format", "torch-export", "--out", str(out)]) == 0
    extra = {"sasi_zoo.json": ""}
    program = torch.export.load(str(out), extra_files=extra)
    assert json.loads(extra["sasi_zoo.json"])["architecture"] == "ctrgcn"
    x = torch.randn(3, 4, T, 25, 1)
    with torch.no_grad():
        torch.testing.assert_close(program.module()(x), net(x), rtol=0, atol=1e-5)
