"""The ways to run many larynx envs that ``scripts/bench_env.py`` times, each in a process of
its own (:class:`ModeProcess`), and the measurements over them (:func:`measure`,
:func:`threads_study`, :func:`threads_ab`).

Every mode's process is a fresh interpreter (``python -c``) that loads this file by its
path and talks to the benchmark over a socket: it imports no module of the benchmark's
own ``larynx_env`` before it builds its envs, so that with ``root`` (another checkout of
the package, e.g. the previous release) the same harness times that checkout's envs.
This is why this module imports nothing of ``larynx_env`` at module level.
"""
from __future__ import annotations

import socket
import subprocess
import sys
import time
from contextlib import contextmanager
from multiprocessing.connection import Connection
from pathlib import Path

import numpy as np

from larynx_env.vector import LarynxVectorEnv, set_threads
from larynx_env.vector.kernel import advance_blocks, block_size

__all__ = ["MODES", "NATIVE_THREADS", "REPEATS", "rate", "RandomActions", "make_runner", "serve", "ModeProcess", "measure",
           "busy_processes", "threads_study", "threads_ab"]

MODES = ("single", "sync", "subproc", "native-1t", "native-2t", "native-auto", "kernel-1t", "kernel-2t")
#: threads of the native and kernel modes (None: adaptive)
NATIVE_THREADS = {"native-1t": 1, "native-2t": 2, "native-auto": None, "kernel-1t": 1, "kernel-2t": 2}
#: rounds of :func:`measure`
REPEATS = 3
#: the checkout this file belongs to (the directory holding ``larynx_env/``)
ROOT = Path(__file__).resolve().parents[2]


def rate(step, seconds: float, per_call: int, cpu: bool = False) -> float:
    """env-steps per second of repeated ``step()`` calls over about ``seconds`` (at least 5
    calls): per second of wall-clock time, or with ``cpu`` of the process's CPU time (all
    its threads; time spent descheduled on a loaded machine does not count)."""
    clock = time.process_time if cpu else time.perf_counter
    n = 0
    t0 = clock()
    while True:
        step()
        n += 1
        dt = clock() - t0
        if dt >= seconds and n >= 5:
            return n * per_call / dt


class Single:
    """One env (``gym.make``) stepped in a Python loop."""

    def __init__(self, env_id: str, rng):
        import gymnasium as gym
        self.env = gym.make(env_id)
        self.env.reset(seed=0)
        self.actions = rng.actions(self.env.action_space.shape)
        self.per_call = 1

    def step(self):
        _, _, term, trunc, _ = self.env.step(self.actions())
        if term or trunc:
            self.env.reset()

    def reset_ms(self) -> float:
        t0 = time.perf_counter()
        for k in range(20):
            self.env.reset(seed=k)
        return (time.perf_counter() - t0) / 20 * 1e3

    def close(self):
        self.env.close()


class Sync:
    """``gymnasium.vector.SyncVectorEnv`` of ``n`` envs."""

    def __init__(self, env_id: str, n: int, rng):
        import gymnasium as gym
        self.venv = gym.vector.SyncVectorEnv([lambda: gym.make(env_id) for _ in range(n)])
        self.venv.reset(seed=0)
        self.actions, self.per_call = rng.actions(self.venv.action_space.shape), n

    def step(self):
        self.venv.step(self.actions())

    def close(self):
        self.venv.close()


def _worker(conn, env_id: str, n: int, seed: int):
    import gymnasium as gym
    venv = gym.vector.SyncVectorEnv([lambda: gym.make(env_id) for _ in range(n)])
    venv.reset(seed=seed)
    conn.send(venv.single_action_space.shape)
    while True:
        msg = conn.recv()
        if msg is None:
            break
        conn.send(venv.step(msg))
    venv.close()


class Subproc:
    """``workers`` processes, each stepping its share of the envs (a SyncVectorEnv) and
    sending observations, rewards, flags and infos back through a pipe."""

    def __init__(self, env_id: str, n: int, rng, workers: int = 2):
        import multiprocessing as mp
        ctx = mp.get_context("fork" if sys.platform.startswith("linux") else "spawn")
        self.sizes = [len(a) for a in np.array_split(np.arange(n), min(workers, n))]
        self.pipes, self.procs = [], []
        for k, m in enumerate(self.sizes):
            a, b = ctx.Pipe()
            p = ctx.Process(target=_worker, args=(b, env_id, m, 1000 * k), daemon=True)
            p.start()
            self.pipes.append(a)
            self.procs.append(p)
        self.shape = tuple(self.pipes[0].recv())
        for c in self.pipes[1:]:
            c.recv()
        self.actions, self.per_call = [rng.actions((m,) + self.shape) for m in self.sizes], n

    def step(self):
        for c, actions in zip(self.pipes, self.actions):
            c.send(actions())
        for c in self.pipes:
            c.recv()

    def close(self):
        for c in self.pipes:
            c.send(None)
        for p in self.procs:
            p.join(timeout=10)


