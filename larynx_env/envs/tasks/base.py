"""Task interface: targets, reward terms and episode end (the simulator knows none of them)."""
from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace

import numpy as np
from numba import njit

from ..features import Feature, Readout
from ..rewards import as_float_vector, bounded, semitone
from .common import check_activation, check_number, env_actions, env_vectors


@dataclass(frozen=True)
class ErrorFeature:
    """A signed-error observation entry of a target (task option ``error_features``).

    ``feature`` is the observation entry (name, unit, bounds ±``feature.high``),
    ``measured`` the feature compared with the target ``target`` and ``kind`` how:
    ``"semitones"`` (12 log2(measured / target); unvoiced steps, f0 = 0, give the lower
    bound), ``"db"`` (measured − target; silent steps, SPL ≤ 0 dB, give the lower bound)
    or ``"difference"`` (measured − target). Values are clipped to the bounds.

    With ``knee`` > 0 (task option ``error_knee``) the clipped error e is observed
    log-compressed, sign(e) · knee · ln(1 + |e| / knee): about e for |e| ≪ knee, so that
    errors near zero keep their resolution after the running observation normalisation of
    training, which otherwise scales them by the spread of the large errors of early
    episodes. ``feature`` keeps the raw bounds (the clipping); :attr:`observed` is the
    observation entry, with the compressed ones.
    """

    feature: Feature
    target: str
    measured: str
    kind: str
    knee: float = 0.0

    @property
    def observed(self) -> Feature:
        """The observation entry: ``feature``, its bounds and description compressed when ``knee`` > 0."""
        f, k = self.feature, self.knee
        if k <= 0.0:
            return f
        return Feature(f.name, f.unit, compressed(f.low, k), compressed(f.high, k),
                       f"{f.description}; observed log-compressed, sign(e) k ln(1 + |e| / k), k = {k:g} {f.unit}")


@njit(inline="always", error_model="numpy")
def compressed(v, knee):
    """sign(v) · knee · ln(1 + |v| / knee) of a float (libm's log1p; an inlined block, also
    called from Python for the bounds)."""
    return math.copysign(knee * math.log1p(abs(v) / knee), v)


#: the error entries of the targets that have one, in the order of the targets
ERROR_FEATURES = {
    "target_f0": ErrorFeature(
        Feature("f0_error", "st", -24.0, 24.0, "signed f0 error 12 log2(f0 / target_f0), clipped to ±24 st; "
                "-24 st when unvoiced (f0 = 0)"), "target_f0", "f0", "semitones"),
    "target_spl": ErrorFeature(
        Feature("spl_error", "dB", -40.0, 40.0, "signed SPL error spl - target_spl, clipped to ±40 dB; -40 dB "
                "when silent (spl <= 0 dB)"), "target_spl", "spl", "db"),
    "target_strain": ErrorFeature(
        Feature("strain_error", "%", -100.0, 100.0, "signed strain error strain - target_strain (percentage "
                "points), clipped to ±100"), "target_strain", "strain", "difference"),
    "target_vp_distance": ErrorFeature(
        Feature("vp_distance_error", "%", -220.0, 220.0, "signed VP-distance error vp_distance - "
                "target_vp_distance (percentage points), clipped to ±220"),
        "target_vp_distance", "vp_distance", "difference"),
}


#: the codes of :attr:`ErrorFeature.kind` in the compiled loop
_ERROR_KINDS = {"semitones": 0, "db": 1, "difference": 2}


@njit(inline="always", error_model="numpy")
def error_of(m, t, kind, lo, hi, knee):
    """The signed error of one env, measured ``m`` against target ``t``, clipped to [lo, hi]
    and compressed where ``knee`` > 0 (``kind``: a code of :data:`_ERROR_KINDS`; an inlined
    block)."""
    if kind == 0:
        v = semitone(m, t)                          # -48 st when unvoiced: clipped to lo
    elif kind == 1:
        v = m - t if m > 0.0 else lo                # silent (or NaN): lo
    else:
        v = m - t
    v = bounded(v if math.isfinite(v) else lo, lo, hi)
    return compressed(v, knee) if knee > 0.0 else v


@njit(cache=True, error_model="numpy")
def _error_loop(measured, target, kind, lo, hi, knee, out):
    for i in range(measured.shape[0]):
        out[i] = error_of(measured[i], target[i], kind, lo, hi, knee)


