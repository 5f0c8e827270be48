"""Each task's compiled reward terms and success are the formulas of its docstring table.

The formulas are written here in NumPy over arrays of envs (what the tasks computed before
their terms were compiled loops): each task's ``terms`` and ``success`` must give the same
values, element by element (and ``evaluate``, the envs' call, the same rows with the
reward), with unvoiced and silent envs, NaN and ±inf features, ±0.0
and tied activations. The blocks ``rewards.minimum`` and ``rewards.clip01`` must be
``np.minimum`` and ``np.clip`` of a float, signs of zeros included.
"""
from __future__ import annotations

import itertools

import numpy as np
import pytest

from larynx_env.envs import rewards as R
from larynx_env.envs.tasks import TASKS, make_task
from test_rewards_batch import _batch

B = 600


def _tol(x, bounds, margin, sigmoid="gaussian"):
    return R.tolerance(x, bounds, margin, sigmoid, 0.1)


def _effort(a):
    return ((((a[:, 0] * a[:, 0] + a[:, 1] * a[:, 1]) + a[:, 2] * a[:, 2]) + a[:, 3] * a[:, 3])
            + a[:, 4] * a[:, 4]) / 5.0


def _clip01(x):
    return np.clip(x, 0.0, 1.0)


def _pitch(c, f, t):
    err = np.abs(R.semitones(f["f0"], t["target_f0"]))
    return {"pitch": _tol(err, (0.0, c.tol_st), c.margin_st),
            "pitch_coarse": _tol(err, (0.0, c.tol_st), c.coarse_margin_st)}


def _loudness(c, f, t):
    err = np.where(f["spl"] > 0, np.abs(f["spl"] - t["target_spl"]), 100.0)
    return {"loudness": _tol(err, (0.0, c.tol_db), c.margin_db),
            "loudness_coarse": _tol(err, (0.0, c.tol_db), c.coarse_margin_db)}


def _pitch_met(c, f, t):
    return np.abs(R.semitones(f["f0"], t["target_f0"])) < c.success_st


def _loud_met(c, f, t):
    return (f["spl"] > 0) & (np.abs(f["spl"] - t["target_spl"]) < c.success_db)


def _hyper_penalties(task, f, t, a, ps):
    c = task.config
    return {"cocontraction_ct_ta": np.minimum(a[:, 3], a[:, 4]),
            "cocontraction_pca_add": np.minimum(a[:, 2], 0.5 * (a[:, 0] + a[:, 1])),
            "effort": _effort(a),
            "excess_pressure": _clip01((ps - task.pressure_needed(t["target_spl"])) / c.pressure_ref),
            "collision": _clip01(f["contact_pressure"] / c.contact_ref),
            "incomplete_closure": _clip01(f["dc_flow"] / c.dc_ref)}


def reference(task, f, t, a, ps):
    """``(terms, success)`` of ``task`` by the formulas of its docstring, in NumPy."""
    c, name = task.config, task.name
    if name in ("PitchTarget", "PitchContour"):
        return {**_pitch(c, f, t), "effort": _effort(a)}, _pitch_met(c, f, t)
    if name == "LoudnessTarget":
        return {**_loudness(c, f, t), "effort": _effort(a)}, _loud_met(c, f, t)
    if name in ("PitchLoudness", "Hyperfunction", "ParalysisCompensation"):
        goal = {**_pitch(c, f, t), **_loudness(c, f, t)}
        met = _pitch_met(c, f, t) & _loud_met(c, f, t)
    if name == "PitchLoudness":
        return {**goal, "effort": _effort(a)}, met
    if name == "Hyperfunction":
        return {**goal, **_hyper_penalties(task, f, t, a, ps)}, met
    if name == "ParalysisCompensation":
        h = np.where(t["lesion_side"][:, None] < 0, a[:, 5:10], a[:, :5])
        return {**goal,
                "incomplete_closure": _clip01(f["dc_flow"] / c.dc_ref),
                "healthy_hyperfunction": _clip01((_effort(h) - c.effort_free) / (1.0 - c.effort_free)),
                "healthy_cocontraction": np.minimum(h[:, 3], h[:, 4]),
                "collision": _clip01(f["contact_pressure"] / c.contact_ref),
                "effort": 0.5 * (_effort(a[:, :5]) + _effort(a[:, 5:10]))}, met & (f["dc_flow"] < c.dc_success)
    if name == "VoicingGesture":
        voiced = t["target_voiced"] > 0.5
        f0_on = f["f0"] > 0.0
        strength = np.where(f0_on, f["voicing"], 0.0)
        decision = f0_on & (f["voicing"] >= 0.5)
        return {"voicing_match": np.where(voiced, strength, _tol(strength, (0.0, 0.3), 0.4)),
                "abduction": np.where(voiced, 0.0, _tol(-f["ag_min"], (-1e9, -5.0), 5.0)),
                "effort": _effort(a),
                "voicing_decision": (decision == voiced).astype(np.float64)}, decision == voiced
    if name == "Posture":
        ds = np.abs(f["strain"] - t["target_strain"])
        dv = np.abs(f["vp_distance"] - t["target_vp_distance"])
        return {"strain": _tol(ds, (0.0, c.strain_tol), c.strain_margin, c.sigmoid),
                "vp_distance": _tol(dv, (0.0, c.vp_tol), c.vp_margin, c.sigmoid),
                "effort": _effort(a)}, (ds <= c.strain_tol) & (dv <= c.vp_tol)
    raise AssertionError(f"no reference formulas for {name}")


