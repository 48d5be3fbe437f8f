"""``python -m sasi_zoo bench``: models measured side by side, results as JSON (no timing asserted)."""

from __future__ import annotations

import json

import pytest

from sasi_zoo.cli import bench


def test_bench_writes_every_model_with_ratios_to_the_reference(tmp_path):
    out = tmp_path / "bench.json"
    rc = bench.main(["--models", "ctrgcn", "stgcn", "--frames", "16", "--repeats", "2", "--out", str(out)])
    assert rc == 0
    result = json.loads(out.read_text())
    assert result["reference"] == "ctrgcn" and set(result["models"]) == {"ctrgcn", "stgcn"}
    assert result["models"]["ctrgcn"]["ratio"] == 1.0
    assert result["models"]["stgcn"]["params"] == 3_098_832
    for row in result["models"].values():
        assert len(row["times_ms"]) == 2 and row["frames"] == 16


def test_bench_default_selection_is_every_backbone():
    selected = bench._select(None)
    assert "ctrgcn" in selected and "protogcn" in selected
    assert not any(name.startswith(("sasi", "fact", "framewise")) for name in selected)


def test_bench_unknown_model_is_an_error_in_words():
    with pytest.raises(SystemExit, match="no registered model matches"):
        bench._select(["nonexistent*"])
