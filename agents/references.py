"""Non-learned references for the tasks the feedback controller does not address.

* :class:`PostureInverseAgent` (``inverse``) for Posture (v0 and v1): inverts the steady-state
  posture map (activations -> strain, VP distance) by a table look-up refined with
  Gauss-Newton steps on :func:`larynx_env.posture`, then trims the command on the
  observed errors.
* :class:`VoicingScheduleAgent` (``schedule``) for VoicingGesture (v0, v1 and v2): follows the
  voiced/voiceless schedule with adduction and abduction commands switched ahead of each
  boundary.

Both are tuned on training seeds (1000-1019) and measured on held-out episodes; the
numbers are in the class docstrings and in ``docs/benchmarks.md``.
"""
from __future__ import annotations

from functools import lru_cache

import numpy as np

from larynx_env.envs.wrappers import SymmetricActions
from larynx_env.posture import posture

from .base import Agent
from .scripted import FeedbackAgent, _absolute_mode


@lru_cache(maxsize=8)
def _posture_table(params, n: int, seed: int, duration: float):
    """Steady (strain %, VP distance %) of ``n`` activation vectors (uniform in [0, 1]^5, seeded); cached."""
    a = np.random.default_rng(seed).uniform(0.0, 1.0, (n, 5))
    y = np.array([_strain_vp(posture(x, duration=duration, params=params)) for x in a])
    return a, y


def _task_reference_check(env, agent: str, task: str, how: str) -> str | None:
    """None if ``env`` is ``task`` in absolute action mode, else why the reference ``agent`` cannot act."""
    if not _absolute_mode(env):
        return f"{agent} needs action_mode='absolute'"
    if getattr(getattr(env.unwrapped, "task", None), "name", None) != task:
        return f"{agent} is the reference of {task} ({how})"
    return None


def _strain_vp(p) -> np.ndarray:
    return np.array([100.0 * p.strain, p.vp_distance_pct])


class PostureInverseAgent(Agent):
    """Inverse of the posture map for Posture-v0: constant command solved for the targets, plus a trim.

    At the first step of an episode the agent solves ``g(a) = (strain, VP distance)`` for
    the five activations ``a``, where ``g`` is the posture model's state after
    ``horizon`` s at constant activation (:func:`larynx_env.posture`, started from rest;
    the posture settles in about 0.3 s):

    1. look-up: the entry of a table of ``table_size`` random activations (computed once
       per process, about 5 s) with the least cost, the squared errors scaled by the
       task's tolerances (1 % strain, 5 % VP distance) plus ``effort_weight`` times the
       mean squared activation (the task's effort term; of the many activations that
       reach a posture, a low-effort one);
    2. refinement: up to ``newton_steps`` Gauss-Newton steps on the scaled errors with a
       finite-difference Jacobian (2 x 5, minimum-norm step, clipped to [0, 1] and
       halved until the error falls), stopping within ``rtol`` of the tolerances.

    The command is held; from step ``settle`` on, an integral trim ``gain`` J⁺ e on the
    observed errors removes what the finite horizon and the start posture leave.

    Tuning (Posture-v0 defaults, seeds 1000-1019, 20 episodes; final errors over the last
    5 steps): with the defaults 100 % success, 0.011 % strain and 0.034 % VP-distance error,
    effort 0.127. ``effort_weight`` 0.05 / 0.5 (default) / 2.0 gave effort 0.208 / 0.127 /
    0.089 at equal success (2.0: VP error 0.17 %); without the Newton refinement
    (``newton_steps`` 0, the table alone) 70 % success (0.39 % / 1.75 %). ``horizon`` 1.0 s
    instead of 0.6 s changed nothing measurable (these two with ``effort_weight`` 0.05). The trim helps a little if it starts late
    and acts gently (``settle`` 40, ``gain`` 0.2: 0.011 % / 0.034 % against 0.015 % /
    0.052 % without it); ``settle`` 30 with ``gain`` 0.5 made the errors larger (0.08 % /
    0.22 %), acting while the posture was still settling.
    """

    name = "inverse"

    def __init__(self, env, table_size: int = 1024, newton_steps: int = 6, effort_weight: float = 0.5,
                 horizon: float = 0.6, settle: int = 40, gain: float = 0.2, rtol: float = 0.05):
        super().__init__(env)
        un = env.unwrapped
        self.params = un.cfg.params
        c = un.task.config
        self.scale = np.array([1.0 / c.strain_tol, 1.0 / c.vp_tol]) if c.strain_tol > 0 and c.vp_tol > 0 \
            else np.array([1.0, 0.2])
        self.newton_steps, self.effort_weight, self.horizon = int(newton_steps), float(effort_weight), float(horizon)
        self.settle, self.gain, self.rtol = int(settle), float(gain), float(rtol)
        self.table_a, self.table_y = _posture_table(self.params, int(table_size), 12345, 1.0)
        self.reset()

    @classmethod
    def applicable(cls, env) -> str | None:
        return _task_reference_check(env, cls.name, "Posture", "it inverts the posture map")

    def _g(self, a) -> np.ndarray:
        return _strain_vp(posture(np.clip(a, 0.0, 1.0), duration=self.horizon, params=self.params))

    def _jacobian(self, a, y, h: float = 1e-3) -> np.ndarray:
        J = np.zeros((2, 5))
        for i in range(5):
            d = np.zeros(5)
            d[i] = h if a[i] + h <= 1.0 else -h
            J[:, i] = (self._g(a + d) - y) / d[i]
        return J

    def solve(self, target: np.ndarray) -> np.ndarray:
        """Activations whose posture after ``horizon`` s is ``target`` (strain %, VP distance %)."""
        err = (self.table_y - target) * self.scale
        cost = np.sum(err ** 2, axis=1) + self.effort_weight * np.mean(self.table_a ** 2, axis=1) * 100.0
        a = self.table_a[int(np.argmin(cost))].copy()
        y = self._g(a)
        e = np.linalg.norm((y - target) * self.scale)
        for _ in range(self.newton_steps):
            if e < self.rtol:
                break
            J = self._jacobian(a, y) * self.scale[:, None]
            step = np.linalg.pinv(J) @ ((target - y) * self.scale)
            for _ in range(6):      # backtracking: accept the first step that lowers the error
                a_new = np.clip(a + step, 0.0, 1.0)
                y_new = self._g(a_new)
                e_new = np.linalg.norm((y_new - target) * self.scale)
                if e_new < e:
                    a, y, e = a_new, y_new, e_new
                    break
                step = 0.5 * step
            else:
                break
        self._J = self._jacobian(a, y)
        return a

    def reset(self):
        self.command = None
        self.k = 0

    def act(self, obs):
        target = np.array([self.obs_value(obs, "target_strain"), self.obs_value(obs, "target_vp_distance")])
        if self.command is None:
            self.command = self.solve(target)
            self._Jp = np.linalg.pinv(self._J)
        self.k += 1
        if self.k > self.settle:
            y = np.array([self.obs_value(obs, "strain"), self.obs_value(obs, "vp_distance")])
            self.command = np.clip(self.command + self.gain * (self._Jp @ (target - y)), 0.0, 1.0)
        return self.command.astype(np.float32)


