"""``LarynxVectorEnv``: many larynx environments stepped in one compiled, parallel call.

Each sub-environment is a full :class:`larynx_env.envs.LarynxEnv` (its own task, targets,
seeding and noise generator), but their simulator states, tract parameters and analysis
windows live in stacked arrays, their episode states in one episode core
(:class:`larynx_env.envs.episode.Episodes`, whose row ``i`` is sub-env ``i``'s), and one
``step`` advances all of them with :func:`larynx_env.vector.kernel.advance_batch` (numba
``prange`` over envs), computes all observation features with one batched call and
finishes the step with the core's array forms, the code a single env runs as a batch of
one. The per-env results are bit for bit those of ``num_envs`` separate ``LarynxEnv``s
with the same seeds and actions. The vector env uses the sub-envs' public interface only
(:meth:`~larynx_env.envs.LarynxEnv.prepare_step`, :meth:`~larynx_env.envs.LarynxEnv.finish_step`,
:meth:`~larynx_env.envs.LarynxEnv.bind_window`, ``episode``, ...). On an empty numba
cache the batched kernels are compiled in a background process while the steps run env by
env on the single-env kernels, with the same results (:mod:`larynx_env.vector.precompile`).
"""
from __future__ import annotations

import copy
import operator
from collections.abc import Mapping

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from .. import layout as L
from ..envs import features as F
from ..envs.episode import ENDED, Episodes
from ..envs.larynx import LarynxEnv, real_array
from ..envs.tasks import TASKS
from ..envs.tasks.base import Task
from ..constants import FS, N_TR
from ..simulator import SimulationError, divergence_error, onset_ramp, posture_divergence_error
from ..validation import kernel_array
from ..physics.bilateral_kernel import MP_SIZE, advance_bilateral_batch
from ..physics.tissue import N_TISSUE_PARAMS, N_TISSUES
from ..physics.normal import ROW_DRAW, ROW_SKIP, ROW_ZERO, compile_calls, fill_rows, state_address
from . import precompile
from .kernel import advance_batch, advance_block, advance_blocks, advance_each, block_size, posture_batch
from .threads import clamp_threads, launch_numba_threads, numba_threads, thread_policy
from ..registration import ENTRY_POINT, ENV_IDS, env_id, split_versioned


def _env_spec(env_id: str):
    try:
        spec = gym.spec(env_id)
    except gym.error.Error as exc:
        raise ValueError(f"env_id: unknown {env_id!r}; valid: {', '.join(ENV_IDS)}") from exc
    if spec.entry_point not in (ENTRY_POINT, "larynx_env.envs.larynx:LarynxEnv", LarynxEnv):
        raise ValueError(f"env_id: {env_id!r} is not a larynx environment")
    return spec


def _phonation_task(task) -> bool:
    """Whether ``task`` (a task's name or registered version, or a Task) simulates phonation;
    False when it is not known."""
    if isinstance(task, Task):
        return bool(task.phonation)
    cls = TASKS.get(split_versioned(task)[0]) if isinstance(task, str) else None
    return bool(cls is not None and cls.phonation)


def _ahead_calls() -> list:
    """The single-env kernels a phonation env's first reset and step compile after the
    physics, with arguments of the types the envs pass them: the window analysis and the
    noise draws (they need neither the physics nor one another)."""
    return [F.window_call(), *compile_calls()]


def make_vector(num_envs: int = 1, task: str = "PitchTarget", max_episode_steps=None, **kwargs):
    """Vector entry point of the registered ids: ``gymnasium.make_vec(id, n, vectorization_mode="vector_entry_point")``.

    Builds a :class:`LarynxVectorEnv`; ``max_episode_steps`` (the registered episode unless
    given to ``make_vec``) sets the sub-envs' truncation, as ``TimeLimit`` does for ``gymnasium.make``.
    """
    name, version = split_versioned(task)       # the registered kwargs: "PitchTarget" (v0), "VoicingGesture-v1"
    return LarynxVectorEnv(env_id(name, version or 0), num_envs, max_episode_steps=max_episode_steps, **kwargs)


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


class _SubEnvState:
    """A sub-env in a copy of its vector env: its state without the window view (into the
    vector env's buffers), which a sub-env copied alone refuses to drop; its window and
    episode row are bound by ``LarynxVectorEnv.__setstate__``."""

    __slots__ = ("env",)

    def __init__(self, env: LarynxEnv):
        self.env = env

    def __reduce__(self):
        return LarynxEnv.from_detached_state, (self.env.detached_state(),)


