"""Profile of the per-sample loop of the phonation kernel, by ablation, with a floor estimate.

Every part of :func:`larynx_env.physics.kernel.advance` runs alone in a compiled loop over one
simulated second (44,100 samples; posture parts 8,820 steps) on the inputs it sees in a
real run (vowel /i/, set I, 800 Pa, noise on, phonating: the run starts from the state
after 0.3 s), and its cost is given in ns per audio sample. The full kernel is timed in
the same rounds (with and without recording); "overlap" is the full kernel minus the sum
of the parts (negative: the parts overlap in the out-of-order core when together).

The floor of a part is its operation count (counted by hand from the code, listed in
``OPS``) against this core's measured throughput of independent double-precision
operations (multiply/add, division, square root, exp, sin/cos, scalar stores: a
micro-benchmark in this script), or, for a chain of dependent steps (the collision
iteration; the noise filter's recursion from sample to sample), against the measured
latency of that chain's step. The tracts' floor assumes their junction updates
in 4-wide vectors (AVX2; W6 makes them independent), every other part's floor is scalar.

The parts run the kernels' own blocks (the tract sample
:func:`larynx_env.physics.tract.tract_sample`, the record
:func:`larynx_env.physics.record.record_sample`, the checks of
:mod:`larynx_env.physics.checks`), so that what is timed is what the kernels run.

Command line: ``python scripts/profile_kernel.py [--rounds 20] [--json F] [--markdown F]
[--update docs/performance.md]`` (or ``python -m larynx_env.tools.kernel_profile``).
"""
from __future__ import annotations

import argparse
import json
import platform
import time
from pathlib import Path

import numpy as np
from numba import njit

from .. import layout as L
from ..physics.checks import sample_check
from ..physics.flow import aspiration_noise, glottal_flow_pre, inverse_reduced_area, viscous_term
from ..physics.kernel import advance
from ..physics.posture_model import (
    _collision_iterate, _rotate, collision_angle, posture_forces_pre, posture_joints, tissue_rates, vp_x,
)
from ..physics.record import output_buffer, record_sample
from ..physics.rules import apply_rules
from ..physics.tbcm import N_TBCM_COEFS, cover_geometry, tbcm_advance, tbcm_coefficients
from ..physics.tract import glottal_waves, tract_constants, tract_sample, tracts_soa
from ..simulator import Simulator, onset_ramp
from ..vector.kernel import VECTOR, advance_block, glottis_step, lane_array, load_lane

__all__ = ["OPS", "profile", "markdown", "main"]

FS = 44100
SET_I = [0.5, 0.5, 0.0, 0.1, 0.25]
COLLIDING = [1.0, 1.0, 0.0, 0.3, 0.3]        # strong adduction: the vocal processes collide

# hand-counted operations per call (adds, multiplies, compares/min/max as "fp"; then
# divisions, square roots, exp, sin/cos pairs, stores); "calls" per audio sample
OPS = {
    "kelvin":    dict(fp=175, div=1, sqrt=0, exp=5, trig=0, calls=0.2,
                      note="7 tissues: strain, passive (5 above eps2: exp) and active stress, "
                           "2 Euler steps, force"),
    "collision": dict(calls=0.2, chain_steps=102,
                      note="up to 102 dependent gradient steps while the processes collide"),
    "joints":    dict(fp=120, div=7, sqrt=0, exp=0, trig=1, calls=0.2, note="CAJ, CTJ, derived outputs"),
    "rules":     dict(fp=60, div=12, sqrt=0, exp=0, trig=0, calls=0.2, note="R1-R11"),
    "caches":    dict(fp=30, div=8, sqrt=3, exp=0, trig=0, calls=0.2,
                      note="damping roots, reciprocals, geometry"),
    "tbcm":      dict(fp=110, div=4, sqrt=0, exp=0, trig=0, calls=1, note="T6-T13 + geometry"),
    "flow":      dict(fp=20, div=1, sqrt=1, exp=0, trig=0, calls=1, note="F3-F6"),
    "noise":     dict(fp=12, div=0, sqrt=0, exp=0, trig=0, calls=1, chain_fp=2,
                      note="N1-N4; the AR(2) recursion is a chain of a multiply and an add per sample"),
    "tracts":    dict(fp=80 * 6 + 16, div=0, sqrt=0, exp=0, trig=0, calls=1, vector=4,
                      note="80 junctions x (3 mul + 3 add, one-multiplier form) in 4-wide vectors, "
                           "boundaries"),
    "record":    dict(fp=0, div=0, sqrt=0, exp=0, trig=0, calls=1, stores=16,
                      note="16 scalar stores, at the measured store throughput"),
    "check":     dict(fp=9, div=0, sqrt=0, exp=0, trig=0, calls=1, note="sum + 3 compares"),
}

