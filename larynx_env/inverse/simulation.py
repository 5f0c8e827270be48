"""Training and predictive simulations of the inversion, through the project's fast path.

One voice is a :class:`larynx_env.Simulator` run: the posture model alone for
:data:`POSTURE_S` s (about a fifth of the cost of full phonation; the posture then has
reached its steady state), then phonation for :data:`PHONATION_S` s with the 40 ms onset
ramp, of which the last :data:`larynx_env.inverse.features.SEGMENT_S` s are analysed.
The radiated pressure at 44.1 kHz goes through :func:`larynx_env.inverse.features.features`,
the same code a recording goes through.

:func:`simulate_dataset` draws from the box prior (or from the box restricted by a
:class:`larynx_env.inverse.restriction.PhonationRestriction`), simulates in a process pool
bound to this process (:func:`larynx_env.workers.worker_pool`) or as Ray tasks (a local
instance or a cluster), with a progress bar or log (:class:`larynx_env.progress.Progress`),
and keeps the draws that phonate (the others are kept as ``Dataset.rejected``: they train
the restriction).

Every simulation task runs with single-threaded BLAS (``threadpoolctl``): the features' small
least-squares fit otherwise wakes OpenBLAS's thread pool, which on a loaded 2-core machine
made one voice cost 35 ms of CPU instead of 10 ms (measured 2026-12-23).
"""
from __future__ import annotations

import os
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from threadpoolctl import threadpool_limits

from .. import layout as L
from ..constants import FS, N_TR
from ..progress import Progress
from ..simulator import SimulationError, Simulator, onset_ramp
from ..workers import worker_pool
from .features import FEATURES, segment_samples, voice_features
from .prior import sample_box

__all__ = ["generate_batches", "load_batches", "POSTURE_S", "PHONATION_S", "SimConfig", "simulate_voice",
           "simulate_features", "simulate_dataset", "Dataset", "DERIVED"]

#: posture-only run before phonation, s
POSTURE_S = 0.25
#: phonation run (onset ramp, settling, analysis segment), s
PHONATION_S = 0.35
#: vocal-process half-gap above which a draw is not simulated further, m: 2 mm, about twice
#: the largest gap at which any of 800 box-prior draws phonated (1.1 mm); it skips the
#: phonation run for ~70 % of the box, which cannot phonate
SCREEN_X02 = 2e-3
#: derived quantities of a simulated voice (over the analysis segment)
DERIVED = ("contact_pressure_peak_kpa", "contact_pressure_mean_kpa", "mean_flow_ml_s", "dc_flow_ml_s")


@dataclass(frozen=True)
class SimConfig:
    """How training voices are simulated (stored with a posterior)."""

    noise: bool = True
    variability: object = "typical"
    sex: str = "male"
    model: str = "tbcm"

    def to_dict(self) -> dict:
        return {"noise": self.noise, "variability": self.variability, "sex": self.sex, "model": self.model}


