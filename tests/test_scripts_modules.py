"""The modules behind the thin scripts, imported (``scripts/<name>.py`` only calls their ``main``):
the evaluation table (:mod:`agents.comparison`), the rollout outputs (:mod:`larynx_env.rollout`)
and the benchmark's mode processes (:mod:`larynx_env.tools.env_runners`).

The scripts themselves run in subprocesses in ``tests/test_scripts_agents.py``,
``tests/test_benchmark.py`` and ``tests/test_faults_runs.py``.
"""
from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest

from agents.cli import evaluate as evaluate_cli
from agents.comparison import REQUIRED_KEYS, aggregate, json_ready, table_columns
from agents.evaluation import HYPERFUNCTION_KEYS
from larynx_env.rollout import REC_KEYS, Rollout, summary_lines, write_steps_csv
from larynx_env.tools import bench_cold
from larynx_env.tools import env_runners as R

ROOT = Path(__file__).resolve().parents[1]
#: the scripts whose logic lives in a module (each a wrapper of a few lines)
THIN = ("evaluate", "rollout", "train", "benchmark", "sweep", "bench_env", "bench_cold", "pretrained_manifests")


@pytest.mark.parametrize("name", THIN)
def test_the_script_is_a_wrapper_over_a_module(name):
    text = (ROOT / "scripts" / f"{name}.py").read_text()
    assert len(text.splitlines()) <= 15 and "sys.path" not in text
    assert "import main" in text


def test_bench_cold_reports_the_phases_a_vector_only_probe_ran():
    # --only vector runs no simulate() and no single env: the report names only its phases
    marks = {"import": (0.6, 0.5, 0.0), "vector make": (1.0, 0.9, 0.0), "vector reset": (9.0, 8.5, 0.0),
             "vector step": (18.2, 18.0, 0.0), "batched step": (35.0, 18.3, 30.1),
             "dispatchers": [["m.f", 2.5, 3, ["vector reset"]], ["m.g", 1.0, 1, ["vector step"]]]}
    lines = bench_cold.dispatcher_report(marks, 1)
    assert lines[0] == "cold start: 18.0 s CPU, 3.5 s of it compiling 4 specialisations of 2 functions"
    assert lines[1] == "phase (cumulative CPU s): import 0.5, vector make 0.9, vector reset 8.5, vector step 18.0"
    assert "  compiled during vector reset: 2.5 s" in lines and "simulate" not in "\n".join(lines)
    assert lines[-1] == "| `m.f` | 2.50 | 3 | vector reset |" and "dispatchers" in marks


def test_held_random_actions_are_drawn_once():
    # bench_env --hold-actions: each env keeps one random action; otherwise a new draw per step
    held = R.RandomActions(0, hold=True).actions((3, 6))
    fresh = R.RandomActions(0).actions((3, 6))
    a, b = held(), held()
    assert a is b and a.dtype == np.float32 and a.shape == (3, 6) and ((0 <= a) & (a <= 1)).all()
    x, y = fresh(), fresh()
    assert x.tobytes() == a.tobytes() and y.tobytes() != x.tobytes()


def test_aggregate_skips_nans_and_renames_success():
    per = [{"return": 1.0, "success": 1.0, "f0_error_st": math.nan, "seed": 5},
           {"return": 3.0, "success": 0.0, "f0_error_st": 2.0, "seed": 6}]
    out = aggregate(per)
    assert out == {"return": 2.0, "f0_error_st": 2.0, "success_rate": 0.5, "episodes": 2}
    assert math.isnan(aggregate([{"spl_error_db": math.nan}])["spl_error_db"])


def test_json_ready_has_the_required_keys_and_no_nan():
    clean = json_ready({"a": {"return": np.float32(1.5), "episodes": np.int64(3), "spl_error_db": math.nan}})
    row = clean["a"]
    assert list(row)[:len(REQUIRED_KEYS)] == list(REQUIRED_KEYS)
    assert all(k in row for k in HYPERFUNCTION_KEYS)
    assert row["spl_error_db"] is None and row["f0_error_st"] is None
    assert row["return"] == 1.5 and type(row["episodes"]) is int
    json.dumps(clean, allow_nan=False)


def test_table_columns():
    base = table_columns()
    assert base[:2] == ["f0_error_st", "spl_error_db"] and base[-2:] == ["success_rate", "return"]
    clinical = table_columns(clinical=True)
    assert "cpps" in clinical and "jitter_rap" not in clinical
    assert table_columns(rff=True)[-4:] == ["rff_on1_area", "rff_off10_area", "rff_on1_acoustic",
                                             "rff_off10_acoustic"]


