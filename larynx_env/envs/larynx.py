"""``LarynxEnv``: the muscle-controlled phonation model as a Gymnasium environment.

The environment joins three parts that know nothing of each other: the simulator
(:class:`larynx_env.simulator.Simulator`, physics only), a task
(:mod:`larynx_env.envs.tasks`: targets, reward terms, episode end) and the observation
features (:mod:`larynx_env.envs.features`).

## Action space

``Box(0, 1, (5,), float32)`` — activations of LCA, IA, PCA, CT, TA (``larynx_env.MUSCLES``
order). Tasks that control breathing add a 6th entry, the lung pressure, mapped linearly
from [0, 1] to ``[ps_min, ps_max]`` (default 0–2.5 kPa). With ``action_mode="delta"`` the
space is ``Box(-1, 1)`` and an action changes the current values by at most ``max_delta``
per step. Out-of-range values are clipped and counted in ``info["action_clipped"]``; a
wrong shape or NaN raises ``ValueError``.

## Observation space

A flat ``Box`` (float32) of named features over the last analysis window (default
40 ms); ``env.unwrapped.observation_names`` lists them and ``observation_table()`` gives
name, unit and bounds. Phonation tasks observe:

| feature | unit | range | meaning |
|---|---|---|---|
| ag_max, ag_min, ag_mean | mm² | 0–120 | glottal area statistics |
| a_pgo | mm² | 0–60 | posterior glottal opening |
| dc_flow | mL/s | −1000–10000 | minimum glottal flow |
| ac_flow | mL/s | 0–10000 | peak-to-peak glottal flow |
| mfdr | L/s² | 0–20000 | maximum flow declination rate |
| f0 | Hz | 0–1000 | fundamental frequency of A_g, 0 when unvoiced |
| voicing | – | 0–1 | normalised autocorrelation at the f0 peak |
| spl | dB | 0–150 | far-field SPL at ``spl_distance`` (default 0.3 m) |
| h1h2 | dB | −40–60 | H1–H2 of the flow spectrum |
| lh_ratio | dB | −40–80 | P_o energy below / above 4 kHz |
| strain | % | −60–40 | VF strain |
| vp_distance | % | −20–200 | VP distance relative to the zero-activation rest |
| contact_pressure | kPa | 0–100 | peak mean contact pressure |
| a_LCA … a_TA | – | 0–1 | current activations |
| lung_pressure | kPa | 0–10 | current lung pressure |
| target_* | task | task | the task's current targets |

Posture-only tasks observe strain, vp_distance, a_pgo, x02, y02, the activations and
targets. Values are clipped to the bounds; NaN is replaced by 0.

## Rewards

Each task's reward is a weighted sum of bounded terms (``tolerance``-shaped, in [0, 1];
penalties have negative weights); every term is reported in ``info["reward_terms"]``.

## Episode end

Truncation after ``episode_length`` (default 0.5 s = 50 steps; 1.2 s for VoicingGesture-v0). Termination with
``info["simulation_error"]`` if the simulator blows up (the observation stays finite).
"""
from __future__ import annotations

import math
from functools import lru_cache

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from .. import layout as L
from ..constants import FS, N_TR
from ..posture import rest_x02
from ..simulator import SimulationError, Simulator, onset_ramp
from . import features as F
from .config import EnvConfig
from .tasks import TASKS, make_task
from .tasks.base import Task


@lru_cache(maxsize=64)
def _warmup(vowel: str, params, activation: tuple, ps: float, warmup: float, window_n: int, phonation: bool):
    """Noise-free warm-up from rest with constant activation and lung pressure (cached).

    Returns the final state and the last ``window_n`` output rows.
    """
    sim = Simulator(vowel=vowel, params=params, noise=False)
    a = np.asarray(activation, dtype=float)
    sim.reset(a)
    n = int(round(warmup * FS))
    if not phonation:
        n5 = n // 5
        if n5:
            sim.run_posture(np.repeat(a[None, :], n5, axis=0))
        return sim.get_state(), np.zeros((window_n, L.N_OUT))
    win = np.zeros((window_n, L.N_OUT))
    if n:
        pl = ps * onset_ramp(1, n, N_TR)
        out = sim.run(a[None, :], pl)
        m = min(n, window_n)
        win[-m:] = out[-m:]
    state = sim.get_state()
    state.flags.writeable = False
    win.flags.writeable = False
    return state, win


