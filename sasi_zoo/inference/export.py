"""Traceable inference graphs for ``python -m sasi_zoo export`` (ONNX and ``torch.export``).

* A plain network (a backbone, GAP): ``x (N, C, T, V, M) -> logits``, the batch dimension dynamic.
* SASI (:class:`ExportableSASI`): the whole path of ``SASIPipeline.forward`` for **one** sequence, segmenter,
  text table, backbone, fusion and head: ``x_observed (1, C, L, V, M) -> (logits, sub_labels, sub_mask)``,
  with ``L`` (the observed frames, ``valid_len``) a dynamic dimension in ``[2, num_frames]``. The graph pads
  the prefix with zeros to ``num_frames`` for the backbone (what the ``pad`` policy feeds it; under
  ``resample`` ``L = num_frames``) and runs the segmenter on the prefix itself, as ``segment_prefix`` does.

The eager code is not traceable as is; the graph computes the same values with fixed-shape ops:

* the segmenter's per-sequence Python loop over ``valid_len`` becomes the batch-of-one prefix (the input
  *is* the observed prefix, so no data-dependent crop is needed);
* FACT's ``keep``-mask indexing of the action tokens (``token_p[keep]``, ``a2f_attn[:, keep]``) becomes an
  argmax over attention with dropped tokens masked to ``-inf`` and a ``where`` on "no token kept";
* ``torch.unique_consecutive`` + dropping ``"none"`` + keeping the first ``max_sub_actions`` becomes run
  starts, a cumulative sum as slot index and a scatter into ``max_sub_actions + 1`` slots (the last one a
  sink for the overflow);
* ``MLP_1``'s masked-row indexing (``out[mask] = net(t_sub[mask])``) becomes the MLP on every slot times
  the mask (the same in eval mode, where batch norm uses its running statistics; :class:`DenseSlotMLP`);
* SASI's ``fill_empty`` Python branch becomes a mask update; the text encoder is replaced by its cached
  table of the whole vocabulary (``LabelEmbedder.table``, a buffer of the graph).

Matching (Hungarian) is a training-only step and is not part of inference. FACT's TDU update block
(``"U"`` in ``blocks``, the default recipe's last block) pools frames into a data-dependent number of
segments before a bidirectional GRU; :class:`ExportableTDU` keeps one row per frame instead (segment ``s`` in
row ``s``, the rows after the last segment padding): the forward GRU reads the rows in order, the backward GRU
reads the segments reversed (a permutation that leaves the padding in place), and the tokens' attention over
segments masks the padding, so every output equals the block's. SASI with ``text_features="tokens"`` is not
exportable (not tried) and says so.
"""

from __future__ import annotations

import copy
import io
import json
from pathlib import Path

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from sasi_zoo.core.batch import NONE_INDEX
from sasi_zoo.core.io import atomic_write_bytes
from sasi_zoo.inference.recognizer import module_device
from sasi_zoo.models.fusion.mlp import SubActionMLP
from sasi_zoo.models.sasi_pipeline import SASIPipeline, nearest_frames, resampled_length
from sasi_zoo.models.segmenters.fact_blocks import BlockOut, UpdateBlockTDU
from sasi_zoo.models.segmenters.fact_layers import add_pos, process_feature


def sub_action_slots(frame_labels: Tensor, max_sub_actions: int) -> tuple[Tensor, Tensor]:
    """Traceable ``predict_sub_actions`` slots of one sequence's frame labels ``(L,)``: ``(K,)`` labels
    (the runs in order, "none" runs dropped, the first ``K`` kept, padded with ``NONE_INDEX``) and mask."""
    k = max_sub_actions
    change = torch.cat([frame_labels.new_ones(1, dtype=torch.bool), frame_labels[1:] != frame_labels[:-1]])
    start = change & (frame_labels != NONE_INDEX)
    slot = start.long().cumsum(0) - 1
    kept = start & (slot < k)
    target = torch.where(kept, slot, torch.full_like(slot, k))
    values = torch.where(kept, frame_labels, torch.full_like(frame_labels, NONE_INDEX))
    slots = frame_labels.new_full((k + 1,), NONE_INDEX).scatter(0, target, values)[:k]
    mask = torch.arange(k, device=frame_labels.device) < start.long().sum().clamp(max=k)
    return slots, mask


