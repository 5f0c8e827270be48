"""Scripted agents: constant activation, random, and a closed-loop f0/SPL feedback controller."""
from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from larynx_env.measures import f0_refined, spl_far
from larynx_env.presets import ACTIVATION_SETS  # the paper's Table 2 sets
from larynx_env.simulate import simulate

from .base import Agent


def _absolute_mode(env) -> bool:
    return getattr(env.unwrapped, "cfg", None) is None or env.unwrapped.cfg.action_mode == "absolute"


def _bilateral(env) -> bool:
    """True for an env with 10 muscle actions (left, right)."""
    return bool(getattr(env.unwrapped, "bilateral", False))


class ConstantAgent(Agent):
    """Holds one activation vector (and lung pressure) for the whole episode.

    Parameters
    ----------
    env : the environment (absolute action mode).
    activation : 5 floats or a name of :data:`ACTIVATION_SETS` ("I", "II", "III").
    lung : float in [0, 1], the 6th action entry when the task controls breathing
        (default: the value giving 1.4 kPa with the env's pressure range).
    """

    name = "constant"

    @staticmethod
    def applicable(env) -> str | None:
        if _bilateral(env):
            return "constant acts on the 5 muscles of a symmetric larynx (wrap a bilateral env in SymmetricActions)"
        return None if _absolute_mode(env) else "constant needs action_mode='absolute'"

    def __init__(self, env, activation="I", lung: float | None = None):
        super().__init__(env)
        a = ACTIVATION_SETS[activation] if isinstance(activation, str) else activation
        a = np.asarray(a, dtype=np.float32)
        if a.shape != (5,):
            raise ValueError(f"activation: expected 5 numbers or one of {list(ACTIVATION_SETS)}")
        if self.n_act == 6:
            if lung is None:
                cfg = env.unwrapped.cfg
                lung = (1400.0 - cfg.ps_min) / (cfg.ps_max - cfg.ps_min)
            a = np.append(a, np.float32(lung))
        self.action = a

    def act(self, obs):
        return self.action.copy()


class RandomAgent(Agent):
    """Uniformly random actions from the action space (seeded)."""

    name = "random"

    def __init__(self, env, seed: int | None = None):
        super().__init__(env)
        self.rng = np.random.default_rng(seed)

    def act(self, obs):
        lo, hi = self.action_space.low, self.action_space.high
        return self.rng.uniform(lo, hi).astype(np.float32)


@lru_cache(maxsize=32)
def _steady_map(vowel: str, params, adduction: float, u_grid: tuple, ta_base: float, ta_gain: float,
                u0: float, ps_grid: tuple, spl_distance: float):
    """Steady-state f0 (Hz) and far-field SPL (dB) on a grid of pitch command u x lung pressure.

    Noise-free 1.0 s simulations (the posture settles in about 1 s), measured over the last
    100 ms. Cached per process.
    """
    f0 = np.zeros((len(u_grid), len(ps_grid)))
    spl = np.zeros_like(f0)
    for i, u in enumerate(u_grid):
        ta = float(np.clip(ta_base + ta_gain * (u - u0), 0.0, 1.0))
        for j, ps in enumerate(ps_grid):
            r = simulate([adduction, adduction, 0.0, u, ta], ps=ps, vowel=vowel, duration=1.0,
                         noise=False, params=params)
            f0[i, j] = f0_refined(r.ag[-4410:])[0]
            spl[i, j] = spl_far(r.u_lips[-4410:], distance=spl_distance)
    return f0, spl