def _specials(rng, x, values, p=0.08):
    """``x`` with a fraction ``p`` of its entries replaced by ``values``."""
    x = x.copy()
    pick = rng.random(x.shape) < p
    x[pick] = rng.choice(values, int(pick.sum()))
    return x


def _inputs(task, rng):
    """Features, targets, activations and lung pressures of ``B`` envs (those of
    ``test_rewards_batch``), special values mixed in."""
    f, t, a, ps = _batch(task, rng, B)
    bad = [np.nan, np.inf, -np.inf, 0.0, -0.0]
    for k, extra in (("f0", [0.0, 0.0]), ("spl", [-3.0, 0.0]), ("strain", []), ("vp_distance", []),
                     ("contact_pressure", [10.0]), ("dc_flow", [200.0, 50.0])):
        f[k] = _specials(rng, f[k], bad + extra)
    f["voicing"] = _specials(rng, f["voicing"], [np.nan, 0.5, 0.0, 1.0])
    f["ag_min"] = _specials(rng, f["ag_min"], [np.nan, 5.0, -0.0, np.inf])
    a = _specials(rng, a, [0.0, -0.0, 1.0, 0.5])
    tie = rng.random(B) < 0.1                  # CT = TA, on both sides
    a[tie, 4] = a[tie, 3]
    if a.shape[1] == 10:
        a[tie, 9] = a[tie, 8]
    return f, t, a, _specials(rng, ps, [0.0, 1000.0, 2500.0])


def _same(got, want, what):
    got, want = np.asarray(got), np.asarray(want)
    assert got.dtype == want.dtype and got.shape == want.shape, what
    assert np.array_equal(got, want, equal_nan=got.dtype.kind == "f"), what
    if got.dtype.kind == "f":
        ok = ~np.isnan(want)
        assert np.array_equal(np.signbit(got[ok]), np.signbit(want[ok])), f"{what}: signs of zeros"


CASES = [(name, {}) for name in TASKS] + [("Posture", {"sigmoid": s}) for s in R.SIGMOIDS[1:]]


@pytest.mark.parametrize("name, options", CASES, ids=[f"{n}-{o.get('sigmoid', '')}" for n, o in CASES])
def test_terms_and_success_are_the_tasks_formulas(name, options):
    rng = np.random.default_rng(len(name) + len(str(options)))
    task = make_task(name, **options)
    if name == "Hyperfunction":                # a calibration curve as reset draws it
        task._curve = (np.linspace(300.0, 2500.0, 13), np.linspace(60.0, 98.0, 13))
    f, t, a, ps = _inputs(task, rng)
    want, want_ok = reference(task, f, t, a, ps)
    got = task.terms(f, t, a, ps)
    assert list(got) == [term.name for term in task.reward_terms()] == list(want)
    for k in want:
        _same(got[k], want[k], f"{name} {k}")
    _same(task.success(f, t), want_ok, f"{name} success")
    assert want_ok.any() and not want_ok.all()
    one = task.terms({k: v[:1] for k, v in f.items()}, {k: v[:1] for k, v in t.items()}, a[:1], ps[:1])
    for k in want:                             # a batch of one: the same values
        _same(one[k], want[k][:1], f"{name} {k}, one env")
    if name == "Hyperfunction":
        pen = task.penalties(f, a, ps, t)
        for k, v in _hyper_penalties(task, f, t, a, ps).items():
            _same(pen[k], v, f"penalties {k}")


