"""The batched kernels compiled in a background process when numba's cache lacks them.

From an empty cache, the batched step's kernels (``advance_block`` with its lane groups,
``slide_and_features``) cost about two thirds of the compilation before a vector env's
first step. :func:`start` (called when a :class:`~larynx_env.vector.LarynxVectorEnv` is
made) checks numba's cache for them; if one is missing, a child process (this
interpreter, ``python -c``) compiles them into the cache on another core, and the env
steps its envs one at a time with the single-env kernels, which the env's reset has
compiled already and which give the same bits (``advance_blocks`` equals a loop of
``physics.kernel.advance`` bit for bit), until :func:`ready` says the child is done; the
next step loads the batched kernels from the cache. A warm cache starts no process.
Before its envs exist, the vector env of a phonation task also starts a child for the
single-env kernels that its first reset and step compile after the physics and that do
not need it (the window analysis, the noise draws): the parent compiles the posture model
and ``advance`` meanwhile, and then loads them from the cache. The batched kernels' child
runs at a lower priority (niceness +10), so that on a machine of two cores the parent and
the first child, whose kernels the first step waits for, keep a core each.

It never stops a run: if the child fails (or cannot be started), the kernels are compiled
in this process at their next call, as without it. No compilation in the background
where it could not be saved (a read-only install, numba without these cache internals),
nor with ``LARYNX_ENV_BACKGROUND_COMPILE=0``. The child ends when this process ends
(terminated at exit; it also exits by itself when its stdin pipe from this process
closes, a crash or ``kill -9`` included), so it is never left behind. Two processes
writing one function's cache index at once can lose one entry (numba replaces the index
file atomically): a later process then compiles that entry again, never runs a stale one.
"""
from __future__ import annotations

import atexit
import importlib
import os
import pickle
import subprocess
import sys
import threading

from .. import _jit_cache

#: environment variable: ``0`` turns the background compilation off
ENV_VAR = "LARYNX_ENV_BACKGROUND_COMPILE"

_jobs: dict = {}


def cached(dispatcher, sig) -> bool | None:
    """Whether ``dispatcher`` has code for the argument types ``sig``, compiled in this
    process or in numba's cache; None when that cannot be told or a compilation could not
    be saved there (then nothing is compiled in the background)."""
    try:
        if tuple(sig) in dispatcher.overloads:
            return True
        cache = dispatcher._cache
        if not cache._enabled or isinstance(cache._impl.locator, _jit_cache._ReadOnlyInTreeMixin):
            return None
        key = cache._index_key(sig, dispatcher.targetctx.codegen())
        return key in cache._cache_file._load_index()
    except Exception:                           # another numba layout, an unreadable index: compile here
        return None


class _Job:
    """A child process compiling ``entries`` (module, function name, signature) into the
    cache, at niceness ``nice`` (added to this process's)."""

    def __init__(self, entries: list, nice: int = 0):
        paths = [p for p in sys.path if p]
        env = dict(os.environ, PYTHONPATH=os.pathsep.join(paths))
        self.proc = subprocess.Popen(
            [sys.executable, "-c", "from larynx_env.vector.precompile import _child; _child()"],
            stdin=subprocess.PIPE, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)
        try:
            self.proc.stdin.write(pickle.dumps((int(nice), entries)))
            self.proc.stdin.flush()             # the pipe stays open: its end tells the child to stop
        except OSError:
            self.stop()

    def done(self) -> bool:
        if self.proc.poll() is None:
            return False
        self._close()
        return True

    def stop(self) -> None:
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(5)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        self._close()

    def _close(self) -> None:
        try:
            self.proc.stdin.close()
        except OSError:
            pass


def start(calls, nice: int = 0) -> tuple | None:
    """Compile in a background process what of ``calls`` (``(dispatcher, args)`` pairs, the
    arguments as the caller will pass them) numba's cache lacks. Returns the job's key for
    :func:`ready`, or None if there is nothing to wait for (all cached, or no background
    compilation possible or wanted). ``nice`` (>= 0) lowers the child's CPU priority by
    that much (``os.nice``): a job that this process does not wait for yields the cores to
    the compilation this process waits for."""
    if os.environ.get(ENV_VAR, "1").strip() == "0":
        return None
    missing = []
    for disp, args in calls:
        try:
            sig = tuple(disp.typeof_pyval(a) for a in args)
        except Exception:
            return None
        have = cached(disp, sig)
        if have is None:
            return None
        if not have:
            missing.append((disp.py_func.__module__, disp.py_func.__name__, sig))
    if not missing:
        return None
    key = tuple((m, n, str(sig)) for m, n, sig in missing)
    if key not in _jobs:
        try:
            _jobs[key] = _Job(missing, nice)
        except OSError:
            return None
    return key


def ready(key) -> bool:
    """Whether the job ``key`` (of :func:`start`; None: none) has ended, successfully or not;
    a job unknown here (a copy of the env in another process) counts as ended."""
    job = _jobs.get(key) if key is not None else None
    if job is None:
        return True
    if not job.done():
        return False
    del _jobs[key]
    return True


@atexit.register
def _stop_all() -> None:
    while _jobs:
        _jobs.popitem()[1].stop()


def _exit_when_orphaned() -> None:
    sys.stdin.buffer.read()                     # returns at EOF: the parent closed the pipe or ended
    os._exit(3)


def _child() -> None:
    """The child's side: read the entries from stdin, compile them (numba saves them in its
    cache, with the package's locators: importing this module imported ``larynx_env``),
    exit 0; exit at once if the parent goes away."""
    nice, entries = pickle.load(sys.stdin.buffer)
    threading.Thread(target=_exit_when_orphaned, daemon=True).start()
    if nice > 0:
        try:
            os.nice(nice)
        except OSError:                         # not permitted here: compile at the same priority
            pass
    for module, name, sig in entries:
        getattr(importlib.import_module(module), name).compile(sig)