class LarynxEnv(gym.Env):
    """Muscle-activation control of the triangular body-cover model (see module docstring).

    Parameters
    ----------
    task : str or Task
        Task name (``"PitchTarget"``, …; see :data:`larynx_env.envs.tasks.TASKS`) or instance.
    render_mode : {None, "rgb_array"}
    task_options : dict, optional
        Options of the task (its ``Config`` fields), e.g. ``{"f0_range": [100, 200]}``.
    **config
        :class:`larynx_env.envs.config.EnvConfig` fields (``control_period``,
        ``episode_length``, ``window``, ``action_mode``, ``max_delta``, ``interpolation``,
        ``vowel``, ``noise``, ``start``, ``warmup``, ``ps_min``, ``ps_max``, ``params``,
        ``spl_distance``). An unknown key raises ``ValueError`` naming it.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 100}

    def __init__(self, task="PitchTarget", render_mode=None, task_options=None, **config):
        self.cfg = EnvConfig.from_dict(config)
        if isinstance(task, Task):
            if task_options:
                raise ValueError("task_options: give options to the Task instance itself")
            self.task = task
        else:
            self.task = make_task(task, **(task_options or {}))
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode: expected None or one of {self.metadata['render_modes']}, got {render_mode!r}")
        self.render_mode = render_mode
        self.n_sub = int(round(self.cfg.control_period * FS))
        if self.n_sub % 5:
            # keep posture steps aligned: a step is a whole number of posture periods
            self.n_sub = 5 * max(1, round(self.n_sub / 5)) if not self.task.phonation else self.n_sub
        self.dt = self.n_sub / FS
        self.metadata = dict(self.metadata, render_fps=1.0 / self.dt)
        self.episode_length = float(self.cfg.episode_length if self.cfg.episode_length is not None
                                    else self.task.default_episode_length)
        self.max_steps = max(1, int(round(self.episode_length / self.dt)))
        self.window_n = max(self.n_sub, int(round(self.cfg.window * FS)))
        self.sim = Simulator(vowel=self.cfg.vowel, params=self.cfg.params, noise=self.cfg.noise)
        self.x02_rest = rest_x02(self.cfg.params)

        self.n_act = 6 if self.task.controls_breathing else 5
        if self.cfg.action_mode == "absolute":
            self.action_space = spaces.Box(0.0, 1.0, (self.n_act,), dtype=np.float32)
        else:
            self.action_space = spaces.Box(-1.0, 1.0, (self.n_act,), dtype=np.float32)
        base = F.PHONATION_FEATURES if self.task.phonation else F.POSTURE_FEATURES
        self.features = tuple(base) + F.ACTIVATION_FEATURES + (
            (F.LUNG_FEATURE,) if self.task.phonation else ()) + tuple(self.task.target_features)
        self.observation_names = tuple(f.name for f in self.features)
        self.observation_space = spaces.Box(
            np.array([f.low for f in self.features], dtype=np.float32),
            np.array([f.high for f in self.features], dtype=np.float32), dtype=np.float32)

        self._win = np.zeros((self.window_n, L.N_OUT))
        self.last_output = np.zeros((0, L.N_OUT))
        self._act = self.task.initial_activation()
        self._ps = self.task.lung_pressure()
        self._t = 0
        self._feats: dict = {}
        self._clipped_total = 0

    # ------------------------------------------------------------------ helpers
    def observation_table(self):
        """(name, unit, low, high, description) of every observation entry."""
        return [(f.name, f.unit, f.low, f.high, f.description) for f in self.features]

    @property
    def time(self) -> float:
        """Episode time, s."""
        return self._t * self.dt

    def _lung_from_action(self, x: float) -> float:
        return self.cfg.ps_min + x * (self.cfg.ps_max - self.cfg.ps_min)

    def _compute_features(self) -> dict:
        if self.task.phonation:
            feats = F.phonation_features(self._win, self.x02_rest, self.cfg.spl_distance)
        else:
            feats = F.posture_features(self.sim.state, self.x02_rest)
        for m, a in zip(("LCA", "IA", "PCA", "CT", "TA"), self._act):
            feats[f"a_{m}"] = float(a)
        feats["lung_pressure"] = self._ps * 1e-3
        return feats

    def _observation(self, feats: dict, targets: dict) -> np.ndarray:
        values = dict(feats)
        values.update(targets)
        return F.pack(values, self.features)

    def _info(self, feats, targets, terms=None, clipped=0) -> dict:
        info = {k: float(v) for k, v in feats.items()}
        info.update({k: float(v) for k, v in targets.items()})
        info["time"] = self.time
        info["reward_terms"] = dict(terms or {})
        info["action_clipped"] = int(clipped)
        info["action_clipped_total"] = int(self._clipped_total)
        info["success"] = bool(self.task.success(feats, targets)) if feats else False
        return info

    # ------------------------------------------------------------------ gym API
    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.sim.rng = np.random.default_rng(int(self.np_random.integers(0, 2**63 - 1)))
        self.task.reset(self.np_random, self)
        self._act = self.task.initial_activation()
        self._ps = self.task.lung_pressure()
        self._t = 0
        self._clipped_total = 0
        if self.cfg.start == "phonating":
            state, win = _warmup(self.cfg.vowel, self.cfg.params, tuple(float(a) for a in self._act),
                                 float(self._ps), float(self.cfg.warmup), self.window_n, self.task.phonation)
            self.sim.set_state(state)
            self._win[:] = win
        else:
            self.sim.reset(self._act)
            self._win[:] = 0.0
        self.last_output = self._win[-self.n_sub:].copy()
        self._feats = self._compute_features()
        targets = self.task.current_targets(self.time)
        return self._observation(self._feats, targets), self._info(self._feats, targets)

    def _parse_action(self, action):
        try:
            a = np.asarray(action, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"action: expected an array of shape ({self.n_act},) in "
                             f"[{self.action_space.low[0]:g}, {self.action_space.high[0]:g}]") from exc
        if a.shape != (self.n_act,):
            raise ValueError(f"action: expected shape ({self.n_act},) with values in "
                             f"[{self.action_space.low[0]:g}, {self.action_space.high[0]:g}], got shape {a.shape}")
        if not np.all(np.isfinite(a)):
            raise ValueError(f"action: NaN or inf in {a.tolist()}; expected finite values in "
                             f"[{self.action_space.low[0]:g}, {self.action_space.high[0]:g}]")
        lo, hi = float(self.action_space.low[0]), float(self.action_space.high[0])
        clipped = int(np.count_nonzero((a < lo) | (a > hi)))
        return np.clip(a, lo, hi), clipped

    def step(self, action):
        a, clipped = self._parse_action(action)
        self._clipped_total += clipped
        old_act, old_ps = self._act, self._ps
        if self.cfg.action_mode == "absolute":
            new_act = a[:5].copy()
            new_ps = self._lung_from_action(a[5]) if self.task.controls_breathing else self.task.lung_pressure()
        else:
            new_act = np.clip(old_act + self.cfg.max_delta * a[:5], 0.0, 1.0)
            if self.task.controls_breathing:
                span = self.cfg.ps_max - self.cfg.ps_min
                new_ps = float(np.clip(old_ps + self.cfg.max_delta * span * a[5], self.cfg.ps_min, self.cfg.ps_max))
            else:
                new_ps = self.task.lung_pressure()
        n = self.n_sub
        if self.cfg.interpolation == "ramp":
            frac = (np.arange(1, n + 1) / n)[:, None]
            rows = old_act[None, :] + frac * (new_act - old_act)[None, :]
            pl = old_ps + frac[:, 0] * (new_ps - old_ps)
        else:
            rows = new_act[None, :]
            pl = np.full(n, new_ps)
        self._act, self._ps = new_act, float(new_ps)

        error = None
        try:
            if self.task.phonation:
                k0 = self.sim.n_samples + 1
                if k0 < N_TR:
                    pl = pl * onset_ramp(k0, n, N_TR)
                out = self.sim.run(rows, pl)
                if n >= self.window_n:
                    self._win[:] = out[-self.window_n:]
                else:
                    self._win[:-n] = self._win[n:]
                    self._win[-n:] = out
                self.last_output = out
            else:
                n5 = n // 5
                post_rows = rows[4::5] if rows.shape[0] > 1 else np.repeat(rows, n5, axis=0)
                self.sim.run_posture(post_rows[:n5])
        except SimulationError as exc:
            error = exc
        self._t += 1
        targets = self.task.current_targets(self.time)
        if error is not None:
            # keep the last finite observation; end the episode
            feats = self._feats
            terms = {k: 0.0 for k in self.task.weights}
            info = self._info(feats, targets, terms, clipped)
            info["simulation_error"] = str(error)
            info["simulation_error_time"] = float(error.time)
            self.sim.reset(self._act)
            return self._observation(feats, targets), 0.0, True, False, info
        feats = self._compute_features()
        self._feats = feats
        terms = self.task.terms(feats, targets, self._act, self._ps)
        reward = float(self.task.reward(terms))
        truncated = self._t >= self.max_steps
        info = self._info(feats, targets, terms, clipped)
        return self._observation(feats, targets), reward, False, bool(truncated), info

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        from .render import render_frame
        return render_frame(self)