@pytest.mark.parametrize("name", list(TASKS))
def test_evaluate_reads_the_cores_tables_as_the_mappings(name):
    """``Task.evaluate`` (what the envs call) reads its inputs from a values table and a
    targets table through column codes, in any column order, with other columns beside
    them; its rows are the mapping API's terms, their weighted sum in term order (the
    Python sum of :meth:`Task.reward`, with weights of the options) and the success."""
    rng = np.random.default_rng(7 + len(name))
    weights = {t.name: float(w) for t, w in zip(make_task(name).reward_terms(), rng.uniform(-2.0, 2.0, 12))}
    task = make_task(name, weights=weights)
    if name == "Hyperfunction":
        task._curve = (np.linspace(300.0, 2500.0, 13), np.linspace(60.0, 98.0, 13))
    f, t, a, ps = _inputs(task, rng)
    fnames = ["junk"] + list(f)[::-1]                     # reversed, after a column no task reads
    values = np.column_stack([rng.normal(size=B)] + [f[k] for k in fnames[1:]])
    tnames = list(t)[::-1] + ["err"]
    targets = np.column_stack([t[k] for k in tnames[:-1]] + [rng.normal(size=B)])
    got = task.evaluate(values, {k: j for j, k in enumerate(fnames)}, targets,
                        {k: j for j, k in enumerate(tnames)}, a, ps)
    terms = task.terms(f, t, a, ps)
    k = len(terms)
    assert got.shape == (k + 2, B)
    for j, term in enumerate(terms):
        _same(got[j], terms[term], f"{name} {term}")
    want = np.array([sum(task.weights[term] * float(v[i]) for term, v in terms.items()) for i in range(B)])
    _same(got[k], want, f"{name} reward")
    _same(task.reward(terms), want, f"{name} Task.reward")
    assert np.array_equal(got[k + 1] != 0.0, task.success(f, t))
    assert set(np.unique(got[k + 1])) == {0.0, 1.0}
    task.weights[next(iter(terms))] = 0.0                  # a changed weight is read at the next call
    again = task.evaluate(values, {k: j for j, k in enumerate(fnames)}, targets,
                          {k: j for j, k in enumerate(tnames)}, a, ps)
    _same(again[k], task.reward(terms), f"{name} reward, a weight changed")
    assert not np.array_equal(again[k], want, equal_nan=True)
    vi, ti = {k: j for j, k in enumerate(fnames)}, {k: j for j, k in enumerate(tnames)}
    with pytest.raises(KeyError, match=list(task.inputs)[0]):
        task.evaluate(values[:, :1], {"junk": 0}, targets, ti, a, ps)
    need = max(vi[k] for k in task.inputs if k in vi) + 1
    with pytest.raises(ValueError, match=rf"values, targets: expected float64\[n, >= {need}\]"):
        task.evaluate(values[:, :need - 1], vi, targets, ti, a, ps)       # the index names columns it lacks
    with pytest.raises(ValueError, match="values, targets"):
        task.evaluate(values, vi, targets[:-1], ti, a, ps)                 # one env fewer
    with pytest.raises(ValueError, match="values, targets"):
        task.evaluate(values, vi, targets[:, :0], ti, a, ps)               # no target column


def test_blocks_are_numpys_ufuncs_of_a_float():
    vals = [-0.0, 0.0, -1.0, 0.5, 1.0, 1.5, np.nan, np.inf, -np.inf, 1e-300, -1e-300]
    for a, b in itertools.product(vals, vals):
        _same(np.float64(R.minimum(a, b)), np.minimum(np.float64(a), np.float64(b)), f"minimum({a}, {b})")
    for v in vals:
        _same(np.float64(R.clip01(v)), np.clip(np.float64(v), 0.0, 1.0), f"clip01({v})")


def test_mis_sized_inputs_are_named():
    task = make_task("PitchLoudness")
    f = {"f0": np.full(3, 150.0), "spl": np.full(3, 80.0)}
    t = {"target_f0": np.full(3, 150.0), "target_spl": np.full(2, 80.0)}
    with pytest.raises(ValueError, match=r"target_spl: expected 3 values \(one per env, as f0\), got 2"):
        task.terms(f, t, np.zeros((3, 5)), np.zeros(3))
    with pytest.raises(ValueError, match="target_spl"):
        task.success(f, t)
    t["target_spl"] = np.full(3, 80.0)
    with pytest.raises(ValueError, match=r"action: expected float64\[3, >= 5\]"):
        task.terms(f, t, np.zeros((3, 4)), np.zeros(3))
    with pytest.raises(ValueError, match="lung_pressure"):
        make_task("Hyperfunction").terms({**f, "contact_pressure": np.zeros(3), "dc_flow": np.zeros(3)}, t,
                                         np.zeros((3, 5)), np.zeros(2))
    with pytest.raises(ValueError, match=r"action: expected float64\[3, >= 10\]"):
        make_task("ParalysisCompensation").terms({**f, "contact_pressure": np.zeros(3), "dc_flow": np.zeros(3)},
                                                 {**t, "lesion_side": np.ones(3)}, np.zeros((3, 5)), np.zeros(3))