class LarynxVectorEnv(VectorEnv):
    """A natively batched ``gymnasium.vector.VectorEnv`` of larynx environments.

    Parameters
    ----------
    env_id : str
        A registered ``Larynx/<Task>-v<N>`` id.
    num_envs : int
        Number of sub-environments (>= 1).
    threads : int or "adaptive", optional
        numba threads for the batched kernel. Default None: safe beside a learner
        (:func:`larynx_env.vector.threads.thread_policy`): 1 thread while the process hosts
        one (torch, JAX or TensorFlow imported) or the machine has no core to spare, else
        adaptive. ``"adaptive"``: :class:`larynx_env.vector.threads.ThreadTuner` times 1
        thread against all threads and uses the faster, re-checking after 200 steps, then
        less often while its choice holds (it times the cycle from one step's start to the
        next's, so what runs between the steps counts in it). An int: that many, fixed.
        The count holds during the env's steps only: the caller's numba setting is restored
        after each step, and torch's (OpenMP's) thread settings never change.
    render_mode : {None, "rgb_array"}
        ``render()`` returns a tuple of each env's frame (``LarynxEnv.render``).
    max_episode_steps : int, optional
        Steps per episode (instead of the ``episode_length`` option, as ``TimeLimit``).
    autoreset_mode : gymnasium.vector.AutoresetMode or str
        ``NEXT_STEP`` (Gymnasium's default: the step after an episode ends resets that env
        and returns its first observation with reward 0), ``SAME_STEP`` (reset at once;
        the last observation and info go to ``info["final_obs"]``/``info["final_info"]``)
        or ``DISABLED`` (no autoreset: reset the ended envs with
        ``reset(options={"reset_mask": mask})`` before the next step, else ``step`` raises
        ``gymnasium.error.ResetNeeded``; what TorchRL prefers).
    **config
        ``LarynxEnv`` options (EnvConfig fields and ``task_options``), shared by all envs.

    Notes
    -----
    Observations, rewards, terminations, truncations and infos (in Gymnasium's
    vector-info layout with ``_key`` masks) equal those of
    ``gymnasium.vector.SyncVectorEnv`` over ``num_envs`` ``LarynxEnv``s, bilateral envs
    (``bilateral=True``, a ``lesion``, ParalysisCompensation-v0) included: they step in
    :func:`larynx_env.physics.bilateral_kernel.advance_bilateral_batch`. So do
    ``reset(options={"reset_mask": mask})`` (only the masked envs reset; the others keep
    their observation), :meth:`call`, :meth:`get_attr` and :meth:`set_attr`, in all three
    autoreset modes and with episodes ending at different steps.
    """

    def __init__(self, env_id: str, num_envs: int, threads: int | None = None,
                 autoreset_mode=AutoresetMode.NEXT_STEP, render_mode=None, max_episode_steps=None, **config):
        if not isinstance(num_envs, (int, np.integer)) or num_envs < 1:
            raise ValueError(f"num_envs: expected an integer >= 1, got {num_envs!r}")
        if isinstance(autoreset_mode, str):
            names = {m.value.lower(): m for m in AutoresetMode} | {m.name.lower(): m for m in AutoresetMode}
            mode = names.get(autoreset_mode.lower().replace("-", "_"), autoreset_mode)
        else:
            mode = autoreset_mode
        if mode not in tuple(AutoresetMode):
            raise ValueError(f"autoreset_mode: expected one of {[m.name for m in AutoresetMode]} "
                             f"(gymnasium.vector.AutoresetMode or its name), got {autoreset_mode!r}")
        spec = _env_spec(env_id)
        kwargs = {**(spec.kwargs or {}), **config}
        if render_mode not in (None, *LarynxEnv.metadata["render_modes"]):
            raise ValueError(f"render_mode: expected None or one of {LarynxEnv.metadata['render_modes']}, "
                             f"got {render_mode!r}")
        if kwargs.get("clinical_info"):
            raise ValueError("clinical_info: not supported by the batched vector env (its steps bypass the "
                             "per-env recording); use gymnasium.vector.SyncVectorEnv of LarynxEnv for it")
        self.env_id = env_id
        self.num_envs = int(num_envs)
        # on a cold numba cache, the window analysis and the noise draws, which the first reset
        # and step compile after the physics, compile meanwhile in a background process; the
        # envs then load them from the cache (vector.precompile)
        if _phonation_task(kwargs.get("task")):
            precompile.start(_ahead_calls())
        self.envs = [LarynxEnv(render_mode=render_mode, max_episode_steps=max_episode_steps, **kwargs)
                     for _ in range(self.num_envs)]
        if self.envs[0].task.wants_episode_output():
            raise ValueError("task options that need the episode's outputs (VoicingGesture's rff_info): not "
                             "supported by the batched vector env (its steps bypass the per-env recording); use "
                             "gymnasium.vector.SyncVectorEnv of LarynxEnv for them")
        e0 = self.envs[0]
        # specs as gymnasium.make would record them: the vector env's and each sub-env's
        sub_spec = copy.deepcopy(spec)
        sub_spec.kwargs = {**kwargs, **({"render_mode": render_mode} if render_mode else {})}
        sub_spec.max_episode_steps = e0.max_steps
        for env in self.envs:
            env.spec = sub_spec
        self.spec = copy.deepcopy(sub_spec)
        self.spec.kwargs = {**sub_spec.kwargs, "num_envs": self.num_envs, "vectorization_mode": "vector_entry_point"}
        self.autoreset_mode = mode
        self.metadata = {"autoreset_mode": mode, "render_modes": list(LarynxEnv.metadata["render_modes"]),
                         "render_fps": e0.metadata["render_fps"]}
        self.render_mode = render_mode
        self._needs_reset = True
        self.single_observation_space = e0.observation_space
        self.single_action_space = e0.action_space
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.observation_names = e0.observation_names
        self.phonation = e0.task.phonation
        # threads=None: 1 beside a learner or on a busy machine, else adaptive (see vector.threads)
        launch_numba_threads()                          # (numba's start-up leaves OpenMP's settings)
        self._tuner, self.threads = thread_policy(threads)
        self._cycle_start = None                        # the adaptive choice's clock: last step's start
        # bilateral envs: two-fold states, 10 muscles, per-side output columns (own kernel)
        self.bilateral = e0.bilateral
        n_out, n_musc = e0.n_out, e0.n_musc

        B = self.num_envs
        # stacked storage; each sub-env's simulator state and window become views into it
        self._states = np.zeros((B, e0.sim.STATE_SIZE))
        # column-major windows, as LarynxEnv's, each with room for WINDOW_STEPS steps behind it
        # (F.slide_and_features appends there and moves a window back only when it is full)
        W = e0.window_n
        self._win_bufs = np.zeros((B, n_out, W + self.WINDOW_STEPS * e0.n_sub if self.phonation else W))
        self._win_start = 0
        self._bind_windows(0)
        for i, env in enumerate(self.envs):
            self._states[i] = env.sim.state
            env.sim.state = self._states[i]
        self._tissue = np.stack([env.sim.tissue for env in self.envs])
        self._vf = np.stack([env.sim.vf for env in self.envs])
        self._sub = np.stack([env.sim.sub for env in self.envs])
        self._sup = np.stack([env.sim.sup for env in self.envs])
        self._use_noise = np.array([env.sim.noise for env in self.envs], dtype=np.bool_)
        self._sims = [env.sim for env in self.envs]
        expect = (self.num_envs,) + self.single_action_space.shape
        rng = f"[{self.single_action_space.low[0]:g}, {self.single_action_space.high[0]:g}]"
        self._action_expect = (expect, rng, f"expected an array of shape {expect} with real values in {rng}")
        # each env's episode length in steps (0: none), as LarynxEnv.finish_step reads it
        self._max_steps = np.array([env.max_steps or 0 for env in self.envs], dtype=np.int64)
        self._noise_rngs = [None] * self.num_envs          # each env's generator and its state's address
        self._noise_addresses = np.zeros(self.num_envs, dtype=np.uint64)
        self._noise_all = None                             # (mode, NumPy rows) of a step of all envs
        n = e0.n_sub
        self._n = n
        self._variability = e0.sim.variability is not None
        if self.phonation:
            # per-sample rows when ramped or when the variability perturbs them sample by sample
            m = n if e0.cfg.interpolation == "ramp" or self._variability else 1
            self._act = np.zeros((B, m, n_musc))
            self._pl = np.zeros((B, n))
            self._w = np.zeros((B, n))
            self._out = np.zeros((B, n_out, n))
            self._out_views = [self._out[i].T for i in range(B)]    # each env's last_output (samples x outputs)
        else:
            self._act = np.zeros((B, n // 5, 5))
            self._out = np.zeros((B, n // 5, L.N_POSTURE_OUT))
        # the block kernel needs equal section counts (true whenever the envs share a vowel)
        self._blocks = bool(len(set(self._sub[:, L.TR_N])) == 1 and len(set(self._sup[:, L.TR_N])) == 1)
        # the window analysis's constants (one set for all envs; those of LarynxEnv's)
        self._feat_args = F.analysis_args(e0.window_n, e0.x02_rest, e0.cfg.spl_distance) if self.phonation else ()
        self._feat_cols = np.array(F.WINDOW_COLUMNS, dtype=np.int64)
        self._feat_out = np.zeros((B, len(F.PHONATION_NAMES)))
        # the episode core of all envs; each sub-env's episode state becomes its row (views)
        self.core = Episodes.for_env(e0, B)
        for i, env in enumerate(self.envs):
            self.core.assign(env.episode, slice(i, i + 1))
            env.episode = self.core.row(i)
        self._target_names = self.core.target_names
        # targets that Task.current_targets gives as a copy of task.targets (not time-varying)
        self._constant_targets = type(e0.task).current_targets is Task.current_targets
        core = self.core
        if self.phonation and e0.observation_names != core.value_names + core.target_names + core.error_names:
            raise AssertionError("observation layout differs from the batched assembly")
        self._status = np.zeros(B, dtype=np.int64)
        self._active = np.zeros(B, dtype=np.bool_)
        self._obs = np.zeros((B,) + self.single_observation_space.shape, dtype=self.single_observation_space.dtype)
        self._rewards = np.zeros(B, dtype=np.float64)
        self._terminations = np.zeros(B, dtype=np.bool_)
        self._truncations = np.zeros(B, dtype=np.bool_)
        self._autoreset_envs = np.zeros(B, dtype=np.bool_)
        self._check_kernel_arrays()
        self._was_reset = np.zeros(B, dtype=np.bool_)     # envs reset at least once (masked resets)
        # on a cold numba cache, the batched kernels compile in a background process while the
        # steps run env by env on the single-env kernels (the same bits; vector.precompile), at a
        # lower priority than this process's own compilation, which the first step waits for
        self._kernel_job = precompile.start(self._batched_calls(), nice=10) if self._batched_kernels else None

    @property
    def _batched_kernels(self) -> bool:
        """Whether the steps use ``advance_blocks`` and ``slide_and_features``."""
        return self.phonation and self._blocks and not self.bilateral

    def _batched_calls(self) -> list:
        """The batched kernels with arguments of the types a step passes them: the block
        kernel (``advance_blocks`` runs it from Python on one thread; its parallel driver
        compiles in this process on the first step with more threads) and the windows'."""
        return [(advance_block, (self._states, self._tissue, self._vf, self._sub, self._sup, self._act, self._pl,
                                 self._w, self._use_noise, self._out.transpose(0, 2, 1), self._status,
                                 np.zeros(1, dtype=np.int64))),
                (F.slide_and_features, (self._win_bufs, 0, self.envs[0].window_n, self._out, self._feat_cols,
                                        *self._feat_args, self._feat_out, 1))]

    def _kernels_ready(self) -> bool:
        """Whether the batched kernels are to be called (not being compiled in the background)."""
        if self._kernel_job is None:
            return True
        if precompile.ready(self._kernel_job):
            self._kernel_job = None
            return True
        return False

    def _advance_each(self, active) -> None:
        """``advance_batch`` env by env: the single-env kernel for each active env (statuses
        included, the same bits as ``advance_blocks``)."""
        self._status[:] = -1
        advance_each(self._states, self._tissue, self._vf, self._sub, self._sup, self._act, self._pl, self._w,
                     self._use_noise, self._out.transpose(0, 2, 1), self._status, np.flatnonzero(active).tolist())

    # ------------------------------------------------------------------ API
    def reset(self, *, seed=None, options=None):
        """Reset every env; ``seed`` is None, an int (env i gets seed + i) or a list of seeds.

        ``options`` go to every env's reset; ``options["reset_mask"]`` (bool array of shape
        ``(num_envs,)``, at least one True) resets only those envs, as
        ``SyncVectorEnv`` does: the others keep their observation and are absent from
        ``info`` (mask False). A reset that raises (a bad option, say) leaves the vector env
        unusable: ``step`` raises ``gymnasium.error.ResetNeeded`` until a reset succeeds.
        """
        self._check_open("reset")
        if isinstance(options, Mapping) and "reset_mask" in options:
            options = dict(options)                     # (the caller's dict unchanged)
            return self._reset_masked(self._check_reset_mask(options.pop("reset_mask")), seed, options)
        seeds = self._seeds(seed)
        self._needs_reset = True                 # until every env is reset
        self._terminations[:] = False
        self._truncations[:] = False
        self._autoreset_envs[:] = False
        env_infos = []
        if not self._win_bound:
            self._bind_windows()
        for i, (env, s) in enumerate(zip(self.envs, seeds)):
            self._obs[i], info = env.reset(seed=s, options=options)
            env_infos.append(info)
        self._check_kernel_arrays()
        self._needs_reset = False
        self._was_reset[:] = True
        return self._obs.copy(), merge_infos(env_infos)

    def _seeds(self, seed) -> list:
        """Each env's seed from :meth:`reset`'s ``seed`` (``ValueError`` naming it if invalid)."""
        expect = (f"expected None, a non-negative integer (env i gets seed + i) or a list of {self.num_envs} "
                  "non-negative integers or None")
        if seed is None:
            return [None] * self.num_envs
        if isinstance(seed, (int, np.integer)) and not isinstance(seed, (bool, np.bool_)):
            if seed < 0:
                raise ValueError(f"seed: {expect}, got {seed!r}")
            return [int(seed) + i for i in range(self.num_envs)]
        if isinstance(seed, (str, bytes, Mapping)) or not hasattr(seed, "__iter__"):
            raise ValueError(f"seed: {expect}, got {seed!r}")
        seeds = list(seed)
        if len(seeds) != self.num_envs:
            raise ValueError(f"seed: expected {self.num_envs} seeds, got {len(seeds)}")
        for i, s in enumerate(seeds):
            if s is not None and (isinstance(s, (bool, np.bool_)) or not isinstance(s, (int, np.integer)) or s < 0):
                raise ValueError(f"seed[{i}]: expected None or a non-negative integer, got {s!r}")
        return [None if s is None else int(s) for s in seeds]

    def _check_reset_mask(self, mask) -> np.ndarray:
        """``options["reset_mask"]`` checked as ``SyncVectorEnv`` checks it (the same error types)."""
        what = "options['reset_mask']"
        if not isinstance(mask, np.ndarray):
            raise TypeError(f"{what}: expected a numpy bool array of shape ({self.num_envs},), got {type(mask)}")
        if mask.shape != (self.num_envs,):
            raise ValueError(f"{what}: expected shape ({self.num_envs},), got {mask.shape}")
        if mask.dtype != np.bool_:
            raise TypeError(f"{what}: expected dtype bool, got {mask.dtype}")
        if not mask.any():
            raise ValueError(f"{what}: expected at least one True (an env to reset), got {mask.tolist()}")
        return mask.copy()

    def _reset_masked(self, mask: np.ndarray, seed, options: dict):
        """Reset the envs of ``mask`` (seeds as :meth:`reset`'s, the masked envs' used)."""
        seeds = self._seeds(seed)
        self._needs_reset = True                 # until the masked envs are reset
        self._terminations[mask] = False
        self._truncations[mask] = False
        self._autoreset_envs[mask] = False
        if not self._win_bound:
            self._bind_windows()
        env_infos: list = [None] * self.num_envs
        for i in np.flatnonzero(mask).tolist():
            self._obs[i], env_infos[i] = self.envs[i].reset(seed=seeds[i], options=options)
        self._check_kernel_arrays()
        self._was_reset |= mask
        self._needs_reset = not self._was_reset.all()
        return self._obs.copy(), merge_infos(env_infos)

    # ------------------------------------------------ sub-environment access (as SyncVectorEnv)
    #: sub-env attributes that the batched storage, kernels and observation layout are built
    #: from: :meth:`set_attr` refuses to replace them (make a new vector env instead)
    BOUND_ATTRIBUTES = frozenset({
        "sim", "task", "cfg", "observation_space", "action_space", "features", "observation_names",
        "n_sub", "dt", "window_n", "n_out", "n_musc", "n_act", "bilateral", "x02_rest", "last_output",
        "episode", "_win", "_win_view", "_win_buf", "_feat_args"})

    def call(self, name: str, *args, **kwargs) -> tuple:
        """Call the sub-envs' method ``name`` with ``args`` and ``kwargs`` (an attribute that
        is not callable: its value), as ``SyncVectorEnv.call``; a tuple over the envs.

        E.g. ``call("render")`` (each env's frame, also without the vector env's
        ``render_mode``: the sub-envs' own), ``call("observation_table")``. The sub-envs
        see their current windows and states. A method that steps or resets a sub-env
        bypasses the vector env's flags, as in ``SyncVectorEnv``.
        """
        self._check_open("call")
        if not isinstance(name, str):
            raise TypeError(f"name: expected an attribute name (str), got {name!r}")
        if not self._win_bound:
            self._bind_windows()
        results = []
        for env in self.envs:
            attr = env.get_wrapper_attr(name)
            results.append(attr(*args, **kwargs) if callable(attr) else attr)
        self._sync_from_envs()
        return tuple(results)

    def get_attr(self, name: str) -> tuple:
        """The sub-envs' attribute ``name`` (a method is called, as ``SyncVectorEnv.get_attr``)."""
        return self.call(name)

    def set_attr(self, name: str, values) -> None:
        """Set the sub-envs' attribute ``name``: ``values`` a list or tuple (one per env) or one
        value for all, as ``SyncVectorEnv.set_attr``. E.g. ``set_attr("max_steps", [30, 40])``
        gives the envs episodes of their own lengths (from their next step on).

        Raises ``ValueError`` for a list of the wrong length or an attribute of
        :attr:`BOUND_ATTRIBUTES` (the batched storage is built from them).
        """
        self._check_open("set_attr")
        if name in self.BOUND_ATTRIBUTES:
            raise ValueError(f"set_attr: {name!r} is bound into the batched env's storage and layout and cannot "
                             f"be replaced; make a new LarynxVectorEnv (or use gymnasium.vector.SyncVectorEnv)")
        if not isinstance(values, (list, tuple)):
            values = [values] * self.num_envs
        if len(values) != self.num_envs:
            raise ValueError(f"set_attr: values: expected a list or tuple of {self.num_envs} values (one per env) "
                             f"or a single value, got {len(values)} values")
        for env, value in zip(self.envs, values):
            env.set_wrapper_attr(name, value)
        self._sync_from_envs()

    def _sync_from_envs(self) -> None:
        """Re-read what the batched step caches of the sub-envs (their episode lengths)."""
        self._max_steps[:] = [env.max_steps or 0 for env in self.envs]

    def _check_open(self, what: str) -> None:
        if self.closed:
            raise gym.error.ClosedEnvironmentError(f"{self.env_id}: {what}() after close(); make a new vector env")

    def render(self):
        """A tuple of every env's ``rgb_array`` frame (None without ``render_mode``)."""
        if self.render_mode is None:
            return None
        self._check_open("render")
        if not self._win_bound:
            self._bind_windows()
        return tuple(env.render() for env in self.envs)

    def step(self, actions):
        """Step every env (see the class docstring for the autoreset behaviour)."""
        env_infos, finals = self.step_envs(actions, merged=True)
        if isinstance(env_infos, dict):
            infos = env_infos                  # built from the batch arrays (no env ended)
        elif finals:
            infos: dict = {}
            for i in range(self.num_envs):
                if i in finals:
                    infos = self._add_info(infos, {"final_obs": finals[i][0], "final_info": finals[i][1]}, i)
                infos = self._add_info(infos, env_infos[i], i)
        else:
            infos = merge_infos(env_infos)
        return (self._obs.copy(), self._rewards.copy(), self._terminations.copy(), self._truncations.copy(),
                infos)

    def step_envs(self, actions, merged: bool = False):
        """The batched step behind :meth:`step`, with per-env results.

        Fills the observation, reward, termination and truncation buffers and returns
        ``(infos, finals)``: the list of per-env info dicts (with ``merged=True``, when no
        env ended, the vector-info dict of :func:`merge_infos` instead) and, in SAME_STEP
        mode, a dict env index -> (final observation, final info) of the envs that were reset.

        Runs on :attr:`threads` numba threads (the adaptive choice, timed over the cycle
        since the previous step's start) and restores the caller's numba setting after.
        """
        if self._tuner is not None:
            now = self._tuner.clock()
            if self._cycle_start is not None:
                self._tuner.record(now - self._cycle_start)      # the previous step's cycle
            self._cycle_start = now
            self.threads = self._tuner.threads()
        with numba_threads(self.threads):
            return self._step_envs(actions, merged)

    def _step_envs(self, actions, merged: bool):
        self._check_open("step")
        if self._needs_reset:
            raise gym.error.ResetNeeded(f"{self.env_id}: step() before reset() or after a reset() that raised; "
                                        "call reset() first")
        if self.autoreset_mode == AutoresetMode.DISABLED and self._autoreset_envs.any():
            ended = np.flatnonzero(self._autoreset_envs).tolist()
            raise gym.error.ResetNeeded(
                f"{self.env_id}: step() after env(s) {ended} ended, with autoreset_mode DISABLED; reset them "
                f"first: reset(options={{'reset_mask': mask}}) with mask True at {ended}")
        expect, rng, msg = self._action_expect
        actions = real_array(actions, "actions", msg)
        if actions.shape != expect:
            raise ValueError(f"actions: expected shape {expect} with values in {rng}, got {actions.shape}")
        B = self.num_envs
        env_infos: list = [None] * B
        finals: dict = {}
        active = self._active
        active[:] = True
        if self.autoreset_mode == AutoresetMode.NEXT_STEP and self._autoreset_envs.any():
            if not self._win_bound:
                self._bind_windows()
            for i in np.flatnonzero(self._autoreset_envs):
                self._obs[i], env_infos[i] = self._reset_one(i)
                self._rewards[i] = 0.0
                self._terminations[i] = False
                self._truncations[i] = False
                active[i] = False
        t0 = self._states[:, L.N_SAMPLE] / FS              # simulator times, for error messages
        clipped = self._prepare_all(actions, active)

        if self.bilateral:
            advance_bilateral_batch(self._states, self._tissue, self._vf, self._sub, self._sup, self._act, self._pl,
                                    self._w, self._use_noise, self.envs[0].sim.mp, self._out.transpose(0, 2, 1),
                                    self._status, active)
        elif self.phonation and self._blocks and not self._kernels_ready():
            self._advance_each(active)
        elif self.phonation and self._blocks:
            advance_blocks(self._states, self._tissue, self._vf, self._sub, self._sup, self._act, self._pl,
                           self._w, self._use_noise, self._out.transpose(0, 2, 1), self._status, active,
                           block_size(int(np.count_nonzero(active)), self.threads))
        elif self.phonation:
            advance_batch(self._states, self._tissue, self._vf, self._sub, self._sup, self._act, self._pl,
                          self._w, self._use_noise, self._out.transpose(0, 2, 1), self._status, active)
        else:
            posture_batch(self._states, self._tissue, self._act, self._out, self._status, active)
        if (self.phonation and not self.bilateral and active.all() and (self._status == -1).all()
                and (self._blocks or np.isfinite(self._out).all())):   # the block kernel checks finiteness
            # common case: every env stepped and is finite: slide all windows at once
            # (exactly LarynxEnv.apply_output for each env) and finish from the arrays
            for env, view in zip(self.envs, self._out_views):
                if env.last_output is not view:
                    env.last_output = view               # valid until the next step
            slide = F.slide_and_features if self._kernel_job is None else F.slide_and_features_each
            start = slide(self._win_bufs, self._win_start, self._wins.shape[2], self._out,
                                         self._feat_cols, *self._feat_args, self._feat_out,
                                         F.feature_group(self.num_envs, self.threads))
            self._win_start = start
            self._wins = self._win_bufs[:, :, start:start + self._wins.shape[2]]
            self._win_bound = False                      # sub-envs' views rebound when they are used
            env_infos = self._finish_all(clipped, merged)
        else:
            self._finish_each(active, clipped, t0, env_infos)
        if self.autoreset_mode == AutoresetMode.SAME_STEP:
            ended = np.flatnonzero(self._terminations | self._truncations)
            if ended.size and not self._win_bound:
                self._bind_windows()
            for i in ended:
                if isinstance(env_infos, dict):     # not reached: a merged info means no env ended
                    raise AssertionError("merged infos with ended envs")
                finals[i] = (self._obs[i].copy(), env_infos[i])
                self._obs[i], env_infos[i] = self._reset_one(i)
        self._autoreset_envs = np.logical_or(self._terminations, self._truncations)
        return env_infos, finals

    # ------------------------------------------------------------------ copies
    #: what is rebuilt on a copy: views into the stacked arrays and the generators' raw
    #: state addresses (a copy's are its own generators'; in another process the
    #: original's addresses are not even mapped)
    _DERIVED = ("_wins", "_out_views", "_noise_rngs", "_noise_addresses", "_noise_all")

    def __getstate__(self) -> dict:
        """The vector env's state for ``pickle`` and ``copy.deepcopy`` (see :meth:`__setstate__`)."""
        state = {k: v for k, v in self.__dict__.items() if k not in self._DERIVED}
        state["envs"] = [_SubEnvState(env) for env in self.envs]     # rebound by __setstate__
        # whose last_output is this step's view of the output batch (valid until the next step)
        views = getattr(self, "_out_views", ())
        state["_last_is_view"] = [env.last_output is view for env, view in zip(self.envs, views)]
        return state

    def __setstate__(self, state: dict) -> None:
        """Rebind the copy's sub-envs to its own stacked arrays.

        A copied NumPy view is detached from its buffer, so each sub-env's simulator state,
        window and last output are pointed at the copy's ``_states``, window buffers and
        output batch again; the noise generators' addresses are taken afresh from the
        copy's generators at its next step.
        """
        last_is_view = state.pop("_last_is_view", ())
        self.__dict__.update(state)
        self._noise_rngs = [None] * self.num_envs
        self._noise_addresses = np.zeros(self.num_envs, dtype=np.uint64)
        self._noise_all = None
        if not self.envs:                                # closed
            self._wins, self._out_views = None, []
            return
        for i, env in enumerate(self.envs):
            self._states[i] = env.sim.state
            env.sim.state = self._states[i]
            env.episode = self.core.row(i)               # (the copy's core holds the same values)
        self._sims = [env.sim for env in self.envs]
        self._out_views = [self._out[i].T for i in range(self.num_envs)] if self.phonation else []
        for env, view, is_view in zip(self.envs, self._out_views, last_is_view):
            if is_view:
                env.last_output = view
        self._bind_windows()
        if self._tuner is None:
            self.threads = clamp_threads(self.threads)  # a copy in a process with fewer cores
        self._check_kernel_arrays()

    def _check_kernel_arrays(self) -> None:
        """The batched kernels' arrays, checked (shape, dtype, C-contiguous and writeable:
        the kernels index them unchecked and the env reads them back), and each sub-env's
        simulator state a view of its row of ``_states``: after construction, a copy and
        each reset (``ValueError`` naming the array)."""
        B, e0 = self.num_envs, self.envs[0]
        n = self._n
        arrays = [("_states", self._states, (B, e0.sim.STATE_SIZE), np.float64),
                  ("_tissue", self._tissue, (B, N_TISSUES, N_TISSUE_PARAMS), np.float64),
                  ("_status", self._status, (B,), np.int64),
                  ("_active", self._active, (B,), np.bool_)]
        if self.phonation:
            arrays += [("_act", self._act, (B, (1, n), e0.n_musc), np.float64),
                       ("_vf", self._vf, (B, L.VF_SIZE), np.float64),
                       ("_sub", self._sub, (B, L.TRACT_SIZE), np.float64),
                       ("_sup", self._sup, (B, L.TRACT_SIZE), np.float64),
                       ("_pl", self._pl, (B, n), np.float64),
                       ("_w", self._w, (B, n), np.float64),
                       ("_use_noise", self._use_noise, (B,), np.bool_),
                       ("_out", self._out, (B, e0.n_out, n), np.float64)]
            if self.bilateral:
                arrays.append(("envs[0].sim.mp", e0.sim.mp, (MP_SIZE,), np.float64))
        else:
            arrays += [("_act", self._act, (B, n // 5, 5), np.float64),
                       ("_out", self._out, (B, n // 5, L.N_POSTURE_OUT), np.float64)]
        for name, a, shape, dtype in arrays:
            kernel_array(a, name, shape, dtype, inplace=True)
        for i, env in enumerate(self.envs):
            s = env.sim.state
            if not (isinstance(s, np.ndarray) and s.shape == self._states[i].shape
                    and s.__array_interface__["data"][0] == self._states[i].__array_interface__["data"][0]):
                raise ValueError(f"envs[{i}].sim.state: expected the view of row {i} of the vector env's stacked "
                                 "states (set a state with sim.set_state(...), not by assigning an array)")

    def _reset_one(self, i: int):
        """Autoreset of env ``i``; if it raises, the vector env needs a reset (as after a failed one)."""
        try:
            return self.envs[i].reset()
        except BaseException:
            self._needs_reset = True
            raise

    # ------------------------------------------------------------------ step parts
    #: steps a window can slide in its buffer before it is moved back to the start
    WINDOW_STEPS = 4

    def _bind_windows(self, start: int | None = None) -> None:
        """Point ``self._wins`` and every sub-env's window (``LarynxEnv._win``) at
        ``self._win_bufs[..., start:start + W]`` (default: the current start), before a
        sub-env reads or writes its window itself (reset, render, env-by-env finish)."""
        if start is not None:
            self._win_start = int(start)
        W = self.envs[0].window_n
        self._wins = self._win_bufs[:, :, self._win_start:self._win_start + W]
        for i, env in enumerate(self.envs):
            env.bind_window(self._wins[i].T)
        self._win_bound = True

    def _prepare_all(self, actions, active) -> np.ndarray:
        """``LarynxEnv.prepare_step`` of every active env; fills the kernel inputs.

        With held actions (the default) the parsing and command update run on the whole
        batch at once, with the same element-wise operations as one env; ramps go env by
        env. Returns the number of clipped action entries per env.
        """
        B = self.num_envs
        clipped = np.zeros(B, dtype=np.int64)
        e0 = self.envs[0]
        idx = np.flatnonzero(active)
        if e0.cfg.interpolation != "hold" or not self.phonation or self.bilateral:
            for i in idx:
                rows, pl, clipped[i] = self.envs[i].prepare_step(actions[i])    # (its row of the core)
                if not self.phonation:
                    rows = self.envs[i].sim.perturb_posture(rows)
                self._act[i] = rows
                if self.phonation:
                    self._pl[i] = pl
        else:
            a = actions[idx]                               # float64 (step_envs checked the type)
            bad = ~np.isfinite(a).all(axis=1)
            if bad.any():
                i = int(idx[np.argmax(bad)])
                self.envs[i].parse_action(actions[i])      # raises the single env's message
            lo, hi = float(self.single_action_space.low[0]), float(self.single_action_space.high[0])
            out_of = (a < lo) | (a > hi)
            any_clipped = bool(out_of.any())
            if any_clipped:
                clipped[idx] = out_of.sum(axis=1)
                a = np.clip(a, lo, hi)
            a = e0.command_units(a)
            sel = slice(None) if idx.size == B else idx        # every env active: no fancy indexing
            new_act, new_ps = self.core.command(a, e0.task, sel)           # (the sub-envs' rows)
            self._act[sel, 0] = new_act
            self._pl[sel] = new_ps[:, None]
            k0 = self._states[sel, L.N_SAMPLE] + 1
            if k0.size and k0.min() < N_TR:                    # lung-pressure onset ramp (first steps only)
                for j in np.flatnonzero(k0 < N_TR).tolist():
                    self._pl[idx[j]] *= onset_ramp(int(k0[j]), self._n, N_TR)
            if any_clipped:
                self.core.clipped_total[sel] += clipped[idx]
        if self.phonation:
            self._draw_noise(active)
            if self._variability:                            # as Simulator.kernel_inputs, after the noise draws
                for i in idx.tolist():
                    rows = self._act[i, :1] if e0.cfg.interpolation == "hold" else self._act[i]
                    self._act[i], self._pl[i], self._w[i] = self.envs[i].sim.perturb(rows, self._pl[i], self._w[i])
        return clipped

    def _draw_noise(self, active) -> None:
        """This step's aspiration-noise draws of the active envs into ``self._w``.

        Each env draws from its own generator, exactly ``standard_normal`` of it (as
        ``Simulator.kernel_inputs``); all envs at once, compiled and in parallel
        (:mod:`larynx_env.physics.normal`), but those whose generator is not a PCG64 by NumPy.
        """
        rngs, addresses = self._noise_rngs, self._noise_addresses
        current = [sim.rng for sim in self._sims]
        if any([a is not b for a, b in zip(current, rngs)]):
            for i, rng in enumerate(current):
                if rng is not rngs[i]:                   # a new episode's generator (or one assigned)
                    rngs[i] = rng
                    addresses[i] = state_address(rng)
            self._noise_all = None
        all_active = bool(active.all())
        if all_active and self._noise_all is not None:   # the common step: every env, no generator changed
            mode, by_numpy = self._noise_all
        else:
            draw = active & self._use_noise
            by_numpy = np.flatnonzero(draw & (addresses == 0)).tolist()
            mode = np.where(draw & (addresses != 0), ROW_DRAW,
                            np.where(active & ~draw, ROW_ZERO, ROW_SKIP)).astype(np.int8)
            if all_active:
                self._noise_all = (mode, by_numpy)
        fill_rows(addresses, mode, self._w)
        for i in by_numpy:
            rngs[i].standard_normal(out=self._w[i])

    def _finish_each(self, active, clipped, t0, env_infos) -> None:
        """Env-by-env finish (simulation errors, posture tasks, envs being reset)."""
        if not self._win_bound:
            self._bind_windows()
        errors: list = [None] * self.num_envs
        ok = []
        for i in np.flatnonzero(active):
            env = self.envs[i]
            if self._status[i] >= 0:                    # (NONFINITE: apply_output raises below)
                errors[i] = (divergence_error(float(t0[i]), int(self._status[i]), self._states[i],
                                              self._out[i, :, int(self._status[i])]) if self.phonation
                             else posture_divergence_error(env.sim.time))
                continue
            if self.phonation:
                try:
                    env.apply_output(self._out[i].T.copy(order="F"))
                except SimulationError as exc:
                    errors[i] = exc
                    continue
            ok.append(i)
        physics = {}
        if ok:
            e0 = self.envs[0]
            if self.phonation:
                feats = F.phonation_feature_array(self._wins[ok], e0.x02_rest, e0.cfg.spl_distance)
                physics = {i: dict(zip(F.PHONATION_NAMES, row)) for i, row in zip(ok, feats.tolist())}
            else:
                physics = {i: F.posture_features(self.envs[i].sim.state, e0.x02_rest) for i in ok}
        for i in np.flatnonzero(active):
            (self._obs[i], self._rewards[i], self._terminations[i], self._truncations[i],
             env_infos[i]) = self.envs[i].finish_step(int(clipped[i]), errors[i], physics.get(i))

    def _finish_all(self, clipped, merged: bool):
        """``LarynxEnv.finish_step`` of every env from the batch arrays (all envs stepped fine).

        The features go into the episode core (every sub-env's row); targets are gathered
        per env; the reward terms, rewards, success and observations are computed for all
        envs at once by the core with env 0's task (every env's task has its options; a
        task's terms read only the features, targets and commands they are given), the
        code one env runs as a batch of one; infos are assembled for the whole batch.
        """
        B = self.num_envs
        core = self.core
        np.concatenate((self._feat_out, core.act, core.ps[:, None] * 1e-3), axis=1, out=core.values)
        core.version += 1                                # (each sub-env's features dict rebuilt when read)
        core.t += 1
        envs = self.envs
        times = core.t * envs[0].dt                      # env._t * env.dt of each env (one dt for all)
        trunc = (self._max_steps > 0) & (core.t >= self._max_steps)
        tnames = self._target_names
        # the tasks' own targets when they are constant (Task.current_targets returns a copy
        # of them), else each env's current targets
        targets_l = ([env.task.targets for env in envs] if self._constant_targets else
                     [env.task.current_targets(t) for env, t in zip(envs, times.tolist())])
        if tnames:
            get = operator.itemgetter(*tnames)           # one name: the value, else a tuple of them
            tv = np.array([get(tg) for tg in targets_l], dtype=np.float64).reshape(B, len(tnames))
        else:
            tv = np.empty((B, 0))
        # every env's task has the options of env 0's: its array forms serve all
        tv, terms_b, rewards, success = core.score(envs[0].task, tv, core.act, core.ps)
        self._rewards[:] = rewards
        self._truncations[:] = trunc
        if trunc.any():
            core.phase[trunc] = ENDED
        self._terminations[:] = False
        core.observation(tv, out=self._obs)
        if merged and not self._truncations.any():
            # Gymnasium's vector-info layout: an array per key (rows of one copy) and its mask
            cols = np.concatenate((core.values, tv), axis=1).T.copy()     # unclipped: the infos' values
            keys = core.value_names + core.target_names + core.error_names
            masks = np.ones((len(keys) + 5, B), dtype=np.bool_)
            info: dict = {}
            for j, k in enumerate(keys):
                info[k] = cols[j]
                info[f"_{k}"] = masks[j]
            j = len(keys)
            info["time"] = times
            info["_time"] = masks[j]
            info["reward_terms"] = {}           # merge_infos' layout of the terms
            for k, v in terms_b.items():
                info["reward_terms"][k] = v
                info["reward_terms"][f"_{k}"] = np.ones(B, dtype=np.bool_)
            info["_reward_terms"] = masks[j + 1]
            info["action_clipped"] = clipped.copy()
            info["_action_clipped"] = masks[j + 2]
            info["action_clipped_total"] = core.clipped_total.copy()
            info["_action_clipped_total"] = masks[j + 3]
            info["success"] = success.copy()
            info["_success"] = masks[j + 4]
            return info
        return core.infos(tv, times, terms_b, clipped, success, envs[0].task)

    def close_extras(self, **kwargs):
        self.envs = []
