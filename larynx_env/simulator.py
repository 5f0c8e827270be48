"""Stateful phonation simulator driven in chunks (used by ``simulate`` and the environments)."""
from __future__ import annotations

from functools import lru_cache

import numpy as np

from . import layout as L
from .constants import FS, N_TR, TABLE
from .physics import bilateral_kernel as K
from .physics.bilateral import check_model, is_bilateral, model_parameters, pgo_atbcm, split_sides
from .physics.kernel import advance, init_state
from .physics.normal import standard_normal_into
from .physics.posture_model import posture_advance
from .physics.record import output_buffer
from .physics.tissue import N_TISSUE_PARAMS, N_TISSUES, tissue_parameters
from .variability import VariabilityProcess, variability_levels
from .validation import activation_vector, check_seed, kernel_array
from .vocal_tracts import atbcm_supraglottal, set_vowel, tract_pair, tract_set_for

SEXES = ("male", "female")


class SimulationError(RuntimeError):
    """The simulation produced a non-finite or unphysical state.

    Attributes
    ----------
    time : float
        Simulated time (s) of the first bad sample.
    signal : str or None
        The output signal (a :class:`larynx_env.SimulationResult` attribute) or state
        entry (:func:`larynx_env.layout.state_name`) found bad first, if known.
    """

    def __init__(self, message: str, time: float, signal: str | None = None):
        super().__init__(message)
        self.time = time
        self.signal = signal


def divergence_error(t0: float, bad: int, state=None, outputs=None) -> SimulationError:
    """The error for a blow-up at sample index ``bad`` of a chunk that started at time ``t0``.

    ``state`` (the state left at that sample) and ``outputs`` (that sample's row of
    outputs, columns ``layout.OUT_*``) name the signal: the non-finite outputs, else the
    non-finite state entries, else the runaway quantity (|x_u| >= 1 m or |U| >= 1 m³/s).
    """
    t_bad = t0 + (bad + 1) / FS
    what, names = "non-finite or runaway state", []
    if outputs is not None:        # (a bilateral row has further columns, a state two blocks: named by index)
        names = [L.OUT_NAMES[j] if j < len(L.OUT_NAMES) else f"output {j}"
                 for j in np.flatnonzero(~np.isfinite(np.asarray(outputs)))]
    if not names and state is not None:
        names = [L.state_name(int(i)) if i < L.STATE_SIZE else f"right {L.state_name(int(i) - L.STATE_SIZE)}"
                 for i in np.flatnonzero(~np.isfinite(state))]
    if names:
        what = "non-finite " + ", ".join(names[:6]) + (f" (+{len(names) - 6} more)" if len(names) > 6 else "")
    elif state is not None:
        names = ["xu"] if not abs(state[L.XU]) < 1.0 else ["ug"]
        what = f"runaway {names[0]} (|xu| >= 1 m or |ug| >= 1 m^3/s)"
    return SimulationError(f"simulation diverged at t = {t_bad:.6f} s: {what}", time=t_bad,
                           signal=names[0] if names else None)


def posture_divergence_error(t: float) -> SimulationError:
    return SimulationError(f"posture model diverged at t = {t:.6f} s", time=t)


def vf_dimensions(sex: str = "male") -> np.ndarray:
    """Rest dimensions [L0, T0, D_muc, D_lig, D_mus] (m) of the TBCM (R0)."""
    if sex not in SEXES:
        raise ValueError(f"sex: expected one of {SEXES}, got {sex!r}")
    return np.array([TABLE[f"{k}_{sex}"] for k in ("L0", "T0", "Dmuc", "Dlig", "Dmus")])


def onset_ramp(first_sample: int, n: int, n_tr: int = N_TR) -> np.ndarray:
    """Lung-pressure onset factor sin(pi/2 n/N_tr) for samples first_sample..first_sample+n-1 (S1, 1-based)."""
    ramp = np.ones(n)
    m = min(n, n_tr - first_sample)          # samples with index < n_tr
    if n_tr > 0 and m > 0:
        ramp[:m] = _ramp_part(int(first_sample), int(m), int(n_tr))
    return ramp


@lru_cache(maxsize=32)
def _ramp_part(first_sample: int, m: int, n_tr: int) -> np.ndarray:
    """The ramp's ``m`` samples before ``n_tr`` from ``first_sample`` (cached, read-only:
    simulations and episodes start with the same ones)."""
    part = np.sin(0.5 * np.pi * np.arange(first_sample, first_sample + m) / n_tr)
    part.flags.writeable = False
    return part