@njit(cache=True, error_model="numpy")
def _append_errors(values, targets, columns, kinds, bounds, out):
    """``out[i]`` = ``targets[i]``, then error j of env i for each row j of ``columns``
    (its value and target column), ``kinds`` and ``bounds`` (lo, hi, knee)."""
    nt = targets.shape[1]
    for i in range(out.shape[0]):
        for j in range(nt):
            out[i, j] = targets[i, j]
        for j in range(kinds.shape[0]):
            out[i, nt + j] = error_of(values[i, columns[j, 0]], targets[i, columns[j, 1]], kinds[j], bounds[j, 0],
                                      bounds[j, 1], bounds[j, 2])


def error_values(e: ErrorFeature, measured, target, out: np.ndarray | None = None) -> np.ndarray:
    """The signed error ``e`` of each env, clipped to its bounds and compressed by its knee
    (float64 arrays over envs), into ``out`` (float64[n], C-contiguous) if given."""
    measured = as_float_vector(measured)
    target = as_float_vector(target)
    if measured.shape != target.shape:
        measured, target = (np.ascontiguousarray(x) for x in np.broadcast_arrays(measured, target))
    v = np.empty(measured.shape[0]) if out is None else out
    _error_loop(measured, target, _ERROR_KINDS[e.kind], float(e.feature.low), float(e.feature.high), float(e.knee), v)
    return v


@dataclass(frozen=True)
class TaskContext:
    """What a task may read of its env when it draws an episode's targets (not the env itself).

    ``vowel`` and ``params`` are the env's vocal tract and model parameters, ``spl_distance``
    its SPL distance (m), ``episode_length`` its episode (s).
    """

    vowel: str
    params: object
    spl_distance: float
    episode_length: float


@dataclass(frozen=True)
class RewardTerm:
    """One reward term: its name, weight and what it measures (for docs and ``info``)."""

    name: str
    weight: float
    description: str