def test_evaluate_refuses_nothing_to_evaluate(capsys):
    with pytest.raises(SystemExit):
        evaluate_cli.main(["--env", "PitchTarget", "--no-baselines"])
    assert "nothing to evaluate" in capsys.readouterr().err


def _rollout(n: int, phonation: bool = True) -> Rollout:
    rec = {k: np.full(n, math.nan) for k in REC_KEYS}
    rec.update(time=np.arange(1, n + 1) * 0.01, reward=np.ones(n), success=np.r_[np.zeros(n - 1), 1.0])
    for m, a in zip(("LCA", "IA", "PCA", "CT", "TA"), (0.5, 0.5, 0.0, 0.2, 0.4)):
        rec[f"a_{m}"] = np.full(n, a)
    if phonation:
        rec.update(f0=np.full(n, 200.0), target_f0=np.full(n, 100.0), spl=np.full(n, 80.0),
                   lung_pressure=np.full(n, 0.8))
    else:
        rec.update(strain=np.full(n, 10.0), target_strain=np.full(n, 12.0), vp_distance=np.full(n, 50.0),
                   target_vp_distance=np.full(n, 40.0))
    return Rollout(rec=rec, audio=np.zeros(0), total=float(n), phonation=phonation)


def test_summary_lines_of_a_phonation_and_a_posture_rollout():
    lines = summary_lines(_rollout(8))
    assert lines[0] == ("  final (last 5 steps): f0 200.0 Hz (target 100.0 Hz, error 12.00 st), SPL 80.0 dB, "
                        "lung pressure 0.80 kPa")
    assert "co-contraction min(CT,TA) 0.20, min(PCA,Add) 0.00" in lines[1]
    assert lines[-1] == "  success at the last step: True"
    lines = summary_lines(_rollout(3, phonation=False), clinical=True)
    assert lines[0] == "  final: strain 10.00 % (target 12.00 %), VP distance 50.00 % (target 40.00 %)"
    assert lines[-1] == "  clinical measures: none for the posture task (no sound)"
    r = _rollout(2)
    r.error = "blow-up"
    assert summary_lines(r)[0] == "  terminated by a simulation error: blow-up"


def test_steps_csv_has_a_row_per_step(tmp_path):
    r = _rollout(4)
    write_steps_csv(tmp_path / "s.csv", r.rec)
    rows = list(csv.DictReader(open(tmp_path / "s.csv", newline="")))
    assert [row["step"] for row in rows] == ["1", "2", "3", "4"] and float(rows[2]["f0"]) == 200.0
    assert list(rows[0])[1:] == list(r.rec)


def test_a_failed_mode_process_is_an_error_not_a_hang():
    with pytest.raises(RuntimeError, match="single: its benchmark process failed"):
        R.ModeProcess("single", "Larynx/NoSuchTask-v0", 1)


def test_a_baseline_mode_process_imports_the_other_checkout(tmp_path, capfd):
    """``--baseline DIR``: the mode's process imports ``larynx_env`` from DIR, not from here."""
    fake = tmp_path / "old" / "larynx_env"
    fake.mkdir(parents=True)
    (fake / "__init__.py").write_text("raise ImportError('the baseline checkout was imported')\n")
    with pytest.raises(RuntimeError, match="its benchmark process failed"):
        R.ModeProcess("single", "Larynx/PitchTarget-v0", 1, root=tmp_path / "old")
    assert "the baseline checkout was imported" in capfd.readouterr().err


def test_measure_takes_each_runners_best_round():
    class Fake:
        def __init__(self, rates):
            self.rates = iter(rates)

        def run(self, seconds):
            return next(self.rates)
    best = R.measure({"a": Fake([1.0, 3.0, 2.0]), "b": Fake([5.0, 4.0, 6.0])}, 0.3)
    assert best == {"a": 3.0, "b": 6.0}


def test_measure_and_rate_on_cpu_time(monkeypatch):
    """``--cpu-time``: each runner is asked for CPU-time rates; :func:`rate` then reads the
    process's CPU clock, not the wall clock."""
    asked = []

    class Fake:
        def run(self, seconds, cpu=False):
            asked.append((seconds, cpu))
            return 1.0
    assert R.measure({"a": Fake()}, 0.4, repeats=2, cpu=True) == {"a": 1.0}
    assert asked == [(0.2, True), (0.2, True)]
    clock = iter(range(100))
    monkeypatch.setattr(R.time, "process_time", lambda: next(clock))
    monkeypatch.setattr(R.time, "perf_counter", lambda: 1 / 0)      # must not be read
    assert R.rate(lambda: None, 5.0, 2, cpu=True) == 2.0             # 5 calls, 5 CPU-s, 2 steps each