class Simulator:
    """The phonation model as a state machine advanced by chunks of samples.

    Parameters
    ----------
    vowel : str
        Vowel code or alias (``larynx_env.VOWELS``), ``"none"`` for the non-interactive tract.
    params : str, optional
        Tissue stress parameter set (default ``"Alzamendi2020"``).
    noise : bool
        Aspiration noise on/off (N1-N5).
    seed : int or numpy.random.Generator, optional
        Seed of the noise generator.
    sex : {"male", "female"}
        TBCM rest dimensions and, unless ``tract_set`` is given, the supraglottal tables
        (as the authors' ``gender``); female is outside the paper's validation (D33).
    tract_set : str, optional
        Supraglottal tables (``larynx_env.vocal_tracts.TRACT_SETS``); default None: the set
        matching ``sex``, ``"story2008"`` (the paper's male tables) or ``"female1998"``.
        An explicit set wins (e.g. female folds in the male tract).
    bilateral : bool
        Two posture models and two folds driven by rows of 10 activations (left, right):
        returns a :class:`BilateralSimulator`.
    model : {"tbcm", "atbcm"}
        ``"atbcm"`` (implies ``bilateral``) is the authors' asymmetric code, constants and
        all (ASYMMETRY.md E1-E6); ``"tbcm"`` uses docs/model.md's constants.
    variability : None, "typical", mapping or VariabilityLevels
        Physiological variability of the inputs (:mod:`larynx_env.variability`); None
        (default) leaves them exactly as given. Its generator is spawned from the noise
        generator: assigning :attr:`rng` restarts it too.
    """

    STATE_SIZE = L.STATE_SIZE
    bilateral = False

    def __new__(cls, *args, bilateral: bool = False, model: str = "tbcm", **kw):
        if cls is Simulator and (bilateral or model != "tbcm"):
            return super().__new__(BilateralSimulator)
        return super().__new__(cls)

    def __init__(self, vowel: str = "A", params: str | None = None, noise: bool = True, seed=None,
                 sex: str = "male", tract_set: str | None = None, bilateral: bool = False, model: str = "tbcm",
                 variability=None):
        self.variability = variability_levels(variability)
        self._var = None
        self.tract_set = tract_set_for(sex, tract_set)
        self.vowel = set_vowel(vowel, self.tract_set)
        self.tissue = tissue_parameters(params)
        self.vf = vf_dimensions(sex)
        self.sub, self.sup = tract_pair(self.vowel, self.tract_set)
        self.noise = bool(noise)
        seed = check_seed(seed)
        self.rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
        self.state = np.zeros(self.STATE_SIZE)
        self.reset()

    # ------------------------------------------------------------------ generators
    @property
    def rng(self) -> np.random.Generator:
        """Generator of the aspiration noise; assigning one also restarts the variability."""
        return self._rng

    @rng.setter
    def rng(self, rng: np.random.Generator) -> None:
        self._rng = rng
        if self.variability is not None:
            # spawning does not advance the noise stream: the noise draws stay those of variability=None
            self._var = VariabilityProcess(self.variability, rng.spawn(1)[0])

    def kernel_inputs(self, activation_rows: np.ndarray, pl: np.ndarray):
        """``(act, pl, w)`` for the kernel's next ``len(pl)`` samples: the noise draws, and the
        inputs with the variability applied (unchanged without it)."""
        n = pl.shape[0]
        w = standard_normal_into(self._rng, np.empty(n)) if self.noise else np.zeros(n)   # N1
        return self.perturb(activation_rows, pl, w)

    def perturb(self, activation_rows: np.ndarray, pl: np.ndarray, w: np.ndarray):
        """The variability applied to the next ``len(pl)`` samples' inputs (unchanged without it)."""
        if self._var is None:
            return activation_rows, pl, w
        return self._var.inputs(self.n_samples + 1, activation_rows, pl, w)

    def perturb_posture(self, activation_rows: np.ndarray) -> np.ndarray:
        """The variability applied to the next posture steps' activation rows (unchanged without it)."""
        return activation_rows if self._var is None else self._var.posture_rows(activation_rows)

    # ------------------------------------------------------------------ state
    def reset(self, activation=None) -> None:
        """Initial state (S0) with the TA activation of ``activation`` (default 0)."""
        a_ta = 0.0 if activation is None else float(np.asarray(activation, dtype=float)[4])
        init_state(self.state, self.vf, a_ta)

    def get_state(self) -> np.ndarray:
        """A copy of the flat state vector (restore it with :meth:`set_state`)."""
        return self.state.copy()

    def set_state(self, state: np.ndarray) -> None:
        s = np.asarray(state, dtype=float)
        if s.shape != (self.STATE_SIZE,):
            raise ValueError(f"state: expected shape ({self.STATE_SIZE},), got {s.shape}")
        self.state[:] = s

    def kernel_arrays(self) -> tuple:
        """``(state, tissue, vf, sub, sup)`` checked for the compiled kernel (shape, dtype,
        contiguity; the state writeable): ``ValueError`` naming the attribute if one was
        replaced by an unfit array. The arrays last found fit are not checked again."""
        arrays = (self.state, self.tissue, self.vf, self.sub, self.sup)
        last = getattr(self, "_kernel_checked", None)
        if (last is not None and arrays[0] is last[0] and arrays[1] is last[1] and arrays[2] is last[2]
                and arrays[3] is last[3] and arrays[4] is last[4]):
            return arrays
        checked = (kernel_array(self.state, "state", (self.STATE_SIZE,), inplace=True),
                   kernel_array(self.tissue, "tissue", (N_TISSUES, N_TISSUE_PARAMS)),
                   kernel_array(self.vf, "vf", (L.VF_SIZE,)),
                   kernel_array(self.sub, "sub", (L.TRACT_SIZE,)),
                   kernel_array(self.sup, "sup", (L.TRACT_SIZE,)))
        if all(a is b for a, b in zip(arrays, checked)):
            self._kernel_checked = checked
        return checked

    @property
    def n_samples(self) -> int:
        """Samples simulated since the initial state."""
        return int(self.state[L.N_SAMPLE])

    @property
    def time(self) -> float:
        """Simulated time, s."""
        return self.n_samples / FS

    # ------------------------------------------------------------------ stepping
    def run(self, activation_rows: np.ndarray, pl: np.ndarray, record: bool = True) -> np.ndarray:
        """Advance ``len(pl)`` samples.

        Parameters
        ----------
        activation_rows : float64[n, 5] or [1, 5]
            Validated activations per sample (a single row is held).
        pl : float64[n]
            Lung pressure per sample, Pa (onset ramp already applied).
        record : bool
            Return the per-sample outputs (else an empty array).

        Returns
        -------
        float64[n, N_OUT] per-sample outputs (columns ``layout.OUT_*``).

        Raises
        ------
        ValueError
            An array of the wrong shape or dtype (``activation_rows`` must have 1 or
            ``len(pl)`` rows of 5), naming it; nothing is simulated or drawn.
        SimulationError
            On a non-finite output or state or a runaway state (naming the time and the
            signal); the state is left at the sample that failed.
        """
        pl = kernel_array(pl, "pl", ("n",))
        n = pl.shape[0]
        activation_rows = kernel_array(activation_rows, "activation_rows", ((1, n), 5))
        state, tissue, vf, sub, sup = self.kernel_arrays()
        activation_rows, pl, w = self.kernel_inputs(activation_rows, pl)
        # each output signal contiguous (cheap to slice and analyse), in the kernels' one layout
        out = output_buffer(n, L.N_OUT, record)
        t0 = self.time
        bad = advance(state, tissue, vf, sub, sup,
                      np.ascontiguousarray(activation_rows, dtype=float),
                      np.ascontiguousarray(pl, dtype=float), w, self.noise, out)
        if bad >= 0:
            raise divergence_error(t0, bad, self.state, out[bad] if record else None)
        return out[:n if record else 0]

    def run_posture(self, activation_rows: np.ndarray) -> np.ndarray:
        """Advance only the posture model by ``len(activation_rows)`` posture steps (fs/5).

        The vocal folds and tracts are not simulated; the sample counter advances by
        5 per posture step. Returns the per-step posture outputs (``layout.PO_*``).
        """
        rows = kernel_array(activation_rows, "activation_rows", ("n", 5))
        state, tissue = self.kernel_arrays()[:2]
        rows = self.perturb_posture(rows)
        out = np.empty((rows.shape[0], L.N_POSTURE_OUT))
        bad = posture_advance(state, tissue, rows, out)
        if bad >= 0:
            raise posture_divergence_error(self.time)
        return out