class VoicingScheduleAgent(Agent):
    """Schedule follower for VoicingGesture-v0, -v1 and -v2: adduct for the vowels, abduct for /h/, ahead of time.

    The agent reads the observed target (``target_voiced``) and the time to the next
    boundary (``time_to_switch``) and commands

    * voiced: LCA = IA = ``adduction``, PCA = 0;
    * voiceless: LCA = IA = ``abduction``, PCA = ``pca``;

    with CT = ``ct``, TA = ``ta`` throughout. It switches to the next segment's command
    once ``time_to_switch`` falls below ``lead_on`` (before a vowel: oscillation needs
    time to build up) or ``lead_off`` (before an /h/: the folds need time to part),
    except after the last boundary of the schedule (counted from the task's
    ``n_syllables``), where the last target holds. On -v1 ``time_to_switch`` reads 2 s
    (-v2: 0.5 s) in the final segment, so the count changes nothing there; on -v0 it is
    what keeps the agent from switching at the schedule's last edge.

    Tuning (seeds 1000-1019, 10 episodes per setting, vowel /ɑ/, 0.8 kPa; by mean return):
    levels from the task's documented thresholds (voiced for LCA = IA >= 0.45, apart for
    <= 0.4 at CT/TA = 0.1/0.2). A first grid (leads 0 / 0.03 / 0.06 s, adduction 0.5 / 0.7,
    PCA 0 / 0.3) was best at its edge (leads 0.06 s, adduction 0.7: return 86.6, voicing
    matched on 85 % of the steps; PCA 0.3 did not help, 84.9); a second (leads 0.06 / 0.09
    / 0.12 s, adduction 0.7 / 0.85 / 1.0, PCA 0) chose the defaults ``lead_on`` =
    ``lead_off`` = 0.09 s, ``adduction`` 0.7, ``pca`` 0: return 97.7, voicing matched on
    97 % of the steps (no lead: about 60 %). A third grid, at the control period's
    resolution (``lead_on`` 0.09 / 0.10 / 0.11 / 0.12 s × ``lead_off`` 0.08 / 0.09 / 0.10 /
    0.11 s, 20 episodes on VoicingGesture-v2), moved ``lead_on`` to 0.10 s: voicing error
    0.88 %, return 99.24 (0.09 / 0.09 s: 2.96 %, 97.65; 0.11 / 0.09 s: 2.92 %; 0.10 /
    0.10 s: 1.21 %). Most misses left are one step of late voicing at a vowel's onset.
    """

    name = "schedule"

    def __init__(self, env, adduction: float = 0.7, abduction: float = 0.0, pca: float = 0.0,
                 ct: float = 0.1, ta: float = 0.2, lead_on: float = 0.10, lead_off: float = 0.09):
        super().__init__(env)
        self.n_edges = 2 * int(env.unwrapped.task.config.n_syllables)   # boundaries after t = 0
        self.voiced_cmd = np.array([adduction, adduction, 0.0, ct, ta], dtype=np.float32)
        self.voiceless_cmd = np.array([abduction, abduction, pca, ct, ta], dtype=np.float32)
        self.lead_on, self.lead_off = float(lead_on), float(lead_off)
        self.reset()

    @classmethod
    def applicable(cls, env) -> str | None:
        return _task_reference_check(env, cls.name, "VoicingGesture", "it follows the voicing schedule")

    def reset(self):
        self.segment = 0          # index of the current target segment
        self.last_target = None

    def act(self, obs):
        voiced = self.obs_value(obs, "target_voiced") > 0.5
        if self.last_target is not None and voiced != self.last_target:
            self.segment += 1
        self.last_target = voiced
        t_switch = self.obs_value(obs, "time_to_switch")
        more = self.segment < self.n_edges - 1      # another boundary follows this segment
        lead = self.lead_off if voiced else self.lead_on
        if more and 0.0 < t_switch <= lead:
            voiced = not voiced
        return (self.voiced_cmd if voiced else self.voiceless_cmd).copy()


