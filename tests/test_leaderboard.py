"""The leaderboard: the plan of every suite, the budgets, the tables, and the smoke budget end to end."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest
import torch
import yaml

from sasi_zoo.cli.leaderboard import main as leaderboard
from sasi_zoo.leaderboard.budgets import BUDGETS, CPU_SCALE, apply_budget
from sasi_zoo.leaderboard.report import Cell, Collector, compare, findings, table1, table3
from sasi_zoo.leaderboard.runner import DONE, Runner
from sasi_zoo.leaderboard.suites import TABLE1_MODELS, Run, plan, recognition_run
from sasi_zoo.models.registry import create_model

REPO = Path(__file__).resolve().parents[1]


def _recipe(path: str) -> dict:
    return yaml.safe_load((REPO / path).read_text())


def test_plan_of_all_suites_has_each_run_once_and_dependencies_first() -> None:
    runs = plan(["all"], [0])
    names = [r.name for r in runs]
    assert len(names) == len(set(names))
    # Table I: 14 models x (3 each-OR + 100 % + cuts) + the ground-truth reference; 4 FACT runs (Table II);
    # Table III: 4 simulated accuracies (100 % is the reference's run); Table IV: 5 fusions besides Table
    # I's; Table V: 2; Fig. 4: 3 maps
    assert len(runs) == 14 * 5 + 1 + 4 + 4 + 5 + 2 + 3
    assert not any(n.startswith("segacc_100/") for n in names)
    position = {n: i for i, n in enumerate(names)}
    for run in runs:
        assert all(position[need] < position[run.name] for need in run.needs), run.name
        assert (REPO / run.recipe).is_file(), run.recipe
    # SASI trained on OR 25 % uses the FACT trained on OR 25 %; "cuts" and 100 % use the 100 % segmenter
    by_name = {r.name: r for r in runs}
    assert by_name["sasi_ctrgcn/or25/seed0"].needs == ("fact/or25/seed0",)
    assert by_name["sasi_blockgcn/cuts/seed0"].needs == ("fact/or100/seed0",)
    assert by_name["ctrgcn/or100/seed0"].needs == ()


def test_core_seeds_add_seeds_to_the_ctrgcn_and_sasi_ctrgcn_rows_only() -> None:
    runs = plan(["table1"], [0], core_seeds=[0, 1, 2])
    seeds_of = {}
    for run in runs:
        seeds_of.setdefault(run.row, set()).add(run.seed)
    assert seeds_of["ctrgcn/or100"] == {0, 1, 2}
    assert seeds_of["sasi_ctrgcn/or25"] == {0, 1, 2}
    assert seeds_of["fact/or25"] == {0, 1, 2}  # each SASI seed gets the segmenter of its seed
    assert seeds_of["stgcn/or100"] == {0}


def test_cpu_budget_scales_the_schedule_and_the_network_and_keeps_the_rest() -> None:
    recipe = _recipe("recipes/ctrgcn.yaml")
    (run,) = recognition_run("ctrgcn", "or100", seed=3)
    config = apply_budget(recipe, run, BUDGETS["cpu"], "/data/x")
    init = config["model"]["init_args"]
    epochs = BUDGETS["cpu"].epochs
    factor = epochs / recipe["trainer"]["max_epochs"]
    assert config["trainer"]["max_epochs"] == epochs
    assert init["milestones"] == [round(m * factor) for m in recipe["model"]["init_args"]["milestones"]]
    assert init["model_args"]["base_channels"] == 16
    assert init["lr"] == recipe["model"]["init_args"]["lr"]  # the recipe's hyper-parameters are kept
    assert config["data"]["init_args"]["root"] == "/data/x"
    assert config["data"]["init_args"]["num_frames"] == BUDGETS["cpu"].frames
    assert config["seed_everything"] == 3
    # the paper budget changes nothing but the data root and the seed
    paper = apply_budget(recipe, run, BUDGETS["paper"], "/data/x")
    assert paper["model"] == recipe["model"] and paper["trainer"] == recipe["trainer"]


@pytest.mark.parametrize("model", TABLE1_MODELS)
def test_cpu_budget_clips_gradients_of_infogcnpp_only(model: str) -> None:
    # InfoGCN++ diverges at the cpu scale without the clipping of its official schedule; no other row clips
    run = recognition_run(model, "or50", seed=0)[-1]  # the recognizer, not the segmenter it needs
    config = apply_budget(_recipe(run.recipe), run, BUDGETS["cpu"], "/d")
    assert config["trainer"].get("gradient_clip_val") == (1.0 if model == "infogcnpp" else None)


def test_cpu_budget_gives_sasi_the_offline_pretrained_text_encoder_and_cuts_their_ratio() -> None:
    seg, run = recognition_run("sasi_ctrgcn", "cuts", seed=0)
    config = apply_budget(_recipe(run.recipe), run, BUDGETS["cpu"], "/d")
    args = config["model"]["init_args"]
    assert args["model_args"]["text_encoder"] == "sbert"
    assert args["model_args"]["backbone_args"]["base_channels"] == CPU_SCALE["ctrgcn"]["base_channels"]
    assert args["train_min_ratio"] == 0.2
    fact = apply_budget(_recipe(seg.recipe), seg, BUDGETS["cpu"], "/d")
    assert fact["model"]["init_args"]["model_args"]["hid_dim"] == 256


@pytest.mark.parametrize("model", [m for m in TABLE1_MODELS if m in CPU_SCALE])
def test_every_backbone_builds_and_runs_at_the_cpu_scale(model: str) -> None:
    net = create_model(model, num_classes=5, in_channels=4, **CPU_SCALE[model])
    x = torch.randn(2, 4, BUDGETS["cpu"].frames, 25, 1)
    assert net(x).shape == (2, 5)


def test_cells_are_the_mean_and_sd_over_seeds_in_percent() -> None:
    cell = Cell([0.5, 0.6, 0.7])
    assert cell.mean == pytest.approx(60.0)
    assert cell.sd == pytest.approx(10.0)
    assert cell.text() == "60.00 ± 10.00"
    assert Cell().text() == "-"


def _fake_done(runner: Runner, run: Run, metrics: dict[str, dict[str, float]]) -> None:
    folder = runner.folder(run) / "version_0"
    folder.mkdir(parents=True)
    (folder / "test_results.json").write_text(json.dumps({"metrics": metrics, "num_parameters": 1234}))
    (runner.folder(run) / DONE).write_text(json.dumps({"run": run.name}))


def test_tables_put_our_numbers_beside_the_papers(tmp_path: Path) -> None:
    runs = plan(["table1", "table3"], [0, 1])
    runner = Runner(runs, BUDGETS["cpu"], "/d", tmp_path)
    by_name = {r.name: r for r in runs}
    _fake_done(runner, by_name["ctrgcn/or100/seed0"], {"or25": {"top1": 0.2}, "or100": {"top1": 0.5}})
    _fake_done(runner, by_name["ctrgcn/or100/seed1"], {"or25": {"top1": 0.4}, "or100": {"top1": 0.7}})
    _fake_done(runner, by_name["segacc_80/or100/seed0"], {"or100": {"top1": 0.9}})
    _fake_done(
        runner, by_name["sasi_ctrgcn_gt/or100/seed0"], {"or25": {"top1": 0.3}, "or100": {"top1": 0.95}}
    )
    collector = Collector(runner, runs)
    t1 = table1(collector)
    ctr = next(r for r in t1.rows if r[0] == "CTR-GCN")
    assert ctr[5] == "60.00 ± 14.14 (58.17)"  # each OR 100 %: mean ± sd of the two seeds (paper in brackets)
    assert ctr[6] == "30.00 ± 14.14 (32.87)"  # trained on 100 %, tested at 25 %
    assert ctr[2] == "- (43.77)"  # not run yet
    t3 = table3(collector)
    assert t3.numbers["80"] == {"mean": pytest.approx(90.0), "sd": None, "n": 1}
    assert t3.numbers["100"]["mean"] == pytest.approx(95.0)  # the reference arm's run, tested at 100 %
    assert t3.rows[0][1] == "60.00"
    paths = t1.write(tmp_path / "out")
    assert json.loads(paths[2].read_text())["numbers"]["ctrgcn"]["each_or"][3]["n"] == 2


def test_a_partial_command_reports_every_finished_run_not_only_its_selection(tmp_path: Path) -> None:
    """Regression: ``--only segacc_80`` rewrote Table III with its baseline row blank although the CTR-GCN run
    was done, overwriting the tables a fuller command had written."""
    (tmp_path / "data").mkdir()
    runs = plan(["table3"], [0])
    runner = Runner(runs, BUDGETS["cpu"], str(tmp_path / "data"), tmp_path / "out")
    by_name = {r.name: r for r in runs}
    _fake_done(runner, by_name["ctrgcn/or100/seed0"], {"or100": {"top1": 0.5}})
    _fake_done(runner, by_name["segacc_80/or100/seed0"], {"or100": {"top1": 0.9}})
    code = leaderboard(["--suite", "table3", "--only", "segacc_80", "--report-only", "--data",
                        str(tmp_path / "data"), "--out", str(tmp_path / "out")])  # fmt: skip
    assert code == 0
    rows = {line.split("|")[1].strip(): line for line in (tmp_path / "out/table3.md").read_text().splitlines()
            if line.startswith("| ")}  # fmt: skip
    assert "| 50.00 |" in rows["Baseline (CTR-GCN)"] and "| 90.00 |" in rows["80"]


def test_findings_compare_sasi_with_its_backbone_and_name_the_best_early_one(tmp_path: Path) -> None:
    runs = plan(["table1"], [0])
    runner = Runner(runs, BUDGETS["cpu"], "/d", tmp_path)
    by_name = {r.name: r for r in runs}

    def four(*top1: float) -> dict[str, dict[str, float]]:
        return {tag: {"top1": v} for tag, v in zip(("or25", "or50", "or75", "or100"), top1)}

    _fake_done(runner, by_name["ctrgcn/or100/seed0"], four(0.1, 0.3, 0.5, 0.9))
    _fake_done(runner, by_name["ctrgcn/cuts/seed0"], four(0.4, 0.6, 0.7, 0.8))
    _fake_done(runner, by_name["sasi_ctrgcn/or100/seed0"], four(0.2, 0.3, 0.4, 0.95))
    _fake_done(runner, by_name["sasi_ctrgcn/cuts/seed0"], four(0.5, 0.62, 0.65, 0.85))
    _fake_done(runner, by_name["sasi_ctrgcn_gt/or100/seed0"], four(0.6, 0.9, 0.95, 0.99))
    lines = findings(Collector(runner, runs))
    # one seed on both sides: no spread to test a difference against, so no cell is called a win
    assert lines[0] == (
        "SASI + CTR-GCN against CTR-GCN, top-1 points: one seed each, untested, at each OR 100% (+5.0), "
        "trained 100% 25% (+10.0), trained 100% 50% (+0.0), trained 100% 75% (-10.0), cuts 25% (+10.0), "
        "cuts 50% (+2.0), cuts 75% (-5.0), cuts 100% (+5.0)."
    )
    # best one-model-for-every-ratio row by mean top-1 at OR 25/50: SASI cuts (56; CTR-GCN cuts 50)
    assert lines[1] == (
        "Best early recognizer measured: SASI + CTR-GCN (cuts), top-1 50.0 / 62.0 at OR 25 / 50 %; the "
        "ground-truth sub-action reference gets 60.0 / 90.0 (gap +10.0 / +28.0 points)."
    )


def test_findings_test_each_difference_against_two_standard_errors(tmp_path: Path) -> None:
    runs = plan(["table1"], [0, 1])
    runner = Runner(runs, BUDGETS["cpu"], "/d", tmp_path)
    by_name = {r.name: r for r in runs}
    # Trained on 100 %, two seeds each side (se = sqrt(sd_a^2 / 2 + sd_b^2 / 2)):
    #   OR 100: CTR-GCN 80, 90 (sd 7.07), SASI 86, 88 (sd 1.41): se 5.10, +2.0 is within;
    #   OR 25: sds 1.41 and 2.83, se 2.24: +20.0 is ahead; OR 50: sds 1.41, se 1.41: -10.0 is behind.
    for seed, ctr, sasi in (
        (0, (0.10, 0.50, 0.80), (0.29, 0.40, 0.86)),
        (1, (0.12, 0.52, 0.90), (0.33, 0.42, 0.88)),
    ):
        _fake_done(
            runner,
            by_name[f"ctrgcn/or100/seed{seed}"],
            dict(zip(("or25", "or50", "or100"), ({"top1": v} for v in ctr))),
        )
        _fake_done(
            runner,
            by_name[f"sasi_ctrgcn/or100/seed{seed}"],
            dict(zip(("or25", "or50", "or100"), ({"top1": v} for v in sasi))),
        )
    # On cuts, SASI has one seed: it borrows CTR-GCN's spread (sd 7.07 over 2 seeds), se = 7.07 sqrt(1 + 1/2)
    # = 8.66: +20.0 at OR 50 is ahead, -15.0 at OR 75 within.
    _fake_done(runner, by_name["ctrgcn/cuts/seed0"], {"or50": {"top1": 0.50}, "or75": {"top1": 0.70}})
    _fake_done(runner, by_name["ctrgcn/cuts/seed1"], {"or50": {"top1": 0.60}, "or75": {"top1": 0.80}})
    _fake_done(runner, by_name["sasi_ctrgcn/cuts/seed0"], {"or50": {"top1": 0.75}, "or75": {"top1": 0.60}})
    assert findings(Collector(runner, runs))[0] == (
        "SASI + CTR-GCN against CTR-GCN, top-1 points: ahead by two standard errors or more at trained "
        "100% 25% (+20.0), cuts 50% (+20.0); behind by two standard errors or more at trained 100% 50% "
        "(-10.0); within two standard errors at each OR 100% (+2.0), cuts 75% (-15.0)."
    )


def test_equal_means_are_level_even_when_both_cells_have_no_spread() -> None:
    assert compare(Cell([0.5, 0.5]), Cell([0.5, 0.5])) == "within"
    assert compare(Cell([0.6, 0.6]), Cell([0.5, 0.5])) == "ahead"


def test_a_run_whose_dependency_finishes_last_still_runs(tmp_path: Path, monkeypatch) -> None:
    """Regression: the segmenter was the only active run; when it finished, the SASI rows that need it were
    reported "not reachable" instead of being started."""
    runs = recognition_run("sasi_ctrgcn", "or100", 0) + recognition_run("sasi_ctrgcn", "cuts", 0)[1:]
    runner = Runner(runs, BUDGETS["smoke"], "/d", tmp_path, jobs=2)
    started = []

    class Finished:  # a child process that has already exited successfully
        returncode = 0

        def poll(self) -> int:
            return 0

    def spawn(run: Run) -> Finished:
        started.append(run.name)
        folder = runner.folder(run) / "version_0"
        folder.mkdir(parents=True)
        (folder / "test_results.json").write_text(json.dumps({"metrics": {}}))
        return Finished()

    monkeypatch.setattr(runner, "_spawn", spawn)
    outcomes = runner.execute()
    assert [o.status for o in outcomes] == ["done"] * 3
    assert started == ["fact/or100/seed0", "sasi_ctrgcn/or100/seed0", "sasi_ctrgcn/cuts/seed0"]


def test_a_resumed_run_records_the_work_of_every_start_it_resumed_from(tmp_path: Path, monkeypatch) -> None:
    """Regression: DONE.json's ``seconds`` counted only the last start of a resumed run. A start counts up to
    the checkpoint the next one resumed from; a start that found no checkpoint begins the run afresh."""
    import os

    import sasi_zoo.leaderboard.runner as runner_module

    run = recognition_run("ctrgcn", "or100", 0)[0]
    runner = Runner([run], BUDGETS["smoke"], "/d", tmp_path, jobs=1)
    ckpt = runner.folder(run) / "version_0" / "checkpoints" / "last.ckpt"
    clock = iter([0.0, 500.0, 700.0, 900.0])
    monkeypatch.setattr(runner_module.time, "time", lambda: next(clock))

    def start(checkpoint_time: float | None) -> None:
        if checkpoint_time is None:
            ckpt.unlink(missing_ok=True)
        else:
            ckpt.parent.mkdir(parents=True, exist_ok=True)
            ckpt.touch()
            os.utime(ckpt, (checkpoint_time, checkpoint_time))
        runner._begin_leg(run, runner.argv(run))

    start(None)  # at 0, killed; its work is lost: the next start finds no checkpoint
    start(None)  # at 500, afresh
    start(600.0)  # at 700, resumes what the start at 500 had saved at 600
    start(800.0)  # at 900, resumes the checkpoint of 800; runs 30 s to the end
    assert runner.worked_seconds(run, 30.0) == (30.0 + (800 - 700) + (600 - 500), 3)


def test_sasi_runs_load_the_shipped_segmenter_of_a_finished_run_without_checkpoints(tmp_path: Path) -> None:
    """Committed results keep no checkpoints: in a fresh clone the SASI rows load the model folder shipped
    from the FACT run (its pretrained config names the run's recipe.yaml), and the run's own checkpoint
    wins where there is one."""
    from sasi_zoo.hub.pretrained_cfgs import PretrainedCfg, register_pretrained, unregister_pretrained

    runs = recognition_run("sasi_ctrgcn", "or100", 0)
    runner = Runner(runs, BUDGETS["cpu"], "/d", tmp_path / "out")
    fact, sasi = runs
    recipe = runner.folder(fact) / "recipe.yaml"
    recipe.parent.mkdir(parents=True)
    recipe.write_text("{}")
    shipped = tmp_path / "fact_shipped"
    shipped.mkdir()
    (shipped / "config.json").write_text("{}")
    assert runner.config(sasi)["model"]["init_args"]["segmenter_checkpoint"] == str(runner.folder(fact))
    cfg = register_pretrained(PretrainedCfg("fact", "test_shipped", str(shipped), str(recipe), "d"))
    try:
        assert runner.config(sasi)["model"]["init_args"]["segmenter_checkpoint"] == str(shipped)
        ckpt = runner.folder(fact) / "version_0" / "checkpoints" / "best-epoch001.ckpt"
        ckpt.parent.mkdir(parents=True)
        ckpt.write_bytes(b"")
        assert runner.config(sasi)["model"]["init_args"]["segmenter_checkpoint"] == str(runner.folder(fact))
    finally:
        unregister_pretrained(cfg.id)


def test_dry_run_of_the_paper_budget_plans_full_size_runs(tmp_path: Path, capsys) -> None:
    (tmp_path / "data").mkdir()
    code = leaderboard(["--suite", "all", "--budget", "paper", "--data", str(tmp_path / "data"), "--out",
                        str(tmp_path / "out"), "--dry-run"])  # fmt: skip
    assert code == 0
    printed = capsys.readouterr().out
    assert "89 runs, 89 to run, budget paper" in printed
    runs = plan(["table1"], [0])
    runner = Runner(runs, BUDGETS["paper"], str(tmp_path / "data"), tmp_path / "out")
    config = runner.config(next(r for r in runs if r.name == "sasi_ctrgcn/or100/seed0"))
    assert config["data"]["init_args"]["num_frames"] == 500
    assert config["model"]["init_args"]["segmenter_checkpoint"] == str(tmp_path / "out/runs/fact/or100/seed0")


def test_a_missing_data_root_is_one_clear_line(tmp_path: Path, capsys) -> None:
    assert leaderboard(["--data", str(tmp_path / "nope"), "--dry-run"]) == 2
    assert "does not exist" in capsys.readouterr().err


@pytest.fixture(scope="module")
def small_synthetic(tmp_path_factory: pytest.TempPathFactory) -> Path:
    from sasi_zoo.data.synthetic import write_synthetic_babel

    return write_synthetic_babel(tmp_path_factory.mktemp("synth"), num_sequences=80)


def test_smoke_budget_runs_every_suite_and_resumes(small_synthetic: Path, tmp_path: Path) -> None:
    out = tmp_path / "results"
    args = ["--suite", "all", "--budget", "smoke", "--data", str(small_synthetic), "--out", str(out),
            "--jobs", "2"]  # fmt: skip
    assert leaderboard(args) == 0
    for name in ("table1", "table2", "table3", "table4", "table5"):
        assert (out / f"{name}.md").is_file() and (out / f"{name}.json").is_file()
    assert (out / "table1_or.png").is_file() and (out / "table3_curve.png").is_file()
    assert any((out / "fig4").rglob("*.png"))
    numbers = json.loads((out / "table1.json").read_text())
    assert numbers["numbers"]["sasi_ctrgcn"]["each_or"][0]["n"] == 1
    provenance = json.loads((out / "table1.json").read_text())["runs"]
    assert all(p.get("budget") == "smoke" for p in provenance)
    stamps = {p: p.stat().st_mtime for p in out.glob("runs/**/DONE.json")}
    assert leaderboard(args) == 0  # everything is done: nothing is trained again
    assert {p: p.stat().st_mtime for p in out.glob("runs/**/DONE.json")} == stamps


def test_a_cell_not_run_breaks_the_plotted_line_instead_of_bridging_it() -> None:
    from sasi_zoo.leaderboard.plots import _series

    cells = [{"mean": 49.1, "sd": None}, {"mean": None, "sd": None}, {"mean": 80.0, "sd": 2.0}]
    xs, ys, es = _series(cells)
    assert xs == [25, 50, 75] and es == [0.0, 0.0, 2.0]
    assert ys[0] == 49.1 and ys[2] == 80.0 and math.isnan(ys[1])  # NaN: matplotlib leaves a gap at OR 50 %