def _side_rows(rows: np.ndarray, n: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Each side's activation rows; ``n``: the samples of a run (1 or ``n`` rows), None: any rows."""
    try:
        a = kernel_array(rows, "activation_rows", ("n" if n is None else (1, n), 10))
    except ValueError as exc:
        raise ValueError(f"{exc}; a bilateral run takes rows of 10 activations (left LCA..TA, right LCA..TA), "
                         f"shape (n, 10) or (1, 10) for n samples") from None
    return np.ascontiguousarray(a[:, :5]), np.ascontiguousarray(a[:, 5:])


class BilateralSimulator(Simulator):
    """The bilateral phonation model as a state machine (``Simulator(..., bilateral=True)``).

    Parameters are those of :class:`larynx_env.Simulator` plus ``model`` (``"tbcm"`` or
    ``"atbcm"``). The state has ``2 * layout.STATE_SIZE`` entries (left block first, see
    :mod:`.bilateral_kernel`); :meth:`run` takes rows of 10 activations and returns the
    ``bilateral_kernel.BI_N_OUT`` output columns.
    """

    STATE_SIZE = K.BI_STATE_SIZE
    bilateral = True

    def __init__(self, vowel: str = "A", params: str | None = None, noise: bool = True, seed=None,
                 sex: str = "male", tract_set: str | None = None, model: str = "tbcm", bilateral: bool = True,
                 variability=None):
        if variability is not None:
            raise ValueError("variability: not available for bilateral runs yet (use None); "
                             "the symmetric model takes None, 'typical' or a mapping")
        self.model = check_model(model)
        self.mp = model_parameters(model, vf_dimensions(sex))
        super().__init__(vowel=vowel, params=params, noise=noise, seed=seed, sex=sex, tract_set=tract_set)
        if model == "atbcm":
            self.sup = atbcm_supraglottal(self.vowel, self.tract_set)

    def reset(self, activation=None) -> None:
        """Initial state (S0') with each side's TA activation (default 0).

        ``activation``: 10 numbers (left then right), or a bilateral mapping or a plain
        activation vector (both sides)."""
        if activation is None:
            ta_l = ta_r = 0.0
        elif is_bilateral(activation):
            left, right = split_sides(activation)
            ta_l = activation_vector(left, "activation['left']")[4]
            ta_r = activation_vector(right, "activation['right']")[4]
        else:
            a = np.asarray(activation, dtype=float).ravel()
            ta_l, ta_r = (a[4], a[9]) if a.size == 10 else (a[4], a[4])
        K.init_bilateral_state(self.state, self.vf, float(ta_l), float(ta_r), self.mp)

    def run(self, activation_rows: np.ndarray, pl: np.ndarray, record: bool = True) -> np.ndarray:
        """Advance ``len(pl)`` samples with rows of 10 activations (left, right); returns
        float64[n, BI_N_OUT] outputs (``layout.OUT_*`` then ``bilateral_kernel.OUT_*``)."""
        pl = kernel_array(pl, "pl", ("n",))
        n = pl.shape[0]
        act_l, act_r = _side_rows(activation_rows, n)
        state, tissue, vf, sub, sup = self.kernel_arrays()
        mp = kernel_array(self.mp, "mp", (K.MP_SIZE,))
        w = standard_normal_into(self.rng, np.empty(n)) if self.noise else np.zeros(n)
        out = output_buffer(n, K.BI_N_OUT, record)
        t0 = self.time
        bad = K.advance_bilateral(state, tissue, vf, sub, sup, act_l, act_r, pl, w, self.noise, mp, out)
        if bad >= 0:
            raise divergence_error(t0, bad, self.state, out[bad] if record else None)
        return out[:n if record else 0]

    def run_posture(self, activation_rows: np.ndarray) -> np.ndarray:
        """Advance only the two posture models by ``len(activation_rows)`` steps (fs/5).

        Returns float64[n, 2, N_POSTURE_OUT]: per step, the left then the right side's
        posture outputs (``layout.PO_*``; A_PGO with the model's wall)."""
        act_l, act_r = _side_rows(activation_rows)
        n = act_l.shape[0]
        state, tissue = self.kernel_arrays()[:2]
        out = np.empty((n, 2, L.N_POSTURE_OUT))
        for side, act in enumerate((act_l, act_r)):
            block = state[side * L.STATE_SIZE:(side + 1) * L.STATE_SIZE]
            o = np.empty((n, L.N_POSTURE_OUT))
            bad = posture_advance(block, tissue, act, o)
            if bad >= 0:
                raise posture_divergence_error(self.time)
            if self.model == "atbcm":
                o[:, L.PO_APGO] = pgo_atbcm(o[:, L.PO_X02], o[:, L.PO_Y02], o[:, L.PO_XI])
                block[L.A_PGO] = o[-1, L.PO_APGO]
            out[:, side] = o
        self.state[L.STATE_SIZE + L.N_SAMPLE] = 0.0       # the sample counter is the left block's
        return out

    @property
    def left(self) -> np.ndarray:
        """View of the left side's state block."""
        return self.state[:L.STATE_SIZE]

    @property
    def right(self) -> np.ndarray:
        """View of the right side's state block."""
        return self.state[L.STATE_SIZE:]
