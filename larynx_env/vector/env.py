"""``LarynxVectorEnv``: many larynx environments stepped in one compiled, parallel call.

Each sub-environment is a full :class:`larynx_env.envs.LarynxEnv` (its own task, targets,
seeding and noise generator), but their simulator states, tract parameters and analysis
windows live in stacked arrays, and one ``step`` advances all of them with
:func:`larynx_env.vector.kernel.advance_batch` (numba ``prange`` over envs) and computes
all observation features with one batched call. The per-env results are bit for bit
those of ``num_envs`` separate ``LarynxEnv``s with the same seeds and actions.
"""
from __future__ import annotations

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from .. import layout as L
from ..envs import features as F
from ..envs.larynx import LarynxEnv
from ..simulator import SimulationError, divergence_error, posture_divergence_error
from .kernel import advance_batch, advance_blocks, block_size, posture_batch, set_threads


def _env_kwargs(env_id: str, config: dict) -> dict:
    import larynx_env.envs  # noqa: F401  (registers the ids)
    try:
        spec = gym.spec(env_id)
    except gym.error.Error as exc:
        from ..envs import ENV_IDS
        raise ValueError(f"env_id: unknown {env_id!r}; valid: {', '.join(ENV_IDS)}") from exc
    if spec.entry_point not in ("larynx_env.envs.larynx:LarynxEnv", LarynxEnv):
        raise ValueError(f"env_id: {env_id!r} is not a larynx environment")
    kwargs = dict(spec.kwargs or {})
    kwargs.update(config)
    return kwargs


_MISSING = object()


def merge_infos(env_infos: list) -> dict:
    """Gymnasium's vector-info layout (what ``VectorEnv._add_info`` builds env by env), in one pass.

    Each key maps to an array over envs (dtype from the first env that has the key, as
    ``_add_info`` chooses it; nested dicts recursively) next to a boolean mask ``_key``.
    """
    n = len(env_infos)
    out: dict = {}
    keys = dict.fromkeys(k for d in env_infos if d is not None for k in d)
    for key in keys:
        vals = [d.get(key, _MISSING) if d is not None else _MISSING for d in env_infos]
        mask = np.array([v is not _MISSING for v in vals], dtype=np.bool_)
        first = vals[int(np.argmax(mask))]
        if isinstance(first, dict):
            arr = merge_infos([v if isinstance(v, dict) else None for v in vals])
        else:
            scalar = type(first) in (int, float, bool) or issubclass(type(first), np.number)
            if scalar and mask.all() and all(type(v) is type(first) for v in vals):
                arr = np.array(vals, dtype=type(first))        # same values as element-wise filling
            else:
                if scalar:
                    arr = np.zeros(n, dtype=type(first))
                elif isinstance(first, np.ndarray):
                    arr = np.zeros((n,) + first.shape, dtype=first.dtype)
                else:
                    arr = np.full(n, fill_value=None, dtype=object)
                for i, v in enumerate(vals):
                    if v is not _MISSING:
                        arr[i] = v
        out[key] = arr
        out[f"_{key}"] = mask
    return out