#: dependent operations on the sample-to-sample chain (glottal waves -> TBCM -> area ->
#: flow -> noise -> first junctions -> glottal waves), counted by hand: multiply/add
#: steps, plus one square root and one division whose latencies are measured separately
CHAIN_FP_OPS = 46


# ----------------------------------------------------------------------------- core throughput
@njit(cache=True)
def _tp_fp(n, c):
    a = np.ones(16)
    for i in range(n):                       # 16 independent multiply-add chains
        for j in range(16):
            a[j] = a[j] * c[j] + 1e-7
    return a.sum()


@njit(cache=True)
def _tp_div(x):
    s = 0.0
    for i in range(x.shape[0]):              # independent divisions
        s += 1.0 / x[i]
    return s


@njit(cache=True)
def _tp_sqrt(x):
    s = 0.0
    for i in range(x.shape[0]):
        s += np.sqrt(x[i])
    return s


@njit(cache=True)
def _tp_exp(x):
    s = 0.0
    for i in range(x.shape[0]):
        s += np.exp(x[i])
    return s


@njit(cache=True)
def _tp_trig(x):
    s = 0.0
    for i in range(x.shape[0]):
        s += np.sin(x[i]) + np.cos(x[i])
    return s


@njit(cache=True)
def _tp_store(n, buf):
    # 16 independent scalar stores per iteration into the 16 columns (F order: 512 bytes
    # apart) of an L1-resident 64 x 16 buffer: the store port's throughput, as the
    # recording of one sample needs it, without the memory traffic of a long run
    v = 0.0
    for i in range(n):
        r = i & 63
        v += 1.0
        buf[r, 0] = v
        buf[r, 1] = v
        buf[r, 2] = v
        buf[r, 3] = v
        buf[r, 4] = v
        buf[r, 5] = v
        buf[r, 6] = v
        buf[r, 7] = v
        buf[r, 8] = v
        buf[r, 9] = v
        buf[r, 10] = v
        buf[r, 11] = v
        buf[r, 12] = v
        buf[r, 13] = v
        buf[r, 14] = v
        buf[r, 15] = v
    return buf[0, 0]


@njit(cache=True)
def _lat_collision(n, xi):
    # one dependent chain of n collision-iteration steps (the P12 gradient step and the
    # angle-addition recurrence of collision_angle), never stopping early
    th = 0.3
    c, s = np.cos(th), np.sin(th)
    for i in range(n):
        x, d = _collision_iterate(s, c, xi)
        d = d * 1e-3 + 1e-9 * x                 # keep the steps small and the chain alive
        th += d
        s, c = _rotate(s, c, d)
    return th + s + c


@njit(cache=True)
def _lat_fp(n):
    a = 1.0
    for i in range(n):                          # one dependent multiply-add chain
        a = a * 0.9999999 + 1e-9
    return a


@njit(cache=True)
def _lat_div_sqrt(x, n):
    a = x
    for i in range(n):                          # one dependent chain of sqrt and division
        a = 1.5 / np.sqrt(a + 1.0)
    return a