class FeedbackAgent(Agent):
    """Closed-loop controller of f0 (by CT) and SPL (by lung pressure).

    The controller has a feedforward and a feedback part.

    * Feedforward: at construction it computes, for the env's vowel, a steady-state map of
      f0 and far-field SPL over a "pitch command" u in [0, 1] (CT = u, TA = ta_base +
      ta_gain (u - u0), by default TA fixed at 0.4; LCA = IA = ``adduction``, PCA = 0) and over lung pressure (a few
      1.0 s noise-free simulations, cached). At reset and whenever a target changes, it
      inverts the map: u from the target f0, then the lung pressure from the target SPL.
    * Feedback: integral trims on the observed errors, u += k_pitch * (f0 error in
      semitones) and lung += k_spl * (SPL error in dB) per step, applied after a settling
      delay (``settle`` steps) because the posture follows a command with a lag of about
      100-200 ms. Integrators hold while the voice is off (f0 = 0), and adduction rises to
      restart phonation.

    Tuned on PitchTarget-v0 and PitchLoudness-v0 (vowel /ɑ/, 10 ms step, 20 episodes,
    seeds 1000-1019): k_pitch = 0.0005 per semitone per step, k_spl = 0.002 per dB per
    step, settle = 25 steps, TA = 0.4. Larger pitch gains or shorter settling overshoot
    (k_pitch = 0.002 with settle 15: 2.5 st mean final error instead of 0.26 st), because
    f0 is still drifting toward the steady state when the trim acts. Measured: PitchTarget
    0.26 st (success 100 %), PitchLoudness 0.34 st / 0.19 dB (95 %), LoudnessTarget
    0.12 dB (100 %).

    On PitchContour-v0 (which also observes ``target_f0_next``, the target 50 ms ahead)
    the feedforward aims at the contour extrapolated ``lookahead`` times that far ahead,
    f_ff = f_now (f_next / f_now)^lookahead, because the posture lags the command. Tuned
    on seeds 1000-1019: without it the controller trails the contour (3.44 st final error,
    5 % success); lookahead 1 (the observed target_f0_next): 2.41 st, 15 %; 2: 1.50 st,
    40 %; 3 (default): 0.80 st, 90 %; 4: 1.03 st, 80 %; 5: 1.70 st (overshoot at the turns
    of rise-fall contours). A faster trim (k_pitch 0.001, settle 15) did not help. On
    Hyperfunction-v0 the defaults were kept: lowering TA (ta_base 0.2 or 0.1, to cut CT–TA
    co-contraction) or the adduction (0.4) lost accuracy (0.84–1.97 st against 0.34 st)
    and raised the weighted penalty sum (0.095–0.23 against 0.081).

    Parameters
    ----------
    env : a phonation task env observing ``f0``, ``spl`` and ``target_f0`` and/or
        ``target_spl`` (absolute action mode).
    lookahead : float
        Extrapolation factor of the feedforward target when ``target_f0_next`` is observed
        (0 switches it off; default 3).
    """

    name = "feedback"

    @staticmethod
    def applicable(env) -> str | None:
        """None if the controller can act in ``env``, else the reason it cannot."""
        names = getattr(env.unwrapped, "observation_names", ())
        if _bilateral(env):
            return "feedback acts on the 5 muscles of a symmetric larynx (wrap a bilateral env in SymmetricActions)"
        if not _absolute_mode(env):
            return "feedback needs action_mode='absolute'"
        if "f0" not in names:
            return "feedback needs a phonation task (it observes f0)"
        if "target_f0" not in names and "target_spl" not in names:
            return "feedback needs an f0 or SPL target (target_f0 / target_spl)"
        return None

    def __init__(self, env, k_pitch: float = 0.0005, k_spl: float = 0.002, adduction: float = 0.5,
                 u0: float = 0.2, ta_base: float = 0.4, ta_gain: float = 0.0, settle: int = 25,
                 n_grid: int = 21, lookahead: float = 3.0):
        super().__init__(env)
        un = env.unwrapped
        self.k_pitch, self.k_spl, self.settle = k_pitch, k_spl, int(settle)
        self.adduction, self.u0, self.ta_base, self.ta_gain = adduction, u0, ta_base, ta_gain
        self.lookahead = float(lookahead) if self.has("target_f0_next") else 0.0
        self.control_pitch = self.has("target_f0")
        self.control_spl = self.has("target_spl") and self.n_act == 6
        self.cfg = un.cfg
        if self.n_act == 6:
            ps_grid = tuple(float(p) for p in np.linspace(max(300.0, self.cfg.ps_min), self.cfg.ps_max, 6))
        else:
            ps_grid = (float(un.task.lung_pressure()),)
        self.u_grid = tuple(float(u) for u in np.linspace(0.0, 1.0, n_grid))
        self.ps_grid = np.array(ps_grid)
        self.f0_map, self.spl_map = _steady_map(self.cfg.vowel, self.cfg.params, float(adduction), self.u_grid,
                                                float(ta_base), float(ta_gain), float(u0), ps_grid,
                                                float(self.cfg.spl_distance))
        self.reset()

    # ------------------------------------------------------------ feedforward
    def _u_for_f0(self, target: float, j: int) -> float:
        f = self.f0_map[:, j]
        ok = f > 0
        if not np.any(ok):
            return self.u0
        u = np.array(self.u_grid)[ok]
        f = np.maximum.accumulate(f[ok])            # monotone envelope of f0(u)
        return float(np.interp(np.log(target), np.log(f), u))

    def _lung_for_spl(self, target: float, u: float) -> float:
        spl_u = np.array([np.interp(u, self.u_grid, self.spl_map[:, j]) for j in range(len(self.ps_grid))])
        spl_u = np.maximum.accumulate(spl_u)
        ps = float(np.interp(target, spl_u, self.ps_grid))
        return (ps - self.cfg.ps_min) / (self.cfg.ps_max - self.cfg.ps_min)

    def _feedforward(self, targets):
        j = len(self.ps_grid) // 2 if self.n_act == 6 else 0
        if self.control_spl and self.control_pitch:
            u = self._u_for_f0(targets["target_f0"], j)
            lung = self._lung_for_spl(targets["target_spl"], u)
            # refine u at the lung pressure just chosen
            ps = self.cfg.ps_min + lung * (self.cfg.ps_max - self.cfg.ps_min)
            j = int(np.argmin(np.abs(self.ps_grid - ps)))
            u = self._u_for_f0(targets["target_f0"], j)
        elif self.control_spl:
            u = self.u0
            lung = self._lung_for_spl(targets["target_spl"], u)
        else:
            u = self._u_for_f0(targets["target_f0"], j) if self.control_pitch else self.u0
            lung = None
        return u, lung

    # ------------------------------------------------------------ loop
    def reset(self):
        self.targets = None
        self.u, self.lung = self.u0, None
        self.add = self.adduction
        self.k = 0

    def act(self, obs):
        targets = {n: self.obs_value(obs, n) for n in ("target_f0", "target_spl") if self.has(n)}
        ff = dict(targets)
        if self.lookahead > 0:  # feedforward to a target ahead in time: the posture lags the command
            f_now, f_next = targets["target_f0"], self.obs_value(obs, "target_f0_next")
            if f_now > 0 and f_next > 0:
                ff["target_f0"] = f_now * (f_next / f_now) ** self.lookahead
        if self.targets is None or any(abs(ff[n] - self.targets[n]) > 1e-6 * max(1.0, abs(ff[n])) for n in ff):
            u_ff, lung_ff = self._feedforward(ff)
            if self.targets is None:
                self.u, self.lung = u_ff, lung_ff
            else:   # moving target: shift by the feedforward change, keep the trim
                du = u_ff - self._u_ff
                self.u = float(np.clip(self.u + du, 0.0, 1.0))
                if lung_ff is not None:
                    self.lung = float(np.clip(self.lung + lung_ff - self._lung_ff, 0.0, 1.0))
            self._u_ff, self._lung_ff = u_ff, lung_ff
            self.targets = ff
        f0 = self.obs_value(obs, "f0")
        voiced = f0 > 0.0
        self.k += 1
        if voiced:
            self.add = self.adduction
            if self.k > self.settle:
                if self.control_pitch:
                    err = 12.0 * math.log2(targets["target_f0"] / f0)
                    self.u = float(np.clip(self.u + self.k_pitch * err, 0.0, 1.0))
                if self.control_spl:
                    err_db = targets["target_spl"] - self.obs_value(obs, "spl")
                    self.lung = float(np.clip(self.lung + self.k_spl * err_db, 0.0, 1.0))
        else:
            self.add = min(1.0, self.add + 0.02)
        ta = float(np.clip(self.ta_base + self.ta_gain * (self.u - self.u0), 0.0, 1.0))
        a = [self.add, self.add, 0.0, self.u, ta]
        if self.n_act == 6:
            a.append(self.lung)
        return np.asarray(a, dtype=np.float32)