class CompensationAgent(FeedbackAgent):
    """Feedback reference for ParalysisCompensation-v0: the f0/SPL controller of
    :class:`~agents.scripted.FeedbackAgent` driving both sides with one command, at a higher
    adduction so that the paretic side (which receives ``r`` times its command, r = 0.4–0.7)
    still brings its vocal process to the midline.

    The feedforward map is the symmetric larynx's (the healthy side's muscles and CT of both
    sides act in full; the paretic side's RLN muscles at ``r``), so the integral trims on the
    observed f0 and SPL errors do the rest. Both sides receive the same command: the paretic
    side needs it to adduct, and commanding the healthy side alone harder would only raise
    its hyperfunction penalty.

    Tuning (seeds 1000–1019, 20 episodes, the FeedbackAgent's gains and settling kept; by
    mean return): adduction 0.7: return 22.8, success 65 %, 3.12 st / 4.18 dB; 0.8: 23.8,
    70 %, 2.80 st / 1.32 dB; 0.9: 24.2, 60 %, 0.98 st / 0.71 dB; 1.0: 24.1, 45 %,
    1.13 st / 0.66 dB (healthy-side hyperfunction term 0.13 instead of 0.015). Default 0.9.
    Lower adduction leaves more glottal leakage (DC flow
    85 mL/s at 0.7 against 39 at 0.9, episode means).

    Parameters
    ----------
    env : Larynx/ParalysisCompensation-v0 (absolute action mode, 10 muscle actions and the
        lung pressure).
    adduction : float
        LCA = IA command of both sides (default 0.9; the symmetric feedback controller uses 0.5).
    **kwargs : the other parameters of :class:`~agents.scripted.FeedbackAgent`.
    """

    name = "compensation"

    @classmethod
    def applicable(cls, env) -> str | None:
        u = env.unwrapped
        names = getattr(u, "observation_names", ())
        if not getattr(u, "bilateral", False) or "lesion_side" not in names:
            return "compensation acts on a unilateral paralysis (ParalysisCompensation-v0)"
        if not _absolute_mode(env):
            return "compensation needs action_mode='absolute'"
        if int(np.prod(u.action_space.shape)) != 11:
            return "compensation needs 10 muscle actions and the lung pressure"
        return None

    def __init__(self, env, adduction: float = 0.9, **kwargs):
        why = self.applicable(env)
        if why:
            raise ValueError(f"env: {why}")
        # the symmetric controller acts through SymmetricActions: 5 muscles and the lung pressure
        self._symmetric = SymmetricActions(env)
        super().__init__(self._symmetric, adduction=adduction, **kwargs)

    def act(self, obs):
        return self._symmetric.action(super().act(obs))