def core_throughput() -> dict:
    """ns per independent operation (and per dependent collision iteration step)."""
    n = 200_000
    x = np.random.default_rng(0).uniform(0.5, 2.0, n)
    c = np.linspace(0.999990, 0.999999, 16)
    res = {}
    for name, fn, args, ops in (("fp", _tp_fp, (n // 16, c), 2 * n), ("div", _tp_div, (x,), n),
                                ("sqrt", _tp_sqrt, (x,), n), ("exp", _tp_exp, (x,), n),
                                ("trig", _tp_trig, (x,), n),
                                ("store", _tp_store, (n // 16, np.zeros((16, 64)).T), n)):
        fn(*args)
        best = min(_timed(fn, *args) for _ in range(15))
        res[name] = 1e9 * best / ops
    m = 200_000
    for name, fn, args, ops in (("collision_step", _lat_collision, (m, -5e-3), m),
                                ("fp_latency", _lat_fp, (m,), 2 * m),
                                ("div_sqrt_latency", _lat_div_sqrt, (2.0, m), m)):
        fn(*args)
        res[name] = 1e9 * min(_timed(fn, *args) for _ in range(15)) / ops
    return res


def _timed(fn, *args) -> float:
    """CPU time of this thread for one call (time spent descheduled on a shared machine
    does not count; caches and clock are still shared)."""
    t0 = time.thread_time()
    fn(*args)
    return time.thread_time() - t0


# ----------------------------------------------------------------------------- part loops
@njit(cache=True)
def _part_posture(state, tissue, act, vf, n_steps, which):
    """``n_steps`` posture steps' worth of one part on an evolving state: which = 0 Kelvin
    tissues + forces, 1 collision angle (where the state collides), 2 joints, 3 rules,
    4 per-step caches."""
    acc = 0.0
    st = state.copy()
    rates = tissue_rates(tissue)
    c = np.empty(N_TBCM_COEFS)
    fx, fy, tq, f_ct, f_vf = posture_forces_pre(st, tissue, rates, act)
    for k in range(n_steps):
        if which == 0:
            r = posture_forces_pre(st, tissue, rates, act)
            acc += r[0]
        elif which == 1:
            th = st[L.THETA]
            if vp_x(th, st[L.XI]) <= 0.0:
                acc += collision_angle(th + 1e-12 * k, st[L.XI])
        elif which == 2:
            posture_joints(st, fx, fy, tq, f_ct, f_vf, False, st[L.THETA])
            acc += st[L.XI]
        elif which == 3:
            apply_rules(st, vf, act[4])
            acc += st[L.KU]
        else:
            tbcm_coefficients(st, 1e-4, c)
            g = cover_geometry(st, c)
            acc += c[0] + viscous_term(st[L.TG]) + g[4]
            st[L.XU] += 1e-12
    return acc


@njit(cache=True)
def _part_tbcm(state, psub, psup, ae):
    st = state.copy()
    c = np.empty(N_TBCM_COEFS)
    tbcm_coefficients(st, ae, c)
    g = cover_geometry(st, c)
    acc = 0.0
    for s in range(psub.shape[0]):
        p_col, g = tbcm_advance(st, psub[s], psup[s], c, g)
        acc += p_col + g[4]
    return acc


@njit(cache=True)
def _part_flow(ag, psub, psup, ae, a_s, tg):
    inv_a_star = inverse_reduced_area(ae, a_s)
    gm = viscous_term(tg)
    acc = 0.0
    for s in range(ag.shape[0]):
        acc += glottal_flow_pre(ag[s], 0.5 * psub[s], 0.5 * psup[s], 1.0 / ae, inv_a_star, gm)
    return acc


@njit(cache=True)
def _part_noise(state, ug, w):
    st = state.copy()
    acc = 0.0
    for s in range(ug.shape[0]):
        acc += aspiration_noise(st, ug[s], w[s])
    return acc


@njit(cache=True)
def _part_tracts(state, sub, sup, u, pl):
    """Both tracts, the kernels' block (:func:`tract_sample`) on given flows and pressures."""
    w = tracts_soa(state[L.F_SUB:L.F_SUB + L.NMAX], state[L.B_SUB:L.B_SUB + L.NMAX], sub,
                   state[L.F_SUP:L.F_SUP + L.NMAX], state[L.B_SUP:L.B_SUP + L.NMAX], sup)
    tc = tract_constants(sub, sup, False)
    be_s, be_u, _, _ = glottal_waves(w, tc)
    phi1, phi2, po = state[L.PHI1], state[L.PHI2], state[L.PO]
    acc = 0.0
    for s in range(u.shape[0]):
        be_s, be_u, p_sub, p_sup, phi1, phi2, po, u_lips = tract_sample(
            w, tc, u[s], pl[s], be_s, be_u, phi1, phi2, po, False)
        acc += po + p_sub + p_sup + u_lips
    return acc


@njit(cache=True)
def _part_record(sig, out):
    """The kernels' record of one sample (:func:`record_sample`, 16 outputs)."""
    for s in range(sig.shape[0]):
        v = sig[s]
        record_sample(out, s, v, v, v, v, v, v, v, v, v, v, v, v, v, v, v, v)


@njit(cache=True)
def _part_check(xu, u, pc, ag, po, psub, psup, ul):
    c = 0
    for s in range(xu.shape[0]):
        if not sample_check(xu[s], u[s], pc[s], ag[s], po[s], psub[s], psup[s], ul[s]):
            c += 1
    return c


@njit(cache=True)
def _part_glottis_lanes(h0, m, psub, psup, w):
    """The batched kernel's glottis (TBCM, area, flow, noise) of a lane group of ``m`` envs
    in vector registers (``larynx_env.vector.kernel.glottis_step``), on the inputs of one env."""
    h = h0.copy()
    ps, pe, psp, pem, wn = np.empty(m), np.empty(m), np.empty(m), np.empty(m), np.empty(m)
    acc = 0.0
    for s in range(psub.shape[0]):
        for e in range(m):
            ps[e] = psub[s]
            pe[e] = psup[s]
            psp[e] = 0.5 * psub[s]
            pem[e] = 0.5 * psup[s]
            wn[e] = w[s]
        glottis_step(h, m, m, ps, pe, psp, pem, wn)
        acc += h[0]
    return acc


def _phonating(act, vowel="i"):
    sim = Simulator(vowel, noise=True, seed=0)
    sim.reset(act)
    n0 = int(0.3 * FS)
    row = np.array([act], dtype=float)
    sim.run(row, 800.0 * onset_ramp(1, n0, 1764), record=False)
    return sim, row


def profile(rounds: int = 20, seconds: float = 0.1) -> dict:
    """ns per sample of every part and of the full kernel (best of ``rounds`` interleaved
    rounds of ``seconds`` simulated each, thread CPU time)."""
    sim, row = _phonating(SET_I)
    s0 = sim.get_state()
    n = int(round(seconds * FS))
    n_post = n // 5
    pl = np.full(n, 800.0)
    w = sim.rng.standard_normal(n)
    out = output_buffer(n)
    st = s0.copy()
    advance(st, sim.tissue, sim.vf, sim.sub, sim.sup, row, pl, w, True, out)   # the parts' inputs
    cols = {name: np.ascontiguousarray(out[:, j]) for j, name in enumerate(L.OUT_NAMES)}
    colliding = bool(vp_x(s0[L.THETA], s0[L.XI]) <= 0.0)
    sim_c, row_c = _phonating(COLLIDING)                 # a posture whose vocal processes collide
    s_c = sim_c.get_state()
    assert vp_x(s_c[L.THETA], s_c[L.XI]) <= 0.0
    ae, a_s = sim.sup[L.TR_A1], sim.sub[L.TR_A1]
    tg = float(s0[L.TG])
    rec = output_buffer(n)
    act = row[0]

    def full(record, state=s0, r=row):
        o = out if record else output_buffer(n, record=False)
        return lambda: advance(state.copy(), sim.tissue, sim.vf, sim.sub, sim.sup, r, pl, w, True, o)

    # the batched kernel's lane group: VECTOR copies of the env (times below are per env)
    m = VECTOR
    h0 = lane_array()
    coef, gm, geo = np.empty((m, N_TBCM_COEFS)), np.empty(m), np.empty((m, 6))
    for e in range(m):
        load_lane(h0, e, s0, sim.sub, sim.sup, True, coef, gm, geo)
    rep = lambda a: np.repeat(a[None], m, axis=0)          # noqa: E731
    b_states, b_tissue, b_vf, b_sub, b_sup = rep(s0), rep(sim.tissue), rep(sim.vf), rep(sim.sub), rep(sim.sup)
    b_act, b_pl, b_w = rep(row), rep(pl), rep(w)
    b_use, b_out, b_status = np.ones(m, dtype=bool), np.empty((m, L.N_OUT, n)).transpose(0, 2, 1), np.empty(m, np.int64)
    b_idx = np.arange(m)

    def lane_group():
        advance_block(b_states.copy(), b_tissue, b_vf, b_sub, b_sup, b_act, b_pl, b_w, b_use, b_out, b_status, b_idx)

    parts = {
        "kelvin": lambda: _part_posture(s0, sim.tissue, act, sim.vf, n_post, 0),
        "collision": lambda: _part_posture(s0, sim.tissue, act, sim.vf, n_post, 1),
        "joints": lambda: _part_posture(s0, sim.tissue, act, sim.vf, n_post, 2),
        "rules": lambda: _part_posture(s0, sim.tissue, act, sim.vf, n_post, 3),
        "caches": lambda: _part_posture(s0, sim.tissue, act, sim.vf, n_post, 4),
        "tbcm": lambda: _part_tbcm(s0, cols["psub"], cols["psup"], ae),
        "flow": lambda: _part_flow(cols["ag"], cols["psub"], cols["psup"], ae, a_s, tg),
        "noise": lambda: _part_noise(s0, cols["ug_clean"], w),
        "tracts": lambda: _part_tracts(s0, sim.sub, sim.sup, cols["ug"], pl),
        "record": lambda: _part_record(cols["po"], rec),
        "check": lambda: _part_check(cols["xu"], cols["ug"], cols["p_col"], cols["ag"], cols["po"],
                                     cols["psub"], cols["psup"], cols["u_lips"]),
    }
    extra = {
        "collision, colliding posture": lambda: _part_posture(s_c, sim_c.tissue, row_c[0], sim_c.vf, n_post, 1),
        "full kernel, record": full(True),
        "full kernel, no record": full(False),
        "full kernel, colliding posture": full(True, s_c, row_c),
        "lanes: glottis": lambda: _part_glottis_lanes(h0, m, cols["psub"], cols["psup"], w),
        "lanes: full kernel, record": lane_group,
    }
    everything = {**parts, **extra}
    for f in everything.values():
        f()                                      # compile / load
    best = {k: np.inf for k in everything}
    for _ in range(rounds):                      # interleaved rounds: a slow spell hits all parts
        for k, f in everything.items():
            best[k] = min(best[k], _timed(f))
    ns = {k: 1e9 * v / n for k, v in best.items()}
    for k in ("lanes: glottis", "lanes: full kernel, record"):
        ns[k] /= m                               # per env of the lane group
    tp = core_throughput()
    floors = {}
    for k, o in OPS.items():
        if k == "collision":
            floors[k] = o["chain_steps"] * tp["collision_step"] * o["calls"] * float(colliding)
            continue
        fp = o["fp"] / o.get("vector", 1)
        t = (fp * tp["fp"] + o["div"] * tp["div"] + o["sqrt"] * tp["sqrt"]
             + o["exp"] * tp["exp"] + o["trig"] * tp["trig"] + o.get("stores", 0) * tp["store"])
        # a recursion through the samples cannot beat the latency of its chain
        floors[k] = max(t, o.get("chain_fp", 0) * tp["fp_latency"]) * o["calls"]
    floors["collision, colliding posture"] = OPS["collision"]["chain_steps"] * tp["collision_step"] * 0.2
    # the sample-to-sample chain: no sample can start before the previous one's glottal
    # waves exist, so the kernel cannot be faster than this chain's latency
    chain = CHAIN_FP_OPS * tp["fp_latency"] + tp["div_sqrt_latency"]
    total_parts = sum(ns[k] for k in parts)
    return {
        "platform": platform.platform(), "processor": platform.processor(), "samples_per_round": n,
        "rounds": rounds, "case": "vowel /i/, set I, 800 Pa, noise on, from the state after 0.3 s",
        "colliding_case": f"activation {COLLIDING}", "case_collides": colliding,
        "ns_per_sample": ns, "sum_of_parts_ns": total_parts,
        "overlap_ns": ns["full kernel, record"] - total_parts,
        "floor_ns": floors, "floor_total_ns": sum(floors[k] for k in OPS), "chain_floor_ns": chain,
        "core_ns_per_op": tp, "lanes": m,
    }


LABELS = {
    "kelvin": "posture: Kelvin tissues + forces (K8-K12)",
    "collision": "posture: collision-angle iteration (P12)",
    "joints": "posture: CAJ/CTJ joints, outputs (P7-P18)",
    "rules": "rules (R1-R11)",
    "caches": "per-posture-step caches (damping roots, geometry)",
    "tbcm": "TBCM: geometry, pressures, forces, integration (T1-T13)",
    "flow": "flow (F1-F6)",
    "noise": "aspiration noise (N1-N4)",
    "tracts": "both tracts (W4-W7, 80 junctions)",
    "record": "recording (16 outputs)",
    "check": "finiteness check (per sample)",
    "collision, colliding posture": "(posture: collision iteration, colliding posture)",
}


BEGIN = "<!-- BEGIN PROFILE (scripts/profile_kernel.py --update docs/performance.md) -->"
END = "<!-- END PROFILE -->"


def markdown(doc: dict) -> str:
    ns, fl = doc["ns_per_sample"], doc["floor_ns"]
    lines = ["| part | ns per sample | floor ns | ratio to floor |", "|---|---:|---:|---:|"]
    for k, lab in LABELS.items():
        r = f"{ns[k] / fl[k]:.1f}" if fl[k] > 0 else "-"
        lines.append(f"| {lab} | {ns[k]:.1f} | {fl[k]:.1f} | {r} |")
    lines.append(f"| sum of the parts | {doc['sum_of_parts_ns']:.1f} | {doc['floor_total_ns']:.1f} | "
                 f"{doc['sum_of_parts_ns'] / doc['floor_total_ns']:.1f} |")
    lines.append(f"| sample-to-sample dependency chain (latency) | | {doc['chain_floor_ns']:.1f} | |")
    kf = max(doc["floor_total_ns"], doc["chain_floor_ns"])
    for k in ("full kernel, record", "full kernel, no record"):
        lines.append(f"| **{k}** | **{ns[k]:.1f}** | {kf:.1f} | {ns[k] / kf:.1f} |")
    k = "full kernel, colliding posture"
    lines.append(f"| ({k}) | {ns[k]:.1f} | | |")
    if "lanes: glottis" in ns:
        single = ns["tbcm"] + ns["flow"] + ns["noise"]
        lines.append(f"| batched kernel, lane group of {doc.get('lanes', 4)} envs, per env: glottis (TBCM, flow, noise) "
                     f"| {ns['lanes: glottis']:.1f} | | ({single:.1f} for one env above) |")
        lines.append(f"| batched kernel, lane group of {doc.get('lanes', 4)} envs, per env: full kernel, record "
                     f"| {ns['lanes: full kernel, record']:.1f} | | |")
    tp = doc["core_ns_per_op"]
    lines.append("")
    lines.append(f"Core throughput measured in the same run (ns per independent operation): "
                 f"multiply/add {tp['fp']:.3f}, division {tp['div']:.2f}, sqrt {tp['sqrt']:.2f}, "
                 f"exp {tp['exp']:.2f}, sin+cos {tp['trig']:.2f}, scalar store {tp['store']:.3f}; "
                 f"latencies (ns): dependent "
                 f"multiply or add {tp['fp_latency']:.3f}, sqrt + division {tp['div_sqrt_latency']:.2f}, "
                 f"one collision step {tp['collision_step']:.2f}. The case collides: {doc['case_collides']}.")
    return "\n".join(lines)


def main(argv=None) -> int:
    """The command line (``scripts/profile_kernel.py``): prints the table, writes what is asked."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rounds", type=int, default=20, help="interleaved rounds, best of (default 20)")
    ap.add_argument("--seconds", type=float, default=0.1, help="simulated time per round, s (default 0.1)")
    ap.add_argument("--json", type=Path, default=None, help="write the numbers to this JSON file")
    ap.add_argument("--markdown", type=Path, default=None, help="write the markdown table to this file")
    ap.add_argument("--update", type=Path, default=None,
                    help="replace the table between the PROFILE markers of this file (docs/performance.md)")
    args = ap.parse_args(argv)
    if args.rounds < 1 or args.seconds <= 0:
        ap.error("--rounds and --seconds must be positive")
    doc = profile(args.rounds, args.seconds)
    md = markdown(doc)
    print(md)
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(doc, indent=2))
    if args.markdown:
        args.markdown.parent.mkdir(parents=True, exist_ok=True)
        args.markdown.write_text(md + "\n")
    if args.update:
        text = args.update.read_text()
        a, b = text.index(BEGIN) + len(BEGIN), text.index(END)
        args.update.write_text(text[:a] + "\n" + md + "\n" + text[b:])
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
