"""``python -m sasi_zoo bench``: the JSON schema, SASI/FACT rows, bf16 fallback, FLOP and memory counting
(never a timing)."""

from __future__ import annotations

import json

import pytest
import torch
from torch import nn

from sasi_zoo.bench import machine, measure, report
from sasi_zoo.bench.official import official_key
from sasi_zoo.bench.subjects import BuildOptions, Subject, build, count_segments, default_models, select
from sasi_zoo.cli import bench
from sasi_zoo.core.batch import IGNORE_INDEX

RECORD_KEYS = {"model", "frames", "batch", "latency_ms", "throughput", "gflops", "components", "ratios"}
TINY = [
    "--tiny",
    "--frames",
    "12",
    "--warmup",
    "0",
    "--repeats",
    "1",
    "--threads",
    "1",
    "--matmul-size",
    "128",
]


def _run(tmp_path, *extra: str) -> dict:
    out, md = tmp_path / "bench.json", tmp_path / "bench.md"
    assert bench.main([*TINY, "--json", str(out), "--markdown", str(md), *extra]) == 0
    assert "| model |" in md.read_text()
    return json.loads(out.read_text())


def test_bench_json_has_one_record_per_model_with_sasi_split_by_component(tmp_path):
    result = _run(tmp_path, "--models", "sasi_ctrgcn", "fact")
    rows = {r["model"]: r for r in result["records"]}
    assert set(rows) == {"ctrgcn", "sasi_ctrgcn", "fact"}  # the reference is always run
    for row in rows.values():
        assert RECORD_KEYS <= set(row) and row["frames"] == 12 and row["batch"] == 1
        assert row["latency_ms"] > 0 and row["gflops"] > 0 and row["peak_memory_mb"] > 0
    assert rows["ctrgcn"]["ratios"] == {"latency": 1.0, "throughput": 1.0, "gflops": 1.0, "peak_memory": 1.0}
    assert rows["sasi_ctrgcn"]["kind"] == "sasi" and rows["fact"]["kind"] == "segmenter"
    parts = rows["sasi_ctrgcn"]["components"]
    assert list(parts) == ["segmenter", "text lookup", "backbone", "fusion and head"]
    assert all(p["latency_ms"] > 0 for p in parts.values())
    # the pipeline runs FACT and a CTR-GCN: more FLOPs than the CTR-GCN alone
    assert rows["sasi_ctrgcn"]["gflops"] > rows["ctrgcn"]["gflops"]
    m = result["machine"]
    assert m["threads"] == 1 and m["torch"] == torch.__version__ and "flags" in m["cpu"]
    assert result["precisions"] == {"fp32": {"used": "fp32", "note": "fp32 requested"}}
    assert set(result["matmul_gflops"]) == {"fp32"} and rows["fact"]["precision_used"] == "fp32"
    assert rows["ctrgcn"]["segments"] is None and rows["fact"]["segments"] >= 1
    assert rows["sasi_ctrgcn"]["segments"] >= 1 and "Segments each segmenter predicts" in report.markdown(
        result
    )


def test_count_segments_counts_label_runs_in_the_observed_frames():
    labels = torch.tensor([[4, 4, 1, 1, 1, 4, IGNORE_INDEX, IGNORE_INDEX], [0] * 8])
    assert count_segments(labels) == 3  # the first sequence only; unobserved frames are not a segment
    assert count_segments(torch.full((1, 5), IGNORE_INDEX)) == 0


def test_untrained_subjects_are_built_from_a_fixed_seed():
    opts = BuildOptions(tiny=True)
    first, second = (build("fact", 12, 1, torch.device("cpu"), opts) for _ in range(2))
    torch.manual_seed(123)  # the global state before a build does not matter
    third = build("fact", 12, 1, torch.device("cpu"), opts)
    for a, b, c in zip(first.module.parameters(), second.module.parameters(), third.module.parameters()):
        assert torch.equal(a, b) and torch.equal(a, c)
    assert first.segments == second.segments


def test_bf16_falls_back_to_fp32_on_a_cpu_without_bf16_hardware(tmp_path, monkeypatch):
    monkeypatch.setattr(machine, "cpu_info", lambda: {"model": "test", "flags": ["avx2"], "cores": 1})
    result = _run(tmp_path, "--models", "ctrgcn", "--precision", "fp32", "bf16")
    assert result["precisions"]["bf16"]["used"] == "fp32"
    assert "falls back to fp32" in result["precisions"]["bf16"]["note"]
    assert [(r["precision"], r["precision_used"]) for r in result["records"]] == [
        ("fp32", "fp32"),
        ("bf16", "fp32"),
    ]
    assert all(r["ratios"]["latency"] == 1.0 for r in result["records"])  # each against its own precision


def test_bf16_runs_under_autocast_where_the_hardware_has_it(tmp_path, monkeypatch):
    monkeypatch.setattr(bench, "bf16_native", lambda device: (True, "test"))
    result = _run(tmp_path, "--models", "ctrgcn", "--precision", "bf16")
    assert result["precisions"]["bf16"] == {"used": "bf16", "note": "test"}
    assert set(result["matmul_gflops"]) == {"bf16"} and result["records"][0]["precision_used"] == "bf16"