class Task:
    """Base class of the larynx tasks.

    A task owns its targets (drawn from the env's ``np_random`` at reset), the reward
    terms and weights, the lung-pressure policy and the episode end. Subclasses set the
    class attributes and implement :meth:`draw_targets` and :meth:`terms` (and
    :meth:`success`) in Python; the envs call :meth:`evaluate`, which scores a step from
    them. The registered tasks are :class:`CompiledTask`\ s: one compiled loop gives their
    terms, reward and success.

    Class attributes
    ----------------
    name : str
        Registered name (``Larynx/<name>-v0``).
    phonation : bool
        False for posture-only tasks (no vocal-fold oscillation is simulated).
    controls_breathing : bool
        True when the 6th action entry sets the lung pressure.
    target_features : tuple of Feature
        Targets appended to the observation.

    With the option ``error_features=True`` the observation also holds, after the
    targets, the signed error of the measured feature for each target that has one
    (:data:`ERROR_FEATURES`: ``f0_error`` in semitones, ``spl_error`` in dB,
    ``strain_error`` and ``vp_distance_error`` in percentage points); see
    :meth:`error_features`. The option ``error_knee`` (a mapping of error entry to knee k,
    in the entry's unit) observes those entries log-compressed, sign(e) k ln(1 + |e| / k),
    also in ``info``; rewards and success are unchanged (:class:`ErrorFeature`).
    """

    name = "Task"
    default_episode_length = 0.5
    phonation = True
    controls_breathing = False
    target_features: tuple = ()

    @dataclass
    class Config:
        """Task options (settable from YAML under ``task:``)."""

        lung_pressure: float = 1400.0           # Pa, when the task does not control breathing
        initial_activation: tuple = (0.5, 0.5, 0.0, 0.3, 0.4)
        initial_lung_pressure: float = 1400.0   # Pa, warm-up pressure with breathing control
        weights: dict = field(default_factory=dict)
        error_features: bool = False            # append the signed target errors to the observation
        error_knee: dict = field(default_factory=dict)   # error entry -> knee: observe it log-compressed

    #: whether ``reset(options={"targets": ...})`` / :meth:`set_targets` can fix the targets
    #: (False for tasks whose targets follow a schedule drawn per episode)
    fixed_targets = True

    def __init__(self, **options):
        names = {f.name for f in fields(self.Config)}
        bad = [k for k in options if k not in names]
        if bad:
            raise ValueError(f"task option(s) {bad} not understood by {self.name}; valid: {sorted(names)}")
        self.config = self.Config(**options)
        self.validate()
        w = dict(self.default_weights())
        unknown = [k for k in self.config.weights if k not in w]
        if unknown:
            raise ValueError(f"weights: unknown reward term(s) {unknown} for {self.name}; valid: {sorted(w)}")
        w.update({k: check_number(f"weights.{k}", v) for k, v in self.config.weights.items()})
        self.weights = w
        self.targets: dict[str, float] = {}
        self._term_names = tuple(t.name for t in self.reward_terms())
        self._error_specs = self._make_error_specs()     # the options are fixed from here on
        self._error_plan = None                           # append_errors' columns, kinds and bounds

    def validate(self) -> None:
        """Check (and normalise) the options in ``self.config``; raise ``ValueError`` naming the bad one.

        Subclasses extend it (calling ``super().validate()``).
        """
        c = self.config
        c.lung_pressure = check_number("lung_pressure", c.lung_pressure, 0.0, 10000.0)
        c.initial_lung_pressure = check_number("initial_lung_pressure", c.initial_lung_pressure, 0.0, 10000.0)
        c.initial_activation = check_activation("initial_activation", c.initial_activation)
        if not isinstance(c.error_features, (bool, np.bool_)):
            raise ValueError(f"error_features: expected true or false, got {c.error_features!r}")
        c.error_features = bool(c.error_features)
        if c.error_features and not self._error_entries():
            raise ValueError(f"error_features: {self.name} has no target with an error entry (those of "
                             f"{', '.join(ERROR_FEATURES)}); leave it false")
        if c.error_knee is None:
            c.error_knee = {}
        if not isinstance(c.error_knee, dict):
            raise ValueError(f"error_knee: expected a mapping of error entry -> knee, got {c.error_knee!r}")
        if c.error_knee:
            valid = {e.feature.name: e.feature for e in self._error_entries()}
            if not c.error_features:
                raise ValueError("error_knee: needs error_features true (it compresses the error entries)")
            bad = [k for k in c.error_knee if k not in valid]
            if bad:
                raise ValueError(f"error_knee: unknown error entry(s) {bad} for {self.name}; valid: {sorted(valid)}")
            c.error_knee = {k: check_number(f"error_knee.{k}", v, 0.0, valid[k].high, lo_open=True)
                            for k, v in c.error_knee.items()}
        if c.weights is None:
            c.weights = {}
        if not isinstance(c.weights, dict):
            raise ValueError(f"weights: expected a mapping of reward term -> weight, got {c.weights!r}")

    def lung_policy(self, ps_min: float = 0.0, ps_max: float = 2500.0) -> str:
        """One-line description of how the lung pressure is set (for docs and tables)."""
        c = self.config
        if self.controls_breathing:
            return (f"agent: 6th action, {ps_min / 1e3:g}–{ps_max / 1e3:g} kPa "
                    f"(warm-up at {c.initial_lung_pressure / 1e3:g} kPa)")
        if not self.phonation:
            return "none (posture model only)"
        return f"fixed at {c.lung_pressure / 1e3:g} kPa"

    def options(self) -> dict:
        """The task options (``Config`` fields) as a plain dict, with the effective weights."""
        d = {f.name: getattr(self.config, f.name) for f in fields(self.config)}
        d = {k: (list(v) if isinstance(v, tuple) else v) for k, v in d.items()}
        d["weights"] = dict(self.weights)
        return d

    # ------------------------------------------------------------------ error features
    def error_specs(self) -> tuple:
        """The :class:`ErrorFeature` of each target with an error entry (empty unless the
        option ``error_features`` is on), in target order."""
        return self._error_specs

    def _make_error_specs(self) -> tuple:
        if not self.config.error_features:
            return ()
        knee = self.config.error_knee
        return tuple(replace(e, knee=knee[e.feature.name]) if e.feature.name in knee else e
                     for e in self._error_entries())

    def _error_entries(self) -> tuple:
        """The :data:`ERROR_FEATURES` entries of this task's targets, in target order (options aside)."""
        return tuple(ERROR_FEATURES[f.name] for f in self.target_features if f.name in ERROR_FEATURES)

    def error_features(self) -> tuple:
        """The observation entries of :meth:`error_specs` (appended after the targets)."""
        return tuple(e.observed for e in self.error_specs())

    def append_errors(self, values: np.ndarray, value_index: dict, targets: np.ndarray,
                      target_names: tuple) -> np.ndarray:
        """``targets`` with the signed errors of :meth:`error_specs` appended (what
        :meth:`error_values` gives, in one compiled loop over envs).

        ``values`` is float64[n, m], the features of each env with columns ``value_index``
        (name -> column), ``targets`` float64[n, len(target_names)]; returns float64[n,
        len(target_names) + len(error_specs())].
        """
        plan = self._error_plan
        if plan is None or plan[0] is not value_index or plan[1] != target_names:
            specs = self._error_specs
            columns = np.array([[value_index[e.measured], target_names.index(e.target)] for e in specs],
                               dtype=np.int64).reshape(-1, 2)
            kinds = np.array([_ERROR_KINDS[e.kind] for e in specs], dtype=np.int64)
            bounds = np.array([[e.feature.low, e.feature.high, e.knee] for e in specs], dtype=np.float64).reshape(-1, 3)
            plan = self._error_plan = (value_index, target_names, columns, kinds, bounds)
        targets = np.ascontiguousarray(targets, dtype=np.float64)
        out = np.empty((targets.shape[0], targets.shape[1] + plan[3].shape[0]))
        _append_errors(values, targets, plan[2], plan[3], plan[4], out)
        return out

    def error_values(self, readout, targets) -> dict:
        """The signed errors of this step (``{}`` with ``error_features`` off), clipped to their bounds.

        ``readout`` and ``targets`` map names to float64 arrays over envs (see :meth:`terms`);
        returns name -> float64 array over envs.
        """
        return {e.feature.name: error_values(e, readout[e.measured], targets[e.target]) for e in self._error_specs}

    # ------------------------------------------------------------------ interface
    @classmethod
    def reward_terms(cls) -> tuple[RewardTerm, ...]:
        """The reward terms with their default weights (documentation and ``info``)."""
        return ()

    @classmethod
    def default_weights(cls) -> dict[str, float]:
        return {t.name: t.weight for t in cls.reward_terms()}

    def initial_activation(self) -> np.ndarray:
        return np.asarray(self.config.initial_activation, dtype=float)

    def lung_pressure(self) -> float:
        """Lung pressure for the warm-up, and for every step if breathing is not controlled (Pa)."""
        return self.config.initial_lung_pressure if self.controls_breathing else self.config.lung_pressure

    def draw_targets(self, rng: np.random.Generator, context: "TaskContext") -> dict[str, float]:
        """Draw the episode's targets; ``context`` (:class:`TaskContext`) is what the task may
        read of its env (the model's parameters, the vowel, the episode length)."""
        return {}

    def current_targets(self, t: float) -> dict[str, float]:
        """Targets at episode time ``t`` (s); constant by default."""
        return dict(self.targets)

    def terms(self, readout, targets, action, lung_pressure) -> dict:
        """The reward terms of a step of ``n`` envs sharing this task's options.

        Parameters
        ----------
        readout : Mapping
            What the task sees of the envs: observation feature name -> float64[n] (the
            features of :mod:`larynx_env.envs.features`, the activations ``a_*`` and
            ``lung_pressure`` in kPa), e.g. a :class:`larynx_env.envs.features.Readout`.
        targets : Mapping
            Target name -> float64[n], the envs' current targets (:meth:`current_targets`).
        action : ndarray
            float64[n, n_muscles], the commanded activations (a bilateral env gives tasks
            written for one larynx the mean of the two sides' effective activations).
        lung_pressure : ndarray
            float64[n], the lung pressure (Pa).

        Returns
        -------
        dict
            Term name -> float64[n], each bounded (in [0, 1]), in the order of
            :meth:`reward_terms`. A single env is a batch of one (``n`` = 1).
        """
        return {}

    def named_terms(self, out: np.ndarray) -> dict:
        """The rows of ``out`` (float64[terms, n], in the order of :meth:`reward_terms`, as a
        task's compiled terms write them) by term name."""
        return dict(zip(self._term_names, out))

    def reward(self, terms: dict) -> np.ndarray:
        """The weighted sum of the :meth:`terms` (float64 over envs; summed in the terms' order)."""
        w = self.weights
        r = 0
        try:                        # one env (each term one element): the same arithmetic on its floats
            for k, v in terms.items():
                r = r + w[k] * v.item()
            return np.array([r], dtype=np.float64)
        except (AttributeError, ValueError):     # a term of several envs (or a Python number)
            r = 0
        for k, v in terms.items():
            r = r + w[k] * v
        return np.asarray(r, dtype=np.float64)

    def success(self, readout, targets) -> np.ndarray:
        """Whether each env's step meets the task's goal (bool over envs; arguments as :meth:`terms`)."""
        return np.zeros(np.shape(next(iter(readout.values()), ())), dtype=np.bool_)

    def evaluate(self, values: np.ndarray, value_index: dict, targets: np.ndarray, target_index: dict, action,
                 lung_pressure) -> np.ndarray:
        """The scores of a step of ``n`` envs, what the envs call: float64[terms + 2, n], the
        reward terms (rows in the order of :meth:`reward_terms`), the reward and the success
        (1.0 or 0.0).

        Parameters
        ----------
        values : ndarray
            float64[n, m], the features of each env; ``value_index`` maps a feature name to
            its column.
        targets : ndarray
            float64[n, t], the targets and signed error entries of each env; ``target_index``
            maps a name to its column.
        action, lung_pressure
            As :meth:`terms` takes them.

        A task written with :meth:`terms` and :meth:`success` gets its scores from them, as
        here; a :class:`CompiledTask` computes all three in one compiled loop.
        """
        readout, by_name = Readout(values, value_index), Readout(targets, target_index)
        terms = self.terms(readout, by_name, action, lung_pressure)
        k = len(self._term_names)
        out = np.empty((k + 2, values.shape[0]))
        for j, name in enumerate(self._term_names):
            out[j] = terms[name]
        out[k] = self.reward(terms)
        out[k + 1] = self.success(readout, by_name)
        return out

    def set_targets(self, targets: dict) -> None:
        """Fix the episode's targets (after :meth:`reset`), e.g. ``{"target_f0": 150.0}``.

        Every target of the task must be given, as a finite number inside the bounds of
        its observation feature.
        """
        if not self.fixed_targets:
            raise ValueError(f"targets: {self.name} draws a schedule per episode; its targets cannot be fixed")
        if not isinstance(targets, dict):
            raise ValueError(f"targets: expected a mapping, got {targets!r}")
        names = [f.name for f in self.target_features]
        bad = [k for k in targets if k not in names]
        missing = [k for k in names if k not in targets]
        if bad or missing:
            raise ValueError(f"targets: {self.name} expects exactly {names}; unknown {bad}, missing {missing}")
        new = {}
        for f in self.target_features:
            new[f.name] = check_number(f"targets.{f.name}", targets[f.name], f.low, f.high)
        self.targets = new

    def wants_episode_output(self) -> bool:
        """Whether :meth:`episode_info` needs the episode's simulator outputs (default: no)."""
        return False

    def episode_info(self, result) -> dict:
        """Entries added to ``info`` at an episode's last step, from the episode's outputs
        (a :class:`larynx_env.SimulationResult`); called when :meth:`wants_episode_output`."""
        return {}

    def reset(self, rng: np.random.Generator, context: "TaskContext") -> None:
        """Start an episode: draw its targets from ``rng`` (the env's ``np_random``)."""
        self.targets = self.draw_targets(rng, context)


