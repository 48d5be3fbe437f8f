"""Every shipped checkpoint reproduces the top-1 its pretrained config (and card) records, on the synthetic
benchmark regenerated here from its seed: the weights, the data generator and the evaluation path all have
to be unchanged for this to pass."""

from __future__ import annotations

import pytest

import sasi_zoo
from sasi_zoo.data.synthetic import write_synthetic_babel
from sasi_zoo.hub.pretrained_cfgs import SHIPPED, SYNTHETIC, resolve_source
from sasi_zoo.hub.reproduce import evaluate_folder

SHIPPED_ON_SYNTHETIC = [cfg for cfg in SHIPPED if cfg.data == SYNTHETIC]


@pytest.fixture(scope="module")
def synthetic_root(tmp_path_factory):
    return write_synthetic_babel(tmp_path_factory.mktemp("synthetic"), num_sequences=3000, seed=0)


def test_every_shipped_tag_is_on_the_synthetic_benchmark_and_loads():
    assert SHIPPED_ON_SYNTHETIC == list(SHIPPED)
    for cfg in SHIPPED:
        model = sasi_zoo.create_model(cfg.id)
        assert not model.training and model.pretrained_cfg is cfg
        if cfg.num_parameters is not None and "inference" not in cfg.notes:
            assert sum(p.numel() for p in model.parameters()) == cfg.num_parameters


@pytest.mark.parametrize("cfg", SHIPPED_ON_SYNTHETIC, ids=lambda c: c.id)
def test_shipped_checkpoint_reproduces_its_recorded_results(cfg, synthetic_root, tmp_path):
    measured = evaluate_folder(resolve_source(cfg), synthetic_root, cache_dir=tmp_path / "cache")
    metric = "action_acc" if cfg.model == "fact" else "top1"
    assert set(measured) == set(cfg.results)
    for tag, recorded in cfg.results.items():
        assert 100 * measured[tag][metric] == pytest.approx(recorded, abs=0.01), tag


def test_checkpoints_verify_prints_one_line_per_number_and_fails_on_a_difference(monkeypatch, capsys):
    from sasi_zoo.cli import checkpoints
    from sasi_zoo.hub import pretrained_cfgs, reproduce

    cfg = pretrained_cfgs.PretrainedCfg(
        "ctrgcn", "fake", "/abs/fake", "r", SYNTHETIC, {"or25": 10.0, "or100": 50.0}
    )
    monkeypatch.setattr(pretrained_cfgs, "SHIPPED", (cfg,))
    measured = {"or25": {"top1": 0.1}, "or100": {"top1": 0.5}}
    monkeypatch.setattr(reproduce, "evaluate_folder", lambda folder, root: measured)
    assert checkpoints.main(["--verify", "somewhere"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) == 2 and all(line.endswith("ok") for line in lines) and "recorded  10.00" in lines[0]
    measured["or100"]["top1"] = 0.49
    assert checkpoints.main(["--verify", "somewhere"]) == 1
    assert capsys.readouterr().out.splitlines()[1].endswith("DIFFERENT")