def fact_probs(fact: nn.Module, outs: list) -> Tensor:
    """``FACT._probs`` without data-dependent indexing (module docstring)."""
    last = outs[-1]
    c = fact.num_sub_actions
    frame_p = last.frame_clogit.softmax(-1)
    if last.a2f_attn is None:
        return frame_p
    keep = last.action_clogit.argmax(-1) != c
    token_p = last.action_clogit[:, :c].softmax(-1)
    chosen = last.a2f_attn.masked_fill(~keep, float("-inf")).argmax(-1)
    mixed = (1.0 - fact.frame_weight) * token_p[chosen] + fact.frame_weight * frame_p
    return torch.where(keep.any(), mixed, frame_p)


def _one_direction(gru: nn.GRU, suffix: str) -> nn.GRU:
    """One direction (``""`` or ``"_reverse"``) of a one-layer bidirectional GRU as a GRU of its own."""
    out = nn.GRU(gru.input_size, gru.hidden_size, num_layers=1, batch_first=True)
    with torch.no_grad():
        for name in ("weight_ih_l0", "weight_hh_l0", "bias_ih_l0", "bias_hh_l0"):
            getattr(out, name).copy_(getattr(gru, name + suffix))
    return out.to(gru.weight_ih_l0.device)


class ExportableTDU(nn.Module):
    """:class:`~sasi_zoo.models.segmenters.fact_blocks.UpdateBlockTDU` in fixed-shape ops (module
    docstring): the same outputs, with one segment row per frame."""

    def __init__(self, block: UpdateBlockTDU) -> None:
        super().__init__()
        self.cfg = block.cfg
        self.gru_forward, self.gru_backward = (
            _one_direction(block.seg_gru, ""),
            _one_direction(block.seg_gru, "_reverse"),
        )
        self.seg_out, self.f2a, self.action_branch = block.seg_out, block.f2a, block.action_branch
        self.a2f, self.fuse, self.frame_branch = block.a2f, block.fuse, block.frame_branch

    def forward(self, prev: BlockOut, query: Tensor) -> BlockOut:
        c, feat = self.cfg.num_classes, prev.frame_feat
        labels = feat[:, -c:].argmax(-1)
        change = torch.cat([labels.new_ones(1, dtype=torch.bool), labels[1:] != labels[:-1]])
        seg_id = change.long().cumsum(0) - 1
        length = labels.shape[0]
        sums = feat.new_zeros(length, feat.shape[1]).index_add(0, seg_id, feat)
        counts = feat.new_zeros(length).index_add(0, seg_id, feat.new_ones(length)).clamp_min(1)
        means = sums / counts[:, None]
        row = torch.arange(length, device=feat.device)
        valid = row < seg_id[-1:] + 1  # the rows that hold a segment
        reverse = torch.where(valid, seg_id[-1:] - row, row)  # segments reversed, padding in place
        forward_h = self.gru_forward(means[None])[0][0]
        backward_h = self.gru_backward(means[reverse][None])[0][0][reverse]
        seg_feat, seg_clogit = process_feature(
            self.seg_out(torch.relu(torch.cat([forward_h, backward_h], -1))), c
        )
        f2a = self.f2a  # X2YMap with the padding rows masked out of the softmax over segments
        f2a_logit = f2a.q(add_pos(prev.action_feat, query)) @ f2a.k(seg_feat).t() * f2a.scale
        f2a_logit = f2a_logit.masked_fill(~valid[None], float("-inf"))
        a = f2a.out(torch.cat([prev.action_feat, f2a_logit.softmax(-1) @ f2a.v(seg_feat)], dim=-1))
        action_feat, action_clogit = process_feature(self.action_branch(a, query), c + 1)
        s, a2f_logit, a2f_attn = self.a2f(action_feat, seg_feat, query, None)
        f = self.fuse(torch.cat([s[seg_id], feat], dim=-1))
        frame_feat, frame_clogit = process_feature(self.frame_branch(f), c)
        actions = (action_feat, action_clogit, a2f_logit, f2a_logit, a2f_attn[seg_id])
        return BlockOut(frame_feat, frame_clogit, *actions, seg_id, seg_clogit)


