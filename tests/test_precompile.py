"""The batched kernels compiled in a background process on a cold cache
(larynx_env.vector.precompile): the env steps env by env meanwhile, with the same bits;
the child process compiles into the cache, never outlives its parent, and a failure
falls back to compiling in the process."""
from __future__ import annotations

import importlib
import os
import signal
import subprocess
import sys
import textwrap
import time

import numpy as np

from larynx_env.envs import features as F
from larynx_env.envs import larynx as LX
from larynx_env.physics import normal
from larynx_env.vector import LarynxVectorEnv, precompile
from larynx_env.vector import env as venv
from test_vector import run_both, same


class _FakeJob:
    """A background job that ends after ``polls`` polls."""

    def __init__(self, polls: int):
        self.polls = polls

    def done(self) -> bool:
        self.polls -= 1
        return self.polls < 0

    def stop(self) -> None:
        pass


def _interim(monkeypatch, polls: int) -> list:
    """Make vector envs start as on a cold cache, their batched kernels ready after
    ``polls`` steps; returns a list counting the env-by-env steps."""
    each = []
    orig = LarynxVectorEnv._advance_each

    def advance_each(self, active):
        each.append(1)
        orig(self, active)

    def start(calls, nice=0):
        key = ("fake", len(precompile._jobs), time.monotonic())
        precompile._jobs[key] = _FakeJob(polls)
        return key

    monkeypatch.setattr(LarynxVectorEnv, "_advance_each", advance_each)
    monkeypatch.setattr(precompile, "start", start)
    return each


def test_env_by_env_steps_equal_separate_envs(monkeypatch):
    """The first steps env by env (single-env kernels), the rest batched: the results are
    those of separate envs bit for bit, autoresets included."""
    each = _interim(monkeypatch, polls=7)
    dones = run_both("Larynx/PitchTarget-v0", 5, 16, episode_length=0.05)
    assert dones > 0
    assert len(each) == 7


def test_env_by_env_steps_equal_batched_steps(monkeypatch):
    """Observations, rewards and the windows' buffers after env-by-env steps equal those
    after batched steps (the switch keeps the batched layout)."""
    a = LarynxVectorEnv("Larynx/PitchTarget-v0", 6)
    each = _interim(monkeypatch, polls=4)
    b = LarynxVectorEnv("Larynx/PitchTarget-v0", 6)
    same(a.reset(seed=1), b.reset(seed=1), "reset")
    rng = np.random.default_rng(2)
    for t in range(8):
        act = rng.uniform(0, 1, a.action_space.shape).astype(np.float32)
        same(a.step(act), b.step(act), f"step {t}")
        assert a._win_start == b._win_start and np.array_equal(a._win_bufs, b._win_bufs)
    assert len(each) == 4


def test_slide_and_features_each_equals_the_batched_kernel():
    rng = np.random.default_rng(0)
    B, C, W, n = 3, 18, 512, 96
    args = F.analysis_args(W, 2e-4)
    cols = np.array(F.WINDOW_COLUMNS, dtype=np.int64)
    for start in (0, 96, 2 * 96):                  # room behind the window, then moved back
        bufs = rng.normal(size=(B, C, W + 2 * n)) * 1e-5 + 1e-5
        new = rng.normal(size=(B, C, n)) * 1e-5 + 1e-5
        b1, b2 = bufs.copy(), bufs.copy()
        o1, o2 = np.zeros((B, len(F.PHONATION_NAMES))), np.zeros((B, len(F.PHONATION_NAMES)))
        s1 = F.slide_and_features(b1, start, W, new, cols, *args, o1, 2)
        s2 = F.slide_and_features_each(b2, start, W, new, cols, *args, o2, 2)
        assert s1 == s2
        assert np.array_equal(b1[:, cols], b2[:, cols]) and np.array_equal(o1, o2)


_SOURCE = textwrap.dedent("""
    from numba import njit

    @njit(cache=True)
    def f(x):
        return x * 2.0
""")


def _module(tmp_path, monkeypatch, name):
    monkeypatch.setenv(precompile.ENV_VAR, "1")       # conftest turns it off for the suite
    (tmp_path / f"{name}.py").write_text(_SOURCE)
    monkeypatch.syspath_prepend(str(tmp_path))
    return importlib.import_module(name)


def _wait(key, timeout=300.0):
    t0 = time.monotonic()
    while not precompile.ready(key):
        assert time.monotonic() - t0 < timeout, "background compilation did not end"
        time.sleep(0.05)


def test_child_compiles_into_the_cache(tmp_path, monkeypatch):
    m = _module(tmp_path, monkeypatch, "pc_child_mod")
    key = precompile.start([(m.f, (1.0,))])
    assert key is not None and not m.f.signatures
    _wait(key)
    assert m.f(1.0) == 2.0
    assert m.f.stats.cache_hits and not m.f.stats.cache_misses       # loaded: the child compiled it
    assert precompile.start([(m.f, (1.0,))]) is None                 # compiled: nothing to wait for


def test_failed_child_falls_back_to_compiling_here(tmp_path, monkeypatch):
    m = _module(tmp_path, monkeypatch, "pc_fail_mod")
    (tmp_path / "pc_fail_mod.py").unlink()                           # the child cannot import it
    key = precompile.start([(m.f, (1.0,))])
    assert key is not None
    _wait(key)
    assert m.f(1.0) == 2.0
    assert m.f.stats.cache_misses and not m.f.stats.cache_hits