class CompiledTask(Task):
    """A task whose reward terms, reward and success are one compiled loop over envs.

    A subclass names what the loop reads of each env (:attr:`inputs`: features and
    targets) and implements :meth:`fill`, which calls the loop. The loop reads input ``k``
    of env ``i`` with :func:`~larynx_env.envs.tasks.common.input_of` and ends each env with
    :func:`~larynx_env.envs.tasks.common.reward_and_success`. :meth:`evaluate` (what the
    envs call: the features and targets as the episode core holds them, read through
    column codes), :meth:`terms` and :meth:`success` (mappings of name -> one value per
    env) all run the same loop.
    """

    #: the features and targets the loop reads of each env, in the loop's order
    inputs: tuple = ()
    #: activations per env that the loop reads (5; 10 for a bilateral task)
    action_width = 5

    def __init__(self, **options):
        super().__init__(**options)
        self._target_inputs = frozenset(f.name for f in self.target_features) & frozenset(self.inputs)
        self._table_columns = np.arange(len(self.inputs), dtype=np.int64)
        self._columns_key = None         # (value_index, target_index, codes) of the last evaluate
        self._weights_key = None         # (the weights' values, float64 weights in term order)

    def fill(self, values, targets, cols, action, weights, lung_pressure, out) -> None:
        """Run the task's loop: ``out`` (float64[terms + 2, n]) gets the scores of
        :meth:`evaluate` from the inputs ``values``/``targets`` read through the codes
        ``cols`` (:meth:`columns`), ``action`` (float64[n, >= action_width]), the term
        ``weights`` (float64[terms]) and ``lung_pressure`` (as :meth:`terms` takes it)."""
        raise NotImplementedError(f"{type(self).__name__}.fill")

    def columns(self, value_index: dict, target_index: dict) -> np.ndarray:
        """int64 codes of :attr:`inputs` for the loop: a feature's column of ``values`` (>= 0)
        or ``-1 -`` a target's column of ``targets`` (cached for the last pair of indexes)."""
        return self._columns(value_index, target_index)[2]

    def _columns(self, value_index: dict, target_index: dict) -> tuple:
        """``(value_index, target_index, codes, columns of values needed, columns of targets needed)``."""
        key = self._columns_key
        if key is None or key[0] is not value_index or key[1] is not target_index:
            missing = [k for k in self.inputs if k not in value_index and k not in target_index]
            if missing:
                raise KeyError(f"{self.name} reads {missing}, which are neither features ({sorted(value_index)}) "
                               f"nor targets ({sorted(target_index)})")
            codes = [value_index[k] if k in value_index else -1 - target_index[k] for k in self.inputs]
            key = self._columns_key = (value_index, target_index, np.array(codes, dtype=np.int64),
                                       1 + max([c for c in codes if c >= 0], default=-1),
                                       max([-c for c in codes if c < 0], default=0))
        return key

    def evaluate(self, values, value_index, targets, target_index, action, lung_pressure):
        values = np.ascontiguousarray(values, dtype=np.float64)
        targets = np.ascontiguousarray(targets, dtype=np.float64)
        _, _, cols, v_need, t_need = self._columns(value_index, target_index)
        if (values.ndim != 2 or targets.ndim != 2 or targets.shape[0] != values.shape[0]
                or values.shape[1] < v_need or targets.shape[1] < t_need):
            # (the loop reads these columns unchecked)
            raise ValueError(f"values, targets: expected float64[n, >= {v_need}] and float64[n, >= {t_need}] (the "
                             f"columns of value_index and target_index that {self.name} reads), got shapes "
                             f"{values.shape} and {targets.shape}")
        return self._scores(values, targets, cols, action, lung_pressure)

    def terms(self, readout, targets, action, lung_pressure):
        values = self._table(readout, targets)
        return self.named_terms(self._scores(values, np.empty((values.shape[0], 0)), self._table_columns, action,
                                             lung_pressure)[:-2])

    def success(self, readout, targets):
        values = self._table(readout, targets)
        n = values.shape[0]
        # (the loop's success row reads no activation or lung pressure: zeros stand in)
        out = self._scores(values, np.empty((n, 0)), self._table_columns, np.zeros((n, self.action_width)), np.zeros(n))
        return out[-1] != 0.0

    def _scores(self, values, targets, cols, action, lung_pressure) -> np.ndarray:
        n = values.shape[0]
        out = np.empty((len(self._term_names) + 2, n))
        self.fill(values, targets, cols, env_actions(action, n, self.action_width), self._weights(), lung_pressure,
                  out)
        return out

    def _weights(self) -> np.ndarray:
        """:attr:`weights` as float64 in term order (rebuilt when they change)."""
        key = self._weights_key
        now = tuple(self.weights.values())
        if key is None or key[0] != now:
            key = self._weights_key = (now, np.array([self.weights[k] for k in self._term_names], dtype=np.float64))
        return key[1]

    def _table(self, readout, targets) -> np.ndarray:
        """The :attr:`inputs` of mappings (name -> one value per env) as the columns of a
        C-contiguous float64[n, inputs]; ``ValueError`` naming an input of another length."""
        xs = env_vectors(self.inputs, *[targets[k] if k in self._target_inputs else readout[k] for k in self.inputs])
        values = np.empty((xs[0].shape[0], len(xs)))
        for j, x in enumerate(xs):
            values[:, j] = x
        return values