class LarynxVectorEnv(VectorEnv):
    """A natively batched ``gymnasium.vector.VectorEnv`` of larynx environments.

    Parameters
    ----------
    env_id : str
        A registered ``Larynx/<Task>-v0`` id.
    num_envs : int
        Number of sub-environments (>= 1).
    threads : int, optional
        numba threads for the batched kernel (default: all cores). Process-wide setting.
    autoreset_mode : gymnasium.vector.AutoresetMode or str
        ``NEXT_STEP`` (Gymnasium's default: the step after an episode ends resets that env
        and returns its first observation with reward 0) or ``SAME_STEP`` (reset at once;
        the last observation and info go to ``info["final_obs"]``/``info["final_info"]``).
    **config
        ``LarynxEnv`` options (EnvConfig fields and ``task_options``), shared by all envs.

    Observations, rewards, terminations, truncations and infos (in Gymnasium's
    vector-info layout with ``_key`` masks) equal those of
    ``gymnasium.vector.SyncVectorEnv`` over ``num_envs`` ``LarynxEnv``s.
    """

    def __init__(self, env_id: str, num_envs: int, threads: int | None = None,
                 autoreset_mode=AutoresetMode.NEXT_STEP, **config):
        if not isinstance(num_envs, (int, np.integer)) or num_envs < 1:
            raise ValueError(f"num_envs: expected an integer >= 1, got {num_envs!r}")
        if isinstance(autoreset_mode, str):
            names = {m.value.lower(): m for m in AutoresetMode} | {m.name.lower(): m for m in AutoresetMode}
            mode = names.get(autoreset_mode.lower().replace("-", "_"), autoreset_mode)
        else:
            mode = autoreset_mode
        if mode not in (AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP):
            raise ValueError(f"autoreset_mode: expected NEXT_STEP or SAME_STEP, got {autoreset_mode!r}")
        kwargs = _env_kwargs(env_id, config)
        kwargs.pop("render_mode", None)
        self.env_id = env_id
        self.num_envs = int(num_envs)
        self.envs = [LarynxEnv(**kwargs) for _ in range(self.num_envs)]
        e0 = self.envs[0]
        self.autoreset_mode = mode
        self.metadata = {"autoreset_mode": mode, "render_modes": []}
        self.render_mode = None
        self.single_observation_space = e0.observation_space
        self.single_action_space = e0.action_space
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.observation_names = e0.observation_names
        self.phonation = e0.task.phonation
        self.threads = set_threads(threads)

        B = self.num_envs
        # stacked storage; each sub-env's simulator state and window become views into it
        self._states = np.zeros((B, L.STATE_SIZE))
        self._wins = np.zeros((B, L.N_OUT, e0.window_n))     # column-major windows, as LarynxEnv's
        for i, env in enumerate(self.envs):
            self._states[i] = env.sim.state
            env.sim.state = self._states[i]
            env._win = self._wins[i].T
        self._tissue = np.stack([env.sim.tissue for env in self.envs])
        self._vf = np.stack([env.sim.vf for env in self.envs])
        self._sub = np.stack([env.sim.sub for env in self.envs])
        self._sup = np.stack([env.sim.sup for env in self.envs])
        self._use_noise = np.array([env.sim.noise for env in self.envs], dtype=np.bool_)
        n = e0.n_sub
        self._n = n
        if self.phonation:
            m = n if e0.cfg.interpolation == "ramp" else 1
            self._act = np.zeros((B, m, 5))
            self._pl = np.zeros((B, n))
            self._w = np.zeros((B, n))
            self._out = np.zeros((B, L.N_OUT, n))
        else:
            self._act = np.zeros((B, n // 5, 5))
            self._out = np.zeros((B, n // 5, L.N_POSTURE_OUT))
        # the block kernel needs equal section counts (true whenever the envs share a vowel)
        self._blocks = bool(len(set(self._sub[:, L.TR_N])) == 1 and len(set(self._sup[:, L.TR_N])) == 1)
        self._feat_args = F.analysis_args(e0.window_n, e0.x02_rest, e0.cfg.spl_distance) if self.phonation else ()
        self._feat_cols = np.array(F.WINDOW_COLUMNS, dtype=np.int64)
        self._feat_out = np.zeros((B, len(F.PHONATION_NAMES)))
        self._status = np.zeros(B, dtype=np.int64)
        self._active = np.zeros(B, dtype=np.bool_)
        self._obs = np.zeros((B,) + self.single_observation_space.shape, dtype=self.single_observation_space.dtype)
        self._rewards = np.zeros(B, dtype=np.float64)
        self._terminations = np.zeros(B, dtype=np.bool_)
        self._truncations = np.zeros(B, dtype=np.bool_)
        self._autoreset_envs = np.zeros(B, dtype=np.bool_)

    # ------------------------------------------------------------------ API
    def reset(self, *, seed=None, options=None):
        """Reset every env; ``seed`` is None, an int (env i gets seed + i) or a list of seeds."""
        if seed is None:
            seeds = [None] * self.num_envs
        elif isinstance(seed, (int, np.integer)):
            seeds = [int(seed) + i for i in range(self.num_envs)]
        else:
            seeds = list(seed)
            if len(seeds) != self.num_envs:
                raise ValueError(f"seed: expected {self.num_envs} seeds, got {len(seeds)}")
        self._terminations[:] = False
        self._truncations[:] = False
        self._autoreset_envs[:] = False
        env_infos = []
        for i, (env, s) in enumerate(zip(self.envs, seeds)):
            self._obs[i], info = env.reset(seed=s, options=options)
            env_infos.append(info)
        return self._obs.copy(), merge_infos(env_infos)

    def step(self, actions):
        """Step every env (see the class docstring for the autoreset behaviour)."""
        env_infos, finals = self.step_envs(actions)
        if finals:
            infos: dict = {}
            for i in range(self.num_envs):
                if i in finals:
                    infos = self._add_info(infos, {"final_obs": finals[i][0], "final_info": finals[i][1]}, i)
                infos = self._add_info(infos, env_infos[i], i)
        else:
            infos = merge_infos(env_infos)
        return (self._obs.copy(), self._rewards.copy(), self._terminations.copy(), self._truncations.copy(),
                infos)

    def step_envs(self, actions):
        """The batched step behind :meth:`step`, with per-env results.

        Fills the observation, reward, termination and truncation buffers and returns
        ``(env_infos, finals)``: the list of per-env info dicts and, in SAME_STEP mode, a
        dict env index -> (final observation, final info) of the envs that were reset.
        """
        actions = np.asarray(actions)
        expect = (self.num_envs,) + self.single_action_space.shape
        if actions.shape != expect:
            raise ValueError(f"actions: expected shape {expect} with values in "
                             f"[{self.single_action_space.low[0]:g}, {self.single_action_space.high[0]:g}], "
                             f"got {actions.shape}")
        B = self.num_envs
        env_infos: list = [None] * B
        finals: dict = {}
        clipped = [0] * B
        t0 = [0.0] * B
        active = self._active
        active[:] = False
        for i, env in enumerate(self.envs):
            if self.autoreset_mode == AutoresetMode.NEXT_STEP and self._autoreset_envs[i]:
                self._obs[i], env_infos[i] = env.reset()
                self._rewards[i] = 0.0
                self._terminations[i] = False
                self._truncations[i] = False
                continue
            rows, pl, clipped[i] = env._prepare_step(actions[i])
            active[i] = True
            t0[i] = env.sim.time
            self._act[i] = rows
            if self.phonation:
                self._pl[i] = pl
                self._w[i] = env.sim.rng.standard_normal(self._n) if env.sim.noise else 0.0

        if self.phonation and self._blocks:
            advance_blocks(self._states, self._tissue, self._vf, self._sub, self._sup, self._act, self._pl,
                           self._w, self._use_noise, self._out.transpose(0, 2, 1), self._status, active,
                           block_size(int(np.count_nonzero(active)), self.threads))
        elif self.phonation:
            advance_batch(self._states, self._tissue, self._vf, self._sub, self._sup, self._act, self._pl,
                          self._w, self._use_noise, self._out.transpose(0, 2, 1), self._status, active)
        else:
            posture_batch(self._states, self._tissue, self._act, self._out, self._status, active)
        errors: list = [None] * B
        ok = []
        shift = False
        if (self.phonation and active.all() and (self._status < 0).all()
                and np.isfinite(self._out).all()):
            # common case: every env stepped and is finite; shift all windows at once
            # (exactly LarynxEnv._apply_output for each env)
            for i, env in enumerate(self.envs):
                env.last_output = self._out[i].T         # valid until the next step
            ok = list(range(B))
            shift = True
        else:
            for i in np.flatnonzero(active):
                env = self.envs[i]
                if self._status[i] >= 0:
                    errors[i] = (divergence_error(t0[i], int(self._status[i])) if self.phonation
                                 else posture_divergence_error(env.sim.time))
                    continue
                if self.phonation:
                    try:
                        env._apply_output(self._out[i].T.copy(order="F"))
                    except SimulationError as exc:
                        errors[i] = exc
                        continue
                ok.append(i)
        physics = {}
        if ok:
            e0 = self.envs[0]
            if self.phonation and shift:
                feats = self._shift_and_features()
            elif self.phonation:
                wins = self._wins[ok]
                feats = F.phonation_features_batch(wins.transpose(0, 2, 1), e0.x02_rest, e0.cfg.spl_distance)
            else:
                feats = [F.posture_features(self.envs[i].sim.state, e0.x02_rest) for i in ok]
            physics = dict(zip(ok, feats))
        for i in np.flatnonzero(active):
            env = self.envs[i]
            (self._obs[i], self._rewards[i], self._terminations[i], self._truncations[i],
             env_infos[i]) = env._finish_step(clipped[i], errors[i], physics.get(i))
            if self.autoreset_mode == AutoresetMode.SAME_STEP and (self._terminations[i] or self._truncations[i]):
                finals[i] = (self._obs[i].copy(), env_infos[i])
                self._obs[i], env_infos[i] = env.reset()
        self._autoreset_envs = np.logical_or(self._terminations, self._truncations)
        return env_infos, finals

    def _shift_and_features(self) -> list:
        """Slide every window by this step's output and compute all features (one parallel call).

        The features equal ``LarynxEnv._apply_output`` + ``phonation_features`` per env; only
        the window rows the features read are slid (``features.WINDOW_COLUMNS``: the
        sub-envs' windows hold stale values in the others, which nothing in a vector env
        reads).
        """
        F.slide_and_features(self._wins, self._out, self._feat_cols, *self._feat_args, self._feat_out)
        names = F.PHONATION_NAMES
        return [dict(zip(names, row)) for row in self._feat_out.tolist()]

    def close_extras(self, **kwargs):
        self.envs = []