def simulate_voice(theta, vowel: str = "A", seed=None, cfg: SimConfig = SimConfig(), screen: bool = False):
    """Simulate one steady voice of ``theta`` = (LCA, IA, PCA, CT, TA, ps in Pa).

    Returns the phonation outputs ``(n, N_OUT)`` (columns ``larynx_env.layout.OUT_*``;
    bilateral runs have more) at 44.1 kHz, or None with ``screen`` when the posture leaves
    the vocal processes more than :data:`SCREEN_X02` apart. Raises
    :class:`larynx_env.SimulationError` on a blow-up.
    """
    th = np.asarray(theta, dtype=float)
    a = th[:5]
    bilateral = cfg.model != "tbcm"
    sim = Simulator(vowel=vowel, noise=cfg.noise, seed=seed, sex=cfg.sex, model=cfg.model,
                    variability=cfg.variability, bilateral=bilateral)
    act = np.concatenate([a, a]) if bilateral else a
    sim.reset(act)
    po = sim.run_posture(np.repeat(act[None, :], int(round(POSTURE_S * FS)) // 5, axis=0))
    if screen and not bilateral and po[-1, L.PO_X02] > SCREEN_X02:
        return None
    n = int(round(PHONATION_S * FS))
    return sim.run(act[None, :], th[5] * onset_ramp(1, n, N_TR))


def derived_quantities(out: np.ndarray) -> np.ndarray:
    """:data:`DERIVED` of the analysis segment of ``simulate_voice`` outputs: the peak
    contact pressure (kPa; the Hyperfunction task's ``collision`` term divides it by 10 kPa),
    the mean contact pressure (kPa), the mean glottal flow (mL/s) and the minimum flow (DC
    flow, mL/s; its ``incomplete_closure`` term divides it by 200 mL/s)."""
    seg = out[-segment_samples():]
    ug = seg[:, L.OUT_UG]
    pc = seg[:, L.OUT_PCOL]
    return np.array([1e-3 * max(0.0, float(np.max(pc))), 1e-3 * float(np.mean(pc)), 1e6 * float(np.mean(ug)),
                     1e6 * float(np.min(ug))])


def simulate_features(theta, vowel: str = "A", seed=None, cfg: SimConfig = SimConfig(), derived: bool = False,
                      screen: bool = False):
    """Features (calibrated, :data:`FEATURES`) of one simulated voice.

    Returns ``(features or None, problem or None)``, plus the :data:`DERIVED` quantities
    (NaN when the run failed) with ``derived``. ``screen``: see :func:`simulate_voice`.
    """
    try:
        out = simulate_voice(theta, vowel, seed, cfg, screen=screen)
        if out is None:
            res = (None, "screened: vocal processes apart")
            return res + (np.full(len(DERIVED), np.nan),) if derived else res
    except SimulationError as exc:
        res = (None, f"simulation error: {exc}")
        return res + (np.full(len(DERIVED), np.nan),) if derived else res
    x, prob = voice_features(out[:, L.OUT_PO], calibrated=True)
    if derived:
        return x, prob, derived_quantities(out)
    return x, prob


def _chunk(args):
    """Worker task: features of a block of draws (rows of theta, their seeds), NaN rows where
    unvoiced, the derived quantities, and the task's CPU time (s), with single-threaded BLAS."""
    theta, seeds, vowel, cfg, with_derived, screen = args
    c0 = time.process_time()
    xs = np.full((len(theta), len(FEATURES)), np.nan)
    ds = np.full((len(theta), len(DERIVED)), np.nan)
    with threadpool_limits(limits=1, user_api="blas"):
        for i, (th, s) in enumerate(zip(theta, seeds)):
            r = simulate_features(th, vowel, int(s), cfg, derived=with_derived, screen=screen)
            if r[0] is not None:
                xs[i] = r[0]
            if with_derived:
                ds[i] = r[2]
    return xs, ds, time.process_time() - c0


@dataclass
class Dataset:
    """Simulated training or test voices.

    Attributes
    ----------
    theta : (n, 6) accepted draws; x : (n, len(FEATURES)) their features;
    vowel : (n,) vowel codes; seed : (n,) noise seeds; derived : (n, 4) or None;
    n_drawn : draws simulated (accepted and rejected) per vowel; cpu_s : CPU time of the
    simulations (all processes, Ray workers included), s; wall_s : wall time, s;
    rejected : (k, 6) the simulated draws that did not phonate (or None);
    rejected_vowel : (k,) their vowels; n_proposed : box draws examined per vowel (more than
    ``n_drawn`` when a restriction rejected some before simulation; equal otherwise).
    """

    theta: np.ndarray
    x: np.ndarray
    vowel: np.ndarray
    seed: np.ndarray
    derived: np.ndarray | None
    n_drawn: dict
    cpu_s: float
    wall_s: float
    rejected: np.ndarray | None = None
    rejected_vowel: np.ndarray | None = None
    n_proposed: dict | None = None

    def __post_init__(self):
        if self.n_proposed is None:
            self.n_proposed = dict(self.n_drawn)

    def save(self, path) -> None:
        rej = np.zeros((0, 6)) if self.rejected is None else self.rejected
        rv = np.zeros(0, dtype="U4") if self.rejected_vowel is None else self.rejected_vowel.astype("U4")
        np.savez_compressed(path, theta=self.theta, x=self.x, vowel=self.vowel.astype("U4"), seed=self.seed,
                            derived=np.zeros((0, len(DERIVED))) if self.derived is None else self.derived,
                            n_drawn_vowels=np.array(list(self.n_drawn), dtype="U4"),
                            n_drawn=np.array(list(self.n_drawn.values())),
                            n_proposed=np.array([self.n_proposed.get(v, 0) for v in self.n_drawn]),
                            cpu_s=self.cpu_s, wall_s=self.wall_s, rejected=rej, rejected_vowel=rv)

    @classmethod
    def load(cls, path) -> "Dataset":
        z = np.load(path, allow_pickle=False)
        d = z["derived"]
        vows = z["n_drawn_vowels"].tolist()
        rej = z["rejected"] if "rejected" in z.files else None
        return cls(theta=z["theta"], x=z["x"], vowel=z["vowel"], seed=z["seed"], derived=d if d.size else None,
                   n_drawn=dict(zip(vows, z["n_drawn"].tolist())),
                   cpu_s=float(z["cpu_s"]), wall_s=float(z["wall_s"]),
                   rejected=rej, rejected_vowel=z["rejected_vowel"] if rej is not None else None,
                   n_proposed=dict(zip(vows, z["n_proposed"].tolist())) if "n_proposed" in z.files else None)

    @classmethod
    def concat(cls, parts) -> "Dataset":
        parts = list(parts)
        nd: dict = {}
        npro: dict = {}
        for p in parts:
            for k, v in p.n_drawn.items():
                nd[k] = nd.get(k, 0) + int(v)
            for k, v in p.n_proposed.items():
                npro[k] = npro.get(k, 0) + int(v)
        der = None if any(p.derived is None for p in parts) else np.concatenate([p.derived for p in parts])
        has_rej = all(p.rejected is not None for p in parts)
        rej = np.concatenate([p.rejected for p in parts]) if has_rej else None
        rv = np.concatenate([p.rejected_vowel for p in parts]) if has_rej else None
        return cls(np.concatenate([p.theta for p in parts]), np.concatenate([p.x for p in parts]),
                   np.concatenate([p.vowel for p in parts]), np.concatenate([p.seed for p in parts]), der, nd,
                   sum(p.cpu_s for p in parts), sum(p.wall_s for p in parts), rej, rv, npro)

    def select(self, mask) -> "Dataset":
        """The accepted voices ``mask`` selects (the record of rejected draws is kept)."""
        d = None if self.derived is None else self.derived[mask]
        return Dataset(self.theta[mask], self.x[mask], self.vowel[mask], self.seed[mask], d, dict(self.n_drawn),
                       self.cpu_s, self.wall_s, self.rejected, self.rejected_vowel, dict(self.n_proposed))

    def __len__(self) -> int:
        return len(self.theta)


def _draw_proposal(n: int, vowel: str, rng: np.random.Generator, proposal, block: int = 20000):
    """``n`` box draws for ``vowel`` that ``proposal`` accepts (all box draws without one), and
    the number of box draws examined (up to the last one kept)."""
    if proposal is None:
        return sample_box(n, rng), int(n)
    out, seen, got = [], 0, 0
    while got < n:
        th = sample_box(block, rng)
        idx = np.flatnonzero(proposal.accept(th, vowel))[:n - got]
        seen += block if got + len(idx) < n else int(idx[-1]) + 1
        out.append(th[idx])
        got += len(idx)
    return np.concatenate(out), seen


def _run_pool(jobs, workers, cfg, bar):
    results = [None] * len(jobs)
    if workers <= 1:
        for k, j in enumerate(jobs):
            results[k] = _chunk(j)
            bar.update(len(j[0]))
        return results
    from concurrent.futures import as_completed
    with threadpool_limits(limits=1, user_api="blas"):
        simulate_features(np.array([0.5, 0.5, 0.0, 0.1, 0.25, 800.0]), "A", 0, cfg)   # compile before forking
    with worker_pool(workers) as ex:
        futs = {ex.submit(_chunk, j): k for k, j in enumerate(jobs)}
        for f in as_completed(futs):
            results[futs[f]] = f.result()
            bar.update(len(jobs[futs[f]][0]))
    return results


def _run_ray(jobs, address, bar, log=print):
    """The chunks as Ray tasks: on a local instance (``address`` True or "local") or on the
    cluster at ``address`` ("auto", "host:port", "ray://..."); at most 2 tasks per CPU in flight."""
    try:
        import ray
    except ImportError as exc:
        raise RuntimeError("ray: Ray is not installed; install the optional extra: pip install 'larynx-env[ray]'"
                           ) from exc
    root = str(Path(__file__).resolve().parents[2])
    pp = os.environ.get("PYTHONPATH", "")
    runtime_env = {"env_vars": {"PYTHONPATH": root + (os.pathsep + pp if pp else "")}}
    started = not ray.is_initialized()
    if started:
        if isinstance(address, str) and address != "local":
            ray.init(address=address, runtime_env=runtime_env, log_to_driver=False)
        else:
            ray.init(runtime_env=runtime_env, include_dashboard=False, log_to_driver=False)
    results = [None] * len(jobs)
    try:
        cpus = max(1, int(ray.cluster_resources().get("CPU", 1)))
        log(f"ray: {'cluster ' + address if isinstance(address, str) and address != 'local' else 'local instance'}"
            f" with {cpus} CPU(s)")
        remote = ray.remote(num_cpus=1)(_chunk)
        todo = iter(range(len(jobs)))
        pending = {}
        for k in todo:
            pending[remote.remote(jobs[k])] = k
            if len(pending) >= 2 * cpus:
                break
        while pending:
            ready, _ = ray.wait(list(pending), num_returns=1)
            for ref in ready:
                k = pending.pop(ref)
                results[k] = ray.get(ref)
                bar.update(len(jobs[k][0]))
                nxt = next(todo, None)
                if nxt is not None:
                    pending[remote.remote(jobs[nxt])] = nxt
    finally:
        if started:
            ray.shutdown()
    return results


def simulate_dataset(n_draws: int, vowels=("A", "i"), seed: int = 0, workers: int = 1, cfg: SimConfig = SimConfig(),
                     theta: np.ndarray | None = None, with_derived: bool = False, chunk: int = 200,
                     progress: str = "auto", desc: str = "simulate", proposal=None, ray=None,
                     log=print) -> Dataset:
    """Simulate ``n_draws`` prior draws per vowel and keep those that phonate.

    Parameters
    ----------
    n_draws : int
        Draws simulated per vowel.
    seed : int
        Draws and seeds come from ``numpy.random.default_rng(seed)`` (reproducible for a
        seed whatever ``workers`` or ``ray`` is).
    theta : ndarray, optional
        Replaces the draws (the same rows for each vowel; they are not screened).
    proposal : PhonationRestriction, optional
        Simulate only box draws it accepts (:mod:`larynx_env.inverse.restriction`); box
        draws are always screened by the posture (:data:`SCREEN_X02`).
    workers : int
        Processes of a :func:`larynx_env.workers.worker_pool` (in this process for 1).
    ray : None, True, "local" or str
        Run the blocks of ``chunk`` draws as Ray tasks instead: True or "local" starts a
        local instance, another string is the address of a cluster ("auto", "host:port").
    progress : str
        :class:`larynx_env.progress.Progress` mode (a bar or log lines).
    """
    rng = np.random.default_rng(seed)
    vowels = tuple(vowels)
    jobs, n_proposed = [], {}
    for v in vowels:
        if theta is None:
            th, n_proposed[v] = _draw_proposal(n_draws, v, rng, proposal)
        else:
            th = np.asarray(theta, dtype=float)
            n_proposed[v] = len(th)
        seeds = rng.integers(0, 2 ** 31 - 1, size=len(th))
        for a in range(0, len(th), chunk):
            jobs.append((th[a:a + chunk], seeds[a:a + chunk], v, cfg, with_derived, theta is None))
    total = sum(len(j[0]) for j in jobs)
    cpu0, t0 = time.process_time(), time.monotonic()
    with Progress(total, desc, unit="sims", mode=progress) as bar:
        if ray:
            results = _run_ray(jobs, ray, bar, log=log)
        else:
            results = _run_pool(jobs, workers, cfg, bar)
    X = np.concatenate([r[0] for r in results])
    D = np.concatenate([r[1] for r in results])
    TH = np.concatenate([j[0] for j in jobs])
    S = np.concatenate([j[1] for j in jobs])
    V = np.concatenate([np.full(len(j[0]), j[2], dtype="U4") for j in jobs])
    ok = np.all(np.isfinite(X), axis=1)
    n_drawn = {v: int(np.sum(V == v)) for v in vowels}
    cpu = (time.process_time() - cpu0) + (0.0 if workers <= 1 and not ray else sum(r[2] for r in results))
    return Dataset(TH[ok], X[ok], V[ok], S[ok], D[ok] if with_derived else None, n_drawn,
                   cpu, time.monotonic() - t0, TH[~ok], V[~ok], n_proposed)


def generate_batches(out_dir, n_batches: int, draws_per_batch: int, vowels=("A", "i"), seed: int = 0,
                     workers: int = 1, cfg: SimConfig = SimConfig(), log=print, proposal=None, ray=None,
                     stream: int = 0) -> list:
    """Simulate batches ``batch_<k>.npz`` into ``out_dir`` (resumable: existing ones are kept).

    Batch ``k`` is :func:`simulate_dataset` of ``draws_per_batch`` draws per vowel (from
    ``proposal`` when given) with seed ``seed * 1_000_003 + stream * 10_007 + k``: the same
    arguments give the same files; ``stream`` separates independent sets of batches (the
    first round, the restricted rounds, the held-out set). Returns their paths.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for k in range(int(n_batches)):
        p = out / f"batch_{k:04d}.npz"
        if not p.exists():
            d = simulate_dataset(draws_per_batch, vowels, seed=seed * 1_000_003 + stream * 10_007 + k,
                                 workers=workers, cfg=cfg, proposal=proposal, ray=ray, log=log,
                                 desc=f"simulate {out.name} batch {k + 1}/{n_batches}")
            tmp = out / f"batch_{k:04d}.tmp.npz"
            d.save(tmp)
            tmp.replace(p)
            log(f"{out.name} batch {k}: {len(d)} phonating of {sum(d.n_drawn.values())} simulated "
                f"({sum(d.n_proposed.values())} box draws examined), {d.cpu_s:.0f} CPU s, {d.wall_s:.0f} s wall")
        paths.append(p)
    return paths


def load_batches(out_dir) -> Dataset:
    """All ``batch_*.npz`` of ``out_dir`` concatenated, in order."""
    paths = sorted(Path(out_dir).glob("batch_[0-9][0-9][0-9][0-9].npz"))
    if not paths:
        raise FileNotFoundError(f"no batch_*.npz simulations in {out_dir}")
    return Dataset.concat(Dataset.load(p) for p in paths)
