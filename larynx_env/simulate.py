"""One-call phonation simulation: ``larynx_env.simulate()``."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from . import layout as L
from .constants import FS, N_TR
from .measures import voice_measures
from .physics.bilateral import check_model, is_bilateral, side_fields, split_sides
from .physics.bilateral_kernel import BI_N_OUT
from .presets import get_lesion
from .simulator import Simulator, onset_ramp
from .validation import activation_schedule, check_seed, positive_duration, pressure_series

__all__ = ["simulate", "SimulationResult", "MAX_DURATION", "STREAM_CHUNK"]

#: longest ``simulate()`` run, s: its result holds 16 float64 signals and the time per sample,
#: 6.0 MB per simulated second (3.35 GiB for 600 s); longer studies drive :class:`Simulator` in parts
MAX_DURATION = 600.0
#: runs longer than this many samples (10 s) are simulated in chunks of it, written into the
#: result as they finish, so that memory stays at the result plus one chunk
STREAM_CHUNK = int(10 * FS)


@dataclass
class SimulationResult:
    """Per-sample signals of a phonation run at fs = 44.1 kHz (SI units).

    Attributes
    ----------
    t : time of each sample, s (n / fs, n = 1, 2, ...).
    ag, am, a_pgo : total, membranous and posterior glottal areas, m².
    ug : total glottal flow (with aspiration noise when on), m³/s.
    ug_clean : glottal flow without the noise component, m³/s.
    po : radiated pressure at the lips (W5c), Pa.
    psub, psup : sub- and supraglottal pressures at the glottis, Pa.
    pl : lung pressure fed to the subglottal tract, Pa.
    xu, xl, xb : upper, lower and body mass positions (half-widths), m.
    strain : VF strain (fraction); x02 : VP half-width, m.
    p_col : mean contact pressure, Pa; u_lips : lip volume velocity, m³/s.
    fs : sampling rate, Hz. vowel : vowel code. activation : activation rows used
    (bilateral runs: 10 columns, the left side's LCA..TA then the right side's).

    Bilateral runs (``activation={"left": ..., "right": ...}``, ``model="atbcm"`` or a
    ``lesion``) also carry per-side signals, each side in its own lateral coordinate
    (positive = away from the midline): ``xu_left``, ``xu_right``, ``xl_*``, ``xb_*`` (m),
    ``strain_*``, ``x02_*`` (m), ``a_pgo_*`` (that side's full PGO area, m²) and
    ``alpha_u_*`` (upper contact fraction); ``xu``, ``xl``, ``xb``, ``strain`` and ``x02``
    are then the means of the two sides and ``a_pgo`` the mean PGO area the flow uses.
    ``model`` names the variant, ``lesion`` the lesion applied (``None`` for none).
    """

    t: np.ndarray
    ag: np.ndarray
    am: np.ndarray
    a_pgo: np.ndarray
    ug: np.ndarray
    ug_clean: np.ndarray
    po: np.ndarray
    psub: np.ndarray
    psup: np.ndarray
    pl: np.ndarray
    xu: np.ndarray
    xl: np.ndarray
    xb: np.ndarray
    strain: np.ndarray
    x02: np.ndarray
    p_col: np.ndarray
    u_lips: np.ndarray
    fs: float = FS
    vowel: str = "A"
    activation: np.ndarray = field(default=None, repr=False)
    state: np.ndarray = field(default=None, repr=False)
    model: str = "tbcm"
    bilateral: bool = False
    lesion: object = None
    xu_left: np.ndarray = field(default=None, repr=False)
    xu_right: np.ndarray = field(default=None, repr=False)
    xl_left: np.ndarray = field(default=None, repr=False)
    xl_right: np.ndarray = field(default=None, repr=False)
    xb_left: np.ndarray = field(default=None, repr=False)
    xb_right: np.ndarray = field(default=None, repr=False)
    strain_left: np.ndarray = field(default=None, repr=False)
    strain_right: np.ndarray = field(default=None, repr=False)
    x02_left: np.ndarray = field(default=None, repr=False)
    x02_right: np.ndarray = field(default=None, repr=False)
    a_pgo_left: np.ndarray = field(default=None, repr=False)
    a_pgo_right: np.ndarray = field(default=None, repr=False)
    alpha_u_left: np.ndarray = field(default=None, repr=False)
    alpha_u_right: np.ndarray = field(default=None, repr=False)

    @classmethod
    def from_output(cls, out: np.ndarray, first_sample: int = 1, t: np.ndarray | None = None,
                    **kw) -> "SimulationResult":
        n = out.shape[0]
        if t is None:                               # sample times (the caller's, when it has them)
            t = np.arange(float(first_sample), float(first_sample + n)) / FS
        cols = np.ascontiguousarray(out.T)          # one transposing copy; columns become views
        c = cols.__getitem__
        if out.shape[1] > L.N_OUT:                  # bilateral run: per-side columns follow
            kw = {**side_fields(cols), "bilateral": True, **kw}
        return cls(t=t, ag=c(L.OUT_AG), am=c(L.OUT_AM), a_pgo=c(L.OUT_APGO), ug=c(L.OUT_U),
                   ug_clean=c(L.OUT_UG), po=c(L.OUT_PO), psub=c(L.OUT_PSUB), psup=c(L.OUT_PSUP),
                   pl=c(L.OUT_PL), xu=c(L.OUT_XU), xl=c(L.OUT_XL), xb=c(L.OUT_XB),
                   strain=c(L.OUT_STRAIN), x02=c(L.OUT_X02), p_col=c(L.OUT_PCOL),
                   u_lips=c(L.OUT_ULIPS), **kw)

    def measures(self, start=None, end=None) -> dict:
        """Voice measures of this run (:func:`larynx_env.voice_measures`)."""
        return voice_measures(self, start=start, end=end)

    def to_wav(self, path, signal: str = "po", normalize: bool = True) -> None:
        """Write a signal (default the radiated pressure) as a 16-bit mono WAV at 44.1 kHz.

        With ``normalize`` the signal is mean-removed and scaled to 0.9 of full scale.
        """
        from scipy.io import wavfile
        x = np.asarray(getattr(self, signal), dtype=float)
        x = x - x.mean()
        peak = np.max(np.abs(x)) if x.size else 0.0
        if normalize and peak > 0:
            x = 0.9 * x / peak
        x = np.clip(x, -1.0, 1.0)
        wavfile.write(str(path), int(self.fs), (x * 32767).astype(np.int16))


def _activation_rows(activation, n: int, t: np.ndarray, name: str = "activation"):
    """Activation rows (n or 1, 5) of one side and the initial activation (5,)."""
    if callable(activation) and not isinstance(activation, (dict, np.ndarray)):
        k_post = np.arange(5, n + 1, 5)
        rows_post = activation_schedule(activation, k_post / FS, name=name)
        rows = np.zeros((n, 5))
        if len(k_post):
            # hold each posture-step value over its 5 samples; only rows at n % 5 == 0 are read
            rows[k_post - 1] = rows_post
        return rows, activation_schedule(activation, np.zeros(1), name=name)[0]
    rows = activation_schedule(activation, t, name=name)
    return rows, rows[0]


def format_bytes(n: float) -> str:
    """``n`` bytes in binary units (KiB ... PiB), three significant digits."""
    for unit, k in (("PiB", 2 ** 50), ("TiB", 2 ** 40), ("GiB", 2 ** 30), ("MiB", 2 ** 20)):
        if n >= k:
            return f"{n / k:.3g} {unit}"
    return f"{n / 1024:.3g} KiB"


def result_bytes(n_samples: int, n_out: int = L.N_OUT) -> int:
    """Memory of a :class:`SimulationResult` of ``n_samples`` samples (its ``n_out`` signals and ``t``), bytes."""
    return int(n_samples) * 8 * (n_out + 1)


def simulation_duration(duration, n_out: int = L.N_OUT) -> float:
    """A valid ``simulate()`` duration: finite, > 0 and at most :data:`MAX_DURATION` s.

    The error for a longer one names ``duration`` and the memory its result of ``n_out``
    signals would need.
    """
    d = positive_duration(duration)
    if d > MAX_DURATION:
        need = result_bytes(int(round(d * FS)), n_out)
        raise ValueError(f"duration: {d:g} s is longer than the maximum of {MAX_DURATION:g} s; its result would "
                         f"need {format_bytes(need)} of memory ({n_out} float64 signals x {round(d * FS):,} "
                         f"samples). Simulate in parts with larynx_env.Simulator.run (its state carries over)")
    return d


def _ramped(pl: np.ndarray, onset: int) -> np.ndarray:
    """``pl * onset_ramp(1, len(pl), onset)``, in place: only the ramp's samples are multiplied
    (the factor is 1 after them)."""
    m = min(pl.shape[0], onset - 1)
    if onset > 0 and m > 0:
        pl[:m] *= onset_ramp(1, m, onset)
    return pl


def run_streamed(sim, rows: np.ndarray, pl: np.ndarray, progress=None, chunk: int | None = None) -> np.ndarray:
    """``sim.run(rows, pl)`` in chunks of ``chunk`` samples (default :data:`STREAM_CHUNK`).

    Each chunk's outputs are copied into one signal-major buffer as it finishes, so memory
    stays at the result plus one chunk; the result equals one ``sim.run`` call bit for bit
    (the state carries over). Runs of at most one chunk are one call. ``progress(done, n)``
    is called after each chunk. Returns the outputs ``(n, n_out)`` (a transposed view).
    """
    n = pl.shape[0]
    chunk = int(chunk or STREAM_CHUNK)
    if n <= chunk:
        out = sim.run(rows, pl)
        if progress is not None:
            progress(n, n)
        return out
    cols = None
    for a in range(0, n, chunk):
        b = min(n, a + chunk)
        o = sim.run(rows if rows.shape[0] == 1 else rows[a:b], pl[a:b])
        if cols is None:
            cols = np.empty((o.shape[1], n))
        cols[:, a:b] = o.T
        del o
        if progress is not None:
            progress(b, n)
    return cols.T


def simulate(activation, ps=800.0, vowel: str = "a", duration: float = 0.6, noise: bool = True,
             seed=None, params: str | None = None, onset: int = N_TR, sex: str = "male",
             tract_set: str | None = None, model: str = "tbcm", lesion=None,
             variability=None, progress=None) -> SimulationResult:
    """Simulate phonation from rest (docs/model.md §9).

    Parameters
    ----------
    activation : 5 floats, mapping, array (n, 5) or callable
        Activations in [0, 1] of LCA, IA, PCA, CT, TA: constant; a mapping by muscle name;
        an array with one row per sample (n = round(duration * fs)); or a callable of time
        (s) returning 5 numbers, evaluated at the posture steps (every 5th sample).
    ps : float, array (n,) or callable
        Lung pressure P_L, Pa (the paper's "subglottal pressure"; 0-10 kPa), constant,
        per sample or a callable of time. The onset ramp (S1) multiplies it.
    vowel : str
        Vowel code or alias; ``"none"`` = non-interactive tract. Default ``"a"`` (= ``"A"``, /ɑ/).
    duration : float
        Simulated time, s, in (0, :data:`MAX_DURATION`] (600 s). Runs longer than 10 s
        are simulated in chunks copied into the result as they finish (:func:`run_streamed`),
        so memory stays near the result's size (6.0 MB per simulated second; 3.35 GiB for
        600 s).
    noise : bool
        Aspiration noise (N1-N5).
    seed : int, optional
        Seed of the noise generator: None, a non-negative integer, or a ``numpy.random.Generator``.
    params : str, optional
        Tissue stress parameter set.
    onset : int
        Onset ramp length N_tr in samples (default 1764 = 40 ms; 0 = no ramp).
    sex, tract_set : see :class:`larynx_env.simulator.Simulator` (``sex="female"`` selects the
        female tract ``"female1998"`` unless ``tract_set`` is given).
    model : {"tbcm", "atbcm"}
        ``"tbcm"`` (default): docs/model.md's model (per side for bilateral runs); ``"atbcm"``:
        the authors' asymmetric code, constants and all (ASYMMETRY.md E1-E6; always bilateral).
    lesion : str, Lesion or mapping, optional
        A lesion of :mod:`larynx_env.presets` (e.g. ``"left_rln"``) masking or scaling one
        side's activations (the run becomes bilateral). ``activation`` may also be
        ``{"left": A, "right": B}``, each side in any of the forms above: the bilateral
        model with two posture models and two folds (ASYMMETRY.md).
    variability : None, "typical" or mapping, optional
        Physiological variability (:mod:`larynx_env.variability`), seeded by ``seed``;
        None (default) is exactly the deterministic model.
    progress : callable, optional
        Called as ``progress(samples_done, samples_total)`` after each chunk (``larynx-sim``
        drives a :class:`larynx_env.progress.Progress` with it for long runs).

    Returns
    -------
    SimulationResult

    Raises
    ------
    ValueError
        Invalid activation, pressure, vowel, duration or seed (the message names the parameter).
    SimulationError
        Numerical blow-up, with the time it happened.
    """
    check_model(model)
    bilateral = is_bilateral(activation) or model != "tbcm" or lesion is not None
    d = simulation_duration(duration, BI_N_OUT if bilateral else L.N_OUT)
    check_seed(seed)
    n = int(round(d * FS))
    t = np.arange(1.0, n + 1.0) / FS                 # (float indices: the same values, faster)
    if not bilateral:                                                               # symmetric fast path
        rows, a_init = _activation_rows(activation, n, t)
        pl = _ramped(pressure_series(ps, t), onset)
        sim = Simulator(vowel=vowel, params=params, noise=noise, seed=seed, sex=sex, tract_set=tract_set,
                        variability=variability)
        sim.reset(a_init)
        out = run_streamed(sim, rows, pl, progress)
        return SimulationResult.from_output(out, t=t, vowel=sim.vowel, activation=rows, state=sim.get_state())
    les = get_lesion(lesion)
    sides = [_activation_rows(a, n, t, name=f"activation[{k!r}]")
             for k, a in zip(("left", "right"), split_sides(activation))]
    m = max(r.shape[0] for r, _ in sides)
    rows = np.hstack([np.broadcast_to(r, (m, 5)) for r, _ in sides])
    a_init = np.concatenate([a for _, a in sides])
    if les is not None:
        rows, a_init = les.apply(rows), les.apply(a_init[None, :])[0]
    pl = _ramped(pressure_series(ps, t), onset)
    sim = Simulator(vowel=vowel, params=params, noise=noise, seed=seed, sex=sex, tract_set=tract_set,
                    bilateral=True, model=model, variability=variability)
    sim.reset(a_init)
    out = run_streamed(sim, rows, pl, progress)
    return SimulationResult.from_output(out, t=t, vowel=sim.vowel, activation=rows, state=sim.get_state(),
                                        model=model, lesion=None if les is None else les.name)