class Native:
    """``larynx_env.vector.LarynxVectorEnv`` of ``n`` envs on ``threads`` threads of the compiled kernel."""

    def __init__(self, env_id: str, n: int, threads: int, rng):
        self.threads, self.set_threads = threads, set_threads
        self.venv = LarynxVectorEnv(env_id, n, threads=threads)
        self.venv.reset(seed=0)
        self.actions, self.per_call = rng.actions(self.venv.action_space.shape), n

    def step(self):
        self.venv.step(self.actions())

    def activate(self):
        if self.threads is not None:           # (the adaptive mode sets its own each step)
            self.set_threads(self.threads)     # the kernel's thread count is process-wide

    def close(self):
        self.venv.close()


class NativeKernel(Native):
    """The batched kernel alone (``advance_blocks``) of a :class:`Native` vector env: from a
    snapshot of its state after 30 random steps (of one held action per env with
    ``hold``), one env-step (10 ms) of every env with
    that step's activations, again and again (no features, task logic or Python per env)."""

    def __init__(self, env_id: str, n: int, threads: int, rng):
        super().__init__(env_id, n, threads, rng)
        for _ in range(30):
            super().step()
        v = self.venv
        self.snapshot = v._states.copy()
        self.active = np.ones(n, dtype=bool)
        self.advance = advance_blocks
        self.block = block_size(n, threads)
        self.out = v._out.transpose(0, 2, 1)

    def step(self):
        v = self.venv
        v._states[:] = self.snapshot
        self.advance(v._states, v._tissue, v._vf, v._sub, v._sup, v._act, v._pl, v._w, v._use_noise, self.out,
                     v._status, self.active, self.block)


class RandomActions:
    """Uniform random actions in [0, 1] (float32) from ``seed``: :meth:`actions` gives a
    source of arrays of a shape, a new draw per call, or with ``hold`` the same draw every
    call (each env holds one random action, as a policy's slowly changing commands do: the
    envs' postures, and so their collisions and lane groups, then persist)."""

    def __init__(self, seed: int, hold: bool = False):
        self.rng, self.hold = np.random.default_rng(seed), hold

    def actions(self, shape: tuple):
        if self.hold:
            held = self.rng.uniform(0, 1, shape).astype(np.float32)
            return lambda: held
        return lambda: self.rng.uniform(0, 1, shape).astype(np.float32)


def make_runner(mode: str, env_id: str, n: int, seed: int, hold: bool = False):
    """The runner of ``mode`` (one of :data:`MODES`): ``step()`` advances ``per_call`` env-steps
    (random actions, :class:`RandomActions`)."""
    rng = RandomActions(seed, hold)
    if mode == "single":
        return Single(env_id, rng)
    if mode == "sync":
        return Sync(env_id, n, rng)
    if mode == "subproc":
        return Subproc(env_id, n, rng)
    if mode.startswith("kernel"):
        return NativeKernel(env_id, n, NATIVE_THREADS[mode], rng)
    return Native(env_id, n, NATIVE_THREADS[mode], rng)


def serve(fd: int, mode: str, env_id: str, n: int, seed: int, hold: bool = False) -> None:
    """A mode's own process: build its envs, then answer ("run", seconds) with steps/s and
    ("reset_ms",) with the single env's reset time, over the socket ``fd``, until ("close",)."""
    conn = Connection(fd)
    runner = make_runner(mode, env_id, n, seed, hold)
    for _ in range(3):
        runner.step()
    conn.send("ready")
    while True:
        try:
            msg = conn.recv()
        except EOFError:                       # the benchmark is gone
            break
        if msg[0] == "run":
            if hasattr(runner, "activate"):
                runner.activate()
            conn.send(rate(runner.step, msg[1], runner.per_call, cpu=len(msg) > 2 and msg[2] == "cpu"))
        elif msg[0] == "reset_ms":
            conn.send(runner.reset_ms())
        else:
            break
    runner.close()
    conn.send("closed")


#: the program of a mode's process: ``root`` first on ``sys.path`` (when given, and this
#: checkout off it), then this file loaded by its path and :func:`serve`
_BOOT = """
import importlib.util, sys
from pathlib import Path
harness, here, root, fd, mode, env_id, n, seed, hold = sys.argv[1:]
if root:
    sys.path[:] = [root] + [q for q in sys.path if Path(q or ".").resolve() != Path(here)]
spec = importlib.util.spec_from_file_location("_larynx_env_runners", harness)
mod = importlib.util.module_from_spec(spec)
sys.modules[spec.name] = mod
spec.loader.exec_module(mod)
mod.serve(int(fd), mode, env_id, int(n), int(seed), hold == "1")
"""