def test_child_runs_at_the_niceness_asked(tmp_path, monkeypatch):
    """A job started with ``nice`` compiles at that much lower priority (its module takes
    1.5 s to import in the child: time to look at it), a job without at this process's."""
    base = os.getpriority(os.PRIO_PROCESS, 0)
    for i, nice in enumerate((7, 0)):
        name = f"pc_nice_mod{i}"
        (tmp_path / f"{name}.py").write_text("import time\ntime.sleep(1.5)\n" + _SOURCE)
        monkeypatch.setenv(precompile.ENV_VAR, "1")
        monkeypatch.syspath_prepend(str(tmp_path))
        m = importlib.import_module(name)
        key = precompile.start([(m.f, (1.0,))], nice=nice)
        pid = precompile._jobs[key].proc.pid
        seen = set()
        while not precompile.ready(key):
            try:
                seen.add(os.getpriority(os.PRIO_PROCESS, pid))
            except OSError:                     # ended between the two calls
                pass
            time.sleep(0.01)
        assert base + nice in seen and seen <= {base, base + nice}, (nice, seen)
        assert m.f(1.0) == 2.0 and m.f.stats.cache_hits            # the child compiled it


def test_vector_env_starts_its_batched_job_at_a_lower_priority(monkeypatch):
    started = []
    monkeypatch.setattr(precompile, "start", lambda calls, nice=0: started.append(nice))
    LarynxVectorEnv("Larynx/PitchTarget-v0", num_envs=2)
    assert started == [0, 10]                  # the ahead job (waited for), then the batched kernels


def test_off_by_environment_variable(tmp_path, monkeypatch):
    m = _module(tmp_path, monkeypatch, "pc_off_mod")
    monkeypatch.setenv(precompile.ENV_VAR, "0")
    assert precompile.start([(m.f, (1.0,))]) is None


def _gone(pid: int, timeout: float = 30.0) -> bool:
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        try:
            with open(f"/proc/{pid}/stat") as f:
                if f.read().rsplit(")", 1)[1].split()[0] == "Z":
                    return True
        except FileNotFoundError:
            return True
        time.sleep(0.05)
    return False


_PARENT = textwrap.dedent("""
    import sys, time
    sys.path.insert(0, {path!r})
    from larynx_env.vector import precompile
    import pc_parent_mod as m
    key = precompile.start([(m.f, (1.0,))])
    print(precompile._jobs[key].proc.pid, flush=True)
    if {sleep}:
        time.sleep(60)
""")


def test_child_ends_with_its_parent(tmp_path):
    """A parent that exits, or is killed, leaves no child behind."""
    (tmp_path / "pc_parent_mod.py").write_text(_SOURCE)
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cache"), **{precompile.ENV_VAR: "1"})
    for sleep in (False, True):
        p = subprocess.Popen([sys.executable, "-c", _PARENT.format(path=str(tmp_path), sleep=sleep)],
                             stdout=subprocess.PIPE, text=True, env=env)
        child = int(p.stdout.readline())
        if sleep:
            p.send_signal(signal.SIGKILL)
        p.wait(120)
        p.stdout.close()
        assert _gone(child), f"child {child} outlived its parent (parent {'killed' if sleep else 'exited'})"


def test_background_signatures_are_those_a_step_compiles():
    """What the child would compile is what a batched step calls: after a step (here, in
    this process), each of the env's batched calls has compiled code for exactly the
    argument types :func:`precompile.start` would hand the child."""
    v = LarynxVectorEnv("Larynx/PitchTarget-v0", 3, threads=1)
    assert v._kernel_job is None                                    # the suite compiles here
    v.reset(seed=0)
    v.step(v.action_space.sample())
    calls = v._batched_calls()
    assert {c[0].py_func.__name__ for c in calls} == {"advance_block", "slide_and_features"}
    for disp, args in calls:
        sig = tuple(disp.typeof_pyval(a) for a in args)
        assert sig in disp.overloads, (disp.py_func.__name__, sig, list(disp.overloads))
    v.close()


def test_ahead_signatures_are_those_a_reset_and_step_compile(monkeypatch):
    """What the vector env hands a child before its envs exist (the window analysis and
    the noise draws) has the argument types that its envs' first reset and steps pass on
    a cold cache (the warm-up's features, the noise's self-check, the env-by-env steps)."""
    seen = {}
    ahead = {disp.py_func.__name__: tuple(disp.typeof_pyval(a) for a in args) for disp, args in venv._ahead_calls()}

    def recording(module, name):
        orig = getattr(module, name)

        def call(*args):
            seen.setdefault(orig.py_func.__name__, set()).add(tuple(orig.typeof_pyval(a) for a in args))
            return orig(*args)
        monkeypatch.setattr(module, name, call)

    recording(F, "window_features")
    recording(normal, "_fill")
    recording(venv, "fill_rows")
    # as in a fresh process: the reset's warm-up and the noise's self-check not yet cached,
    # the first steps env by env (the batched kernels being compiled)
    LX._warmup.cache_clear()
    LX._warmup_features.cache_clear()
    monkeypatch.setattr(normal, "_checked", None)
    each = _interim(monkeypatch, polls=2)
    v = LarynxVectorEnv("Larynx/PitchTarget-v0", 3, threads=1)
    v.reset(seed=0)
    for _ in range(3):
        v.step(v.action_space.sample())
    v.close()
    assert len(each) == 2
    assert set(ahead) == {"window_features", "_fill", "fill_rows"} == set(seen)
    for name, sig in ahead.items():
        assert seen[name] == {sig}, (name, sig, seen[name])
    assert venv._phonation_task("PitchTarget-v0") and venv._phonation_task("Larynx/Hyperfunction-v1")
    assert not venv._phonation_task("Posture-v1") and not venv._phonation_task(None)
    assert not venv._phonation_task("NoSuchTask")
