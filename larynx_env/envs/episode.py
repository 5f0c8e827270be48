"""The episode core: the episode state of ``n`` larynx envs as arrays, and the step logic once.

:class:`Episodes` holds what an episode of each env carries from step to step (step
counter, commanded activations and lung pressure, clip count, phase, the last step's
features) as arrays over envs, and does, for all its envs at once, what is the same for
every env: actions in command units to new commands (:meth:`Episodes.command`), the
features to the task's reward terms, reward and success (:meth:`Episodes.score`), the
observation (:meth:`Episodes.observation`) and the info dicts (:meth:`Episodes.infos`).

:class:`larynx_env.envs.LarynxEnv` is a batch of one (``n`` = 1).
:class:`larynx_env.vector.LarynxVectorEnv` holds one core of ``num_envs`` envs and gives
each sub-env row ``i`` of it (:meth:`Episodes.row`: views of the same arrays), so that its
batched step updates every sub-env's state at once and a sub-env stepped alone (reset,
render, a blow-up) updates the vector env's: single and vector envs run the same code on
the same state.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from . import features as F
from .rewards import bounded

#: the phases of an episode, by code (:attr:`Episodes.phase`)
PHASES = ("new", "running", "ended", "failed", "closed")
NEW, RUNNING, ENDED, FAILED, CLOSED = range(len(PHASES))


class Episodes:
    """The episode state of ``n`` envs sharing one config and task options.

    Parameters
    ----------
    n : int
        Number of envs.
    cfg : larynx_env.envs.config.EnvConfig
        The envs' config (action mode, ``max_delta``, lung-pressure range).
    n_musc : int
        Muscle activations per env (5, or 10 for a bilateral env).
    value_names : tuple of str
        The feature names of :attr:`values`: the physics features, the activations and
        ``lung_pressure`` (kPa).
    features : tuple of Feature
        The observation entries, in observation order: some of ``value_names``, then the
        targets ``target_names`` and the error entries ``error_names``.
    target_names, error_names : tuple of str
        The task's targets and its signed target errors (option ``error_features``).

    Attributes
    ----------
    t : int64[n]
        Steps taken in the episode.
    act : float64[n, n_musc]
        Commanded activations.
    ps : float64[n]
        Commanded lung pressure (Pa).
    clipped_total : int64[n]
        Action entries clipped in the episode.
    phase : int8[n]
        The episode's phase, an index of :data:`PHASES`.
    values : float64[n, len(value_names)]
        The last step's features (unclipped).
    version : int64[n]
        Incremented whenever :attr:`values` change (a reader's cache key).
    """

    _ARRAYS = ("t", "act", "ps", "clipped_total", "phase", "values", "version")

    def __init__(self, n: int, cfg, n_musc: int, value_names: tuple, features: tuple, target_names: tuple,
                 error_names: tuple = (), arrays: dict | None = None):
        self.cfg = cfg
        self.value_names = tuple(value_names)
        self.value_index = {k: j for j, k in enumerate(self.value_names)}
        self.target_names = tuple(target_names)
        self.error_names = tuple(error_names)
        self.features = tuple(features)
        names = self.value_names + self.target_names + self.error_names
        # (name, column) of the targets and error entries in score's targets
        self._info_target_names = self.target_names + self.error_names
        #: name -> column of score's targets (the targets, then the error entries)
        self.target_index = {k: j for j, k in enumerate(self._info_target_names)}
        obs_names = tuple(f.name for f in self.features)
        cols = [names.index(k) for k in obs_names]
        # the observation's columns of [values, targets, errors]
        self.obs_columns = np.array(cols, dtype=np.int64)
        self.low = np.array([f.low for f in self.features], dtype=np.float64)
        self.high = np.array([f.high for f in self.features], dtype=np.float64)
        if arrays is None:
            arrays = {"t": np.zeros(n, dtype=np.int64), "act": np.zeros((n, n_musc)), "ps": np.zeros(n),
                      "clipped_total": np.zeros(n, dtype=np.int64), "phase": np.full(n, NEW, dtype=np.int8),
                      "values": np.zeros((n, len(self.value_names))), "version": np.zeros(n, dtype=np.int64)}
        for k in self._ARRAYS:
            setattr(self, k, arrays[k])
        self._readout = F.Readout(self.values, self.value_index)

    @classmethod
    def for_env(cls, env, n: int = 1) -> "Episodes":
        """A core of ``n`` envs like ``env`` (a :class:`larynx_env.envs.LarynxEnv`): its config,
        features and task's targets."""
        task = env.task
        base = F.PHONATION_NAMES if task.phonation else tuple(f.name for f in F.POSTURE_FEATURES)
        acts = F.BILATERAL_ACTIVATION_FEATURES if env.bilateral else F.ACTIVATION_FEATURES
        value_names = base + tuple(f.name for f in acts) + (F.LUNG_FEATURE.name,)
        return cls(n, env.cfg, env.n_musc, value_names, env.features,
                   tuple(f.name for f in task.target_features), tuple(f.name for f in task.error_features()))

    @property
    def n(self) -> int:
        """Number of envs."""
        return self.t.shape[0]

    def row(self, i: int) -> "Episodes":
        """Env ``i`` as a core of one whose arrays are views of this core's row ``i``."""
        arrays = {k: getattr(self, k)[i:i + 1] for k in self._ARRAYS}
        return Episodes(1, self.cfg, self.act.shape[1], self.value_names, self.features, self.target_names,
                        self.error_names, arrays=arrays)

    def assign(self, other: "Episodes", rows=slice(None)) -> None:
        """Copy ``other``'s state into the envs ``rows`` of this core."""
        for k in self._ARRAYS:
            getattr(self, k)[rows] = getattr(other, k)

    # ------------------------------------------------------------------ step logic
    def command(self, a: np.ndarray, task, rows=slice(None)):
        """Update the commands of the envs ``rows`` from their actions in command units.

        ``a`` is float64[m, n_act] (clipped; absolute: activations and the lung-pressure
        fraction of ``[ps_min, ps_max]``, delta: changes in [-1, 1] of at most ``max_delta``).
        Writes :attr:`act` and :attr:`ps` and returns the new ``(act, ps)`` of the envs
        ``rows`` (m rows; views of :attr:`act` and :attr:`ps` when ``rows`` is a slice).
        """
        cfg = self.cfg
        k = self.act.shape[1]
        if cfg.action_mode == "absolute":
            self.act[rows] = a[:, :k]
            if task.controls_breathing:
                self.ps[rows] = cfg.ps_min + a[:, k] * (cfg.ps_max - cfg.ps_min)
            else:
                self.ps[rows] = float(task.lung_pressure())
        else:
            self.act[rows] = np.clip(self.act[rows] + cfg.max_delta * a[:, :k], 0.0, 1.0)
            if task.controls_breathing:
                span = cfg.ps_max - cfg.ps_min
                self.ps[rows] = np.clip(self.ps[rows] + cfg.max_delta * span * a[:, k], cfg.ps_min, cfg.ps_max)
            else:
                self.ps[rows] = float(task.lung_pressure())
        return self.act[rows], self.ps[rows]

    def set_values(self, values, rows=slice(None)) -> None:
        """Store the features of the envs ``rows`` (float64[m, len(value_names)])."""
        self.values[rows] = values
        self.version[rows] += 1

    def readout(self) -> F.Readout:
        """What the task reads of the last step: :attr:`values` by name."""
        return self._readout

    def score(self, task, targets: np.ndarray, action: np.ndarray, lung_pressure: np.ndarray,
              rewarded: bool = True):
        """The task's view of the last step of every env (:meth:`larynx_env.envs.tasks.Task.evaluate`).

        ``targets`` is float64[n, len(target_names)] (the current targets), ``action`` and
        ``lung_pressure`` what the task's terms read (:meth:`larynx_env.envs.tasks.Task.terms`).
        Returns ``(targets, terms, reward, success)``: the targets with the signed error
        entries appended (float64[n, targets + errors]; columns :attr:`target_index`), the
        reward terms (name -> float64[n]), the reward (float64[n]) and the success flags
        (bool[n]). With ``rewarded`` False (a reset, a blow-up) ``terms`` is None and the
        reward 0.
        """
        if self.error_names:
            targets = task.append_errors(self.values, self.value_index, targets, self.target_names)
        scores = task.evaluate(self.values, self.value_index, targets, self.target_index, action, lung_pressure)
        k = scores.shape[0] - 2
        success = scores[k + 1] != 0.0
        if rewarded:
            return targets, task.named_terms(scores[:k]), scores[k], success
        return targets, None, np.zeros(self.n), success

    def observation(self, targets: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """The observations (float32[n, entries], into ``out`` if given): the features,
        targets and error entries (``targets`` as :meth:`score` returns them), NaN -> 0,
        clipped to the entries' bounds."""
        if out is None:
            out = np.empty((self.n, self.low.shape[0]), dtype=np.float32)
        _observe(self.values, np.ascontiguousarray(targets), self.obs_columns, self.low, self.high, out)
        return out

    def infos(self, targets: np.ndarray, times: np.ndarray, terms, clipped, success, task) -> list:
        """Each env's info dict: the unclipped features, targets and error entries, ``time``,
        ``reward_terms`` (``terms``; None: every term 0, as at a reset), ``action_clipped``,
        ``action_clipped_total`` and ``success``."""
        tnames = self._info_target_names
        rows, trows = self.values.tolist(), targets.tolist()
        totals = self.clipped_total.tolist()
        out = []
        for i in range(self.n):
            info = dict(zip(self.value_names, rows[i]))
            info.update(zip(tnames, trows[i]))
            info["time"] = float(times[i])
            info["reward_terms"] = ({k: float(v[i]) for k, v in terms.items()} if terms is not None
                                    else dict.fromkeys(task.weights, 0.0))
            info["action_clipped"] = int(clipped[i])
            info["action_clipped_total"] = int(totals[i])
            info["success"] = bool(success[i])
            out.append(info)
        return out


@njit(cache=True, error_model="numpy")
def _observe(values, targets, cols, low, high, out):
    """``out[i, j]`` = column ``cols[j]`` of ``[values[i], targets[i]]``, NaN/inf -> 0, then
    ``np.minimum(np.maximum(v, low[j]), high[j])`` (a tie of signed zeros gives the bound, as
    NumPy's), as float32."""
    nv = values.shape[1]
    for i in range(out.shape[0]):
        for j in range(out.shape[1]):
            c = cols[j]
            v = values[i, c] if c < nv else targets[i, c - nv]
            out[i, j] = bounded(v if math.isfinite(v) else 0.0, low[j], high[j])