def exportable_segmenter(segmenter: nn.Module) -> nn.Module:
    """``segmenter`` (a copy the caller owns) with its TDU blocks replaced by :class:`ExportableTDU`."""
    blocks = getattr(segmenter, "blocks", None)
    if blocks is not None:
        for i, block in enumerate(blocks):
            if isinstance(block, UpdateBlockTDU):
                blocks[i] = ExportableTDU(block).eval()
    return segmenter


class DenseSlotMLP(nn.Module):
    """Eval-mode ``SubActionMLP`` on every slot, masked afterwards (no data-dependent row selection)."""

    def __init__(self, mlp: SubActionMLP) -> None:
        super().__init__()
        self.net = mlp.net

    def forward(self, t_sub: Tensor, sub_mask: Tensor) -> Tensor:
        out = self.net(t_sub.flatten(0, 1)).unflatten(0, t_sub.shape[:2])
        return out * sub_mask.unsqueeze(-1).to(out.dtype)


class ExportableSASI(nn.Module):
    """``SASIPipeline`` for one observed prefix, in fixed-shape ops (module docstring)."""

    def __init__(self, pipeline: SASIPipeline, num_frames: int) -> None:
        super().__init__()
        if getattr(pipeline.sasi, "text_features", "pooled") != "pooled":
            raise NotImplementedError("export supports SASI with text_features='pooled' only (not 'tokens')")
        pipeline = copy.deepcopy(pipeline).eval()  # the traced copy gets the dense MLP_1, not the caller's
        fusion = pipeline.sasi.fusion
        if isinstance(getattr(fusion, "mlp1", None), SubActionMLP):
            fusion.mlp1 = DenseSlotMLP(fusion.mlp1)
        self.sasi, self.segmenter = pipeline.sasi, exportable_segmenter(pipeline.segmenter)
        self.num_frames, self.segmenter_frames = num_frames, pipeline.segmenter_frames
        self.max_sub_actions = int(pipeline.segmenter.max_sub_actions)
        self.register_buffer("text_table", pipeline.sasi.labels.table().detach().clone())

    def segmenter_input(self, x_obs: Tensor, x: Tensor) -> Tensor:
        nf, t = self.segmenter_frames, self.num_frames
        if not nf or nf == t:
            return x_obs
        idx = nearest_frames(t, nf, x.device)
        return x[:, :, idx][:, :, : resampled_length(x_obs.shape[2], t, nf)]

    def frame_labels(self, x_seg: Tensor) -> Tensor:
        seg = self.segmenter
        enc = seg.encoder
        f = enc.net(enc.norm(enc.frame_features(x_seg)[0]))
        out = seg._run(f)
        probs = fact_probs(seg, out) if hasattr(seg, "blocks_kind") else seg._probs(out)
        return probs.argmax(-1)

    def forward(self, x_obs: Tensor) -> tuple[Tensor, Tensor, Tensor]:
        x = F.pad(x_obs, (0, 0, 0, 0, 0, self.num_frames - x_obs.shape[2]))
        slots, mask = sub_action_slots(
            self.frame_labels(self.segmenter_input(x_obs, x)), self.max_sub_actions
        )
        sub_labels, sub_mask = slots[None], mask[None]
        filled = sub_mask | ((torch.arange(sub_mask.shape[1], device=x.device) == 0) & ~sub_mask.any(1, True))
        logits, _ = self.sasi.classify(self.sasi.skeleton_tokens(x), self.text_table[sub_labels], filled)
        return logits, sub_labels, sub_mask