@pytest.mark.parametrize("name", default_models())
def test_every_model_runs_under_bf16_autocast_in_eval_and_training(name):
    """What ``--precision bf16`` and ``bf16-mixed`` training run: SASI once failed there (a bf16 result
    written into a float32 buffer)."""
    subject = build(name, 24, 2, torch.device("cpu"), BuildOptions(tiny=True))
    for training in (False, True):
        subject.module.train(training)
        expect = subject.module(*subject.inputs)
        with torch.autocast("cpu", dtype=torch.bfloat16):
            out = subject.module(*subject.inputs)
        assert out.shape == expect.shape and torch.isfinite(out.float()).all(), (name, training)


def test_flops_and_peak_memory_of_a_linear_layer():
    net = nn.Linear(64, 32, bias=False)
    subject = Subject("linear", net.eval(), (torch.randn(4, 64),), "backbone")
    counts = measure.count(subject, torch.device("cpu"), bf16=False)
    assert counts["gflops"] == pytest.approx(2 * 4 * 64 * 32 / 1e9)
    # weight 64*32 + input 4*64 + output 4*32 float32 values
    assert counts["peak_memory_mb"] * 2**20 == pytest.approx(4 * (64 * 32 + 4 * 64 + 4 * 32))


def test_peak_storage_counts_live_allocations_only():
    with measure.PeakStorage([]) as peak:
        a = torch.ones(100)
        b = a * 2
        del a, b  # 800 bytes were live together
        c = torch.ones(50)
        view = c[:10]  # a view allocates nothing
    assert peak.peak == 800 and peak.current == 200 and view.numel() == 10


def test_selection_covers_sasi_and_segmenters_and_rejects_unknown_patterns():
    chosen = select(None)
    assert {"ctrgcn", "sasi_ctrgcn", "fact", "framewise", "protogcn"} <= set(chosen)
    assert "sasi" not in chosen  # the alias of sasi_ctrgcn is not run twice
    with pytest.raises(SystemExit, match="no registered model matches"):
        select(["nonexistent*"])


@pytest.mark.parametrize(
    ("ours", "official"),
    [
        ("data_bn.weight", "data_bn.weight"),
        ("blocks.0.gcn.convs.2.conv4.bias", "l1.gcn1.convs.2.conv4.bias"),
        ("blocks.4.gcn.down.1.running_mean", "l5.gcn1.down.1.running_mean"),
        ("blocks.4.residual.0.weight", "l5.residual.conv.weight"),
        ("blocks.9.tcn.branches.1.3.weight", "l10.tcn1.branches.1.3.conv.weight"),
        ("blocks.9.tcn.branches.0.4.bias", "l10.tcn1.branches.0.3.bn.bias"),
        ("blocks.9.tcn.branches.2.4.bias", "l10.tcn1.branches.2.4.bias"),
    ],
)
def test_official_ctrgcn_key_mapping(ours, official):
    assert official_key(ours) == official


def test_a_saved_sasi_folder_is_benched_as_a_pipeline_with_its_components(tmp_path):
    import sasi_zoo
    from sasi_zoo.bench.subjects import BuildOptions, build

    subject = build("sasi_ctrgcn", 12, 1, torch.device("cpu"), BuildOptions(tiny=True))
    folder = sasi_zoo.save_pretrained(subject.module, tmp_path / "sasi")
    result = _run(tmp_path, "--models", "ctrgcn", "--from-pretrained", str(folder))
    row = next(r for r in result["records"] if r["model"] == str(folder))
    assert row["kind"] == "sasi" and len(row["components"]) == 4 and row["gflops"] > 0


def test_parameters_are_counted_although_the_bench_freezes_them(tmp_path):
    from sasi_zoo import create_model
    from sasi_zoo.models import tiny_config
    from sasi_zoo.models.backbones.base import count_parameters

    result = _run(tmp_path, "--models", "ctrgcn")
    expected = count_parameters(create_model("ctrgcn", **tiny_config("ctrgcn")))  # trainable, not frozen
    assert result["records"][0]["params"] == expected > 0


def test_bench_reports_the_streaming_update_rate_of_sasi_and_the_reference(tmp_path):
    result = _run(tmp_path, "--models", "sasi_ctrgcn", "--stream-rate", "10", "--stream-seconds", "1")
    rows = {r["model"]: r for r in result["stream"]}
    assert set(rows) == {"ctrgcn", "sasi_ctrgcn"}
    for row in rows.values():
        # 1 s of 30-fps motion at 10 updates per second of stream: 10 updates, each a real model run
        assert row["updates"] == 10 and row["rate"] == 10 and row["stream_s"] == 1.0
        assert row["updates_per_s"] > 0 and row["realtime_factor"] == pytest.approx(row["updates_per_s"] / 10)


def test_segmenter_frames_run_sasis_segmenter_on_fewer_frames(tmp_path):
    full = _run(tmp_path, "--models", "sasi_ctrgcn")
    fewer = _run(tmp_path, "--models", "sasi_ctrgcn", "--segmenter-frames", "6")
    sasi = {r["model"]: r for r in full["records"]}["sasi_ctrgcn"]
    sasi_fewer = {r["model"]: r for r in fewer["records"]}["sasi_ctrgcn"]
    assert fewer["segmenter_frames"] == 6 and full["segmenter_frames"] is None
    assert sasi_fewer["frames"] == sasi["frames"] == 12  # the backbone still sees T = 12
    assert sasi_fewer["gflops"] < sasi["gflops"]  # FACT's work scales with its frames