class ModeProcess:
    """One mode in a process of its own (so that no mode's objects or threads slow another's);
    with ``root``, the envs of that checkout of the package; ``hold``: each env holds one
    random action (:class:`RandomActions`)."""

    def __init__(self, mode: str, env_id: str, n: int, seed: int = 0, root=None, hold: bool = False):
        ours, theirs = socket.socketpair()
        with theirs:
            args = [__file__, str(ROOT), str(root) if root else "", str(theirs.fileno()), mode, env_id, str(n),
                    str(seed), "1" if hold else "0"]
            self.proc = subprocess.Popen([sys.executable, "-c", _BOOT, *args], pass_fds=(theirs.fileno(),))
        self.conn = Connection(ours.detach())     # a failed child then ends recv() with EOFError
        try:
            ok = self.conn.recv() == "ready"
        except EOFError:
            ok = False
        if not ok:
            self.proc.wait(timeout=30)
            raise RuntimeError(f"{mode}: its benchmark process failed (traceback above)")

    def run(self, seconds: float, cpu: bool = False) -> float:
        """The mode's env-steps/s over about ``seconds`` (of CPU time with ``cpu``: :func:`rate`)."""
        self.conn.send(("run", seconds, "cpu") if cpu else ("run", seconds))
        return self.conn.recv()

    def call(self, what: str):
        self.conn.send((what,))
        return self.conn.recv()

    def close(self):
        self.conn.send(("close",))
        self.conn.recv()
        self.conn.close()
        self.proc.wait(timeout=30)


def measure(runners: dict, seconds: float, repeats: int = REPEATS, cpu: bool = False) -> dict:
    """Best env-steps/s of each runner over ``repeats`` rounds in which every runner runs
    for ``seconds / repeats`` in turn (so a slow spell of the machine hits all alike); per
    second of CPU time with ``cpu`` (:func:`rate`)."""
    best = {k: 0.0 for k in runners}
    for _ in range(repeats):
        for k, r in runners.items():
            best[k] = max(best[k], r.run(seconds / repeats, cpu=True) if cpu else r.run(seconds / repeats))
    return best


#: a CPU-bound competitor: spins until killed
_BUSY = "x = 0\nwhile True:\n    x = (x * 1103515245 + 12345) & 0x7FFFFFFF\n"


@contextmanager
def busy_processes(k: int):
    """``k`` CPU-bound processes (busy loops) running for the block, then terminated."""
    procs = [subprocess.Popen([sys.executable, "-c", _BUSY]) for _ in range(k)]
    try:
        yield procs
    finally:
        for p in procs:
            p.terminate()
            p.wait(timeout=10)


def threads_study(env_id: str, n: int, seconds: float, competitors: int) -> list:
    """Rates of the modes of :data:`NATIVE_THREADS` (native-1t/-2t/-auto, kernel-1t/-2t) at ``n``
    envs, without and with ``competitors`` CPU-bound processes."""
    modes = list(NATIVE_THREADS)
    runners = {m: ModeProcess(m, env_id, n) for m in modes}
    rows = []
    try:
        for load in (0, competitors):
            with busy_processes(load):
                time.sleep(0.5 if load else 0.0)
                best = measure(runners, seconds)
            for m in modes:
                rows.append({"mode": m, "num_envs": n, "competitors": load, "steps_per_s": round(best[m], 1),
                             "ratio_to_1t": round(best[m] / best["native-1t"], 3)})
    finally:
        for r in runners.values():
            r.close()
    return rows


def threads_ab(env_id: str, n: int, seconds: float, competitors: int, blocks: int = 8) -> dict:
    """In this process: a fixed 1-thread vector env and an adaptive one stepped in alternating
    blocks (``seconds / blocks`` each), with ``competitors`` busy processes beside them.

    Returns the median rate of each and the median and range of the per-block ratio
    adaptive / 1 thread (pairs of neighbouring blocks share the machine's state).
    """
    with busy_processes(competitors):
        fixed = LarynxVectorEnv(env_id, n, threads=1)
        auto = LarynxVectorEnv(env_id, n)
        for v in (fixed, auto):
            v.reset(seed=0)
        a = np.random.default_rng(0).uniform(0, 1, fixed.action_space.shape)
        rates: dict = {"1t": [], "auto": []}
        for _ in range(blocks):
            for name, v in (("1t", fixed), ("auto", auto)):
                if name == "1t":
                    set_threads(1)                       # (the adaptive env sets its own each step)
                rates[name].append(rate(lambda: v.step(a), seconds / blocks / 2, n))
        ratio = np.array(rates["auto"]) / np.array(rates["1t"])
        return {"competitors": competitors, "steps_per_s_1t": round(float(np.median(rates["1t"])), 1),
                "steps_per_s_auto": round(float(np.median(rates["auto"])), 1),
                "ratio_median": round(float(np.median(ratio)), 3), "ratio_min": round(float(ratio.min()), 3),
                "ratio_max": round(float(ratio.max()), 3), "auto_threads_at_end": auto._tuner.choice}
