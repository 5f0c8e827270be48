"""Helpers shared by the test files (import them: ``from conftest import make_quiet``).

pytest puts this directory on ``sys.path`` (rootdir ``conftest.py``, no package), so the
plain functions below are importable by every test module; nothing here is a fixture.
"""
from __future__ import annotations

import csv
import os
import warnings
from pathlib import Path

import numpy as np

# The suite tests the batched kernels themselves: no background compilation of them on a
# cold numba cache (larynx_env.vector.precompile), which would step vector envs env by env
# on the single-env kernels until it ends; tests/test_precompile.py turns it on to test it.
os.environ.setdefault("LARYNX_ENV_BACKGROUND_COMPILE", "0")

#: the repository root (the worktree the tests run from)
REPO = Path(__file__).resolve().parents[1]
#: the command-line scripts
SCRIPTS = REPO / "scripts"
#: reference data of the tests
DATA = Path(__file__).resolve().parent / "data"


def subprocess_env(mpl_agg: bool = True) -> dict:
    """``os.environ`` for a subprocess that must import this checkout's packages first.

    The repository is prepended to ``PYTHONPATH`` (an editable install may point at
    another checkout); ``MPLBACKEND=Agg`` unless ``mpl_agg`` is false.
    """
    env = dict(os.environ)
    env["PYTHONPATH"] = str(REPO) + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    if mpl_agg:
        env["MPLBACKEND"] = "Agg"
    return env


def read_rows(path) -> list[dict[str, str]]:
    """The rows of a CSV file with a header line, as dicts of strings."""
    with open(path, newline="", encoding="utf-8") as fh:
        return list(csv.DictReader(fh))


def make_quiet(env_id: str, **kw):
    """``gymnasium.make`` without Gymnasium's "v0 is out of date" ``DeprecationWarning``."""
    import gymnasium as gym
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        return gym.make(env_id, **kw)


def load_module(path, name: str):
    """Execute the source file ``path`` as a module named ``name`` (registered in
    ``sys.modules`` only while it runs, as numba's caching needs) and return it."""
    import importlib.util
    import sys
    spec = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod
    try:
        spec.loader.exec_module(mod)
    finally:
        del sys.modules[name]
    return mod


def drive_tuner(tuner, step_time, steps):
    """Run a vector env's thread tuner for ``steps`` steps with step times
    ``step_time(threads)``; the thread count of each step (int array)."""
    used = []
    for _ in range(steps):
        n = tuner.threads()
        used.append(n)
        tuner.record(step_time(n))
    return np.array(used)