def export_module(
    model: nn.Module, num_frames: int
) -> tuple[nn.Module, tuple[Tensor, ...], tuple, list, list]:
    """The module to trace, example inputs, dynamic shapes, and the input and output names."""
    device = module_device(model)
    c = int(getattr(model, "in_channels", 0) or 0)
    if isinstance(model, SASIPipeline):
        c = int(model.sasi.backbone.in_channels)
        wrapper = ExportableSASI(model, num_frames).eval()
        v, m = model.sasi.backbone.num_joints, model.sasi.backbone.num_persons
        x = torch.randn(1, c, max(2, (3 * num_frames) // 4), v, m, device=device)
        frames = torch.export.Dim("frames", min=2, max=num_frames)
        return (
            wrapper,
            (x,),
            ({2: frames},),
            ["x_observed"],
            ["logits", "sub_labels", "sub_mask"],
        )
    if hasattr(model, "predict_sub_actions"):
        raise NotImplementedError("export a SASI pipeline or a recognition network; segmenters alone are not")
    (x,) = model.example_inputs(2, num_frames)
    batch = torch.export.Dim("batch", min=1, max=1024)
    return model.eval(), (x.to(device),), ({0: batch},), ["x"], ["logits"]


def metadata(model: nn.Module, num_frames: int, inputs: list[str], outputs: list[str]) -> dict[str, str]:
    """What a user of the exported file needs besides the graph (JSON strings)."""
    from sasi_zoo import __version__

    return {
        "sasi_zoo_version": __version__,
        "architecture": str(getattr(model, "model_name", type(model).__name__)),
        "num_frames": str(num_frames),
        "inputs": json.dumps(inputs),
        "outputs": json.dumps(outputs),
        "preprocessing": json.dumps(getattr(model, "preprocessing", None)),
        "label_maps": json.dumps(getattr(model, "label_maps", None)),
    }


def eager_outputs(model: nn.Module, x: Tensor, num_frames: int) -> list[Tensor]:
    """The eager module on an export input (SASI: the observed prefix, padded to ``num_frames``)."""
    with torch.inference_mode():
        if isinstance(model, SASIPipeline):
            padded = F.pad(x, (0, 0, 0, 0, 0, num_frames - x.shape[2]))
            out = model.forward_with_details(padded, torch.tensor([x.shape[2]], device=x.device))
            return [out["logits"], out["sub_labels"], out["sub_mask"]]
        return [model(x)]


def export_onnx(model: nn.Module, out: str | Path, num_frames: int, optimize: bool = True) -> Path:
    """Write ``model``'s inference graph (see the module docstring) as an ONNX file, metadata included."""
    import onnx

    wrapper, args, dynamic, inputs, outputs = export_module(model, num_frames)
    with torch.no_grad():
        program = torch.onnx.export(
            wrapper, args, dynamo=True, dynamic_shapes=dynamic, input_names=inputs, output_names=outputs,
            optimize=optimize, external_data=False,
        )  # fmt: skip
    proto = program.model_proto
    onnx.helper.set_model_props(proto, metadata(model, num_frames, inputs, outputs))
    return atomic_write_bytes(out, proto.SerializeToString())


def export_torch(model: nn.Module, out: str | Path, num_frames: int) -> Path:
    """Write a ``torch.export`` program (``torch.export.load``), metadata in ``extra_files``."""
    wrapper, args, dynamic, inputs, outputs = export_module(model, num_frames)
    with torch.no_grad():
        program = torch.export.export(wrapper, args, dynamic_shapes=dynamic)
    buffer = io.BytesIO()
    extra = {"sasi_zoo.json": json.dumps(metadata(model, num_frames, inputs, outputs))}
    torch.export.save(program, buffer, extra_files=extra)
    return atomic_write_bytes(out, buffer.getvalue())


def check_onnx(model: nn.Module, path: str | Path, num_frames: int, sizes: list[int]) -> float:
    """Largest absolute logit difference between onnxruntime and the eager module over random inputs of
    each dynamic size in ``sizes`` (SASI: observed frames, else batch size); sub-actions must be equal."""
    import onnxruntime as ort

    session = ort.InferenceSession(str(path), providers=["CPUExecutionProvider"])
    _, args, _, inputs, _ = export_module(model, num_frames)
    worst = 0.0
    g = torch.Generator().manual_seed(0)
    for size in sizes:
        shape = list(args[0].shape)
        shape[2 if isinstance(model, SASIPipeline) else 0] = size
        x = torch.randn(shape, generator=g).to(args[0].device)
        got = session.run(None, {inputs[0]: x.cpu().numpy()})
        ref = eager_outputs(model, x, num_frames)
        worst = max(worst, float((torch.from_numpy(got[0]) - ref[0].cpu()).abs().max()))
        for a, b in zip(got[1:], ref[1:]):
            if not (torch.from_numpy(a) == b.cpu()).all():
                raise AssertionError(f"{path}: exported sub-actions differ from the eager model ({size})")
    return worst
