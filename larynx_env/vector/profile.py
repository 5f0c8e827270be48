"""Where a batched env-step's time goes: the parts of :meth:`LarynxVectorEnv.step` timed.

``step_parts`` steps a :class:`~larynx_env.vector.LarynxVectorEnv` with random actions and
times its parts with wall-clock timers wrapped around them for the duration of the call
(the kernel ``advance_blocks``, the window slide and features, the action preparation with
its noise draws, the finish: targets, rewards, observations and infos). Steps in which
envs are reset (the step after their episodes ended, Gymnasium's next-step autoreset)
are reported apart, as their cost per env-step of the whole run. ``scripts/bench_env.py
--parts`` prints the table; docs/performance.md quotes it.
"""
from __future__ import annotations

import time
from contextlib import contextmanager

import numpy as np

from ..envs import features as F
from . import env as V

__all__ = ["PARTS", "step_parts", "format_parts"]

#: the timed parts: (key, owner, attribute, description)
PARTS = (
    ("kernel", V, "advance_blocks", "kernel (advance_blocks)"),
    ("features", F, "slide_and_features", "window slide and features"),
    ("prepare", V.LarynxVectorEnv, "_prepare_all", "action preparation (noise draws included)"),
    ("noise", V.LarynxVectorEnv, "_draw_noise", "  of which the noise draws"),
    ("finish", V.LarynxVectorEnv, "_finish_all", "targets, rewards, observations, infos"),
    ("step", V.LarynxVectorEnv, "step", "whole step"),
)


@contextmanager
def _timers(totals: dict):
    """Wrap every part of :data:`PARTS` with a timer adding to ``totals[key]`` (s)."""
    saved = []
    try:
        for key, owner, name, _ in PARTS:
            f = getattr(owner, name)
            saved.append((owner, name, f))

            def timed(*args, _f=f, _key=key, **kwargs):
                t = time.perf_counter()
                try:
                    return _f(*args, **kwargs)
                finally:
                    totals[_key] = totals.get(_key, 0.0) + time.perf_counter() - t
            setattr(owner, name, timed)
        yield totals
    finally:
        for owner, name, f in reversed(saved):
            setattr(owner, name, f)


def step_parts(env_id: str = "Larynx/PitchTarget-v0", num_envs: int = 64, threads: int = 1,
               steps: int = 200, rounds: int = 5, seed: int = 0, warmup: int = 60) -> dict:
    """Per-part time of the batched env-step, in microseconds per env-step.

    Parameters
    ----------
    env_id, num_envs, threads
        The vector env measured (``threads`` numba threads, fixed).
    steps, rounds
        ``rounds`` runs of ``steps`` steps each; the round with the fastest steps without
        resets is reported (a slow spell of a shared machine hits one round).
    seed, warmup
        Reset seed; steps run before measuring (compilation, caches).

    Returns
    -------
    dict
        ``parts``: key -> us per env-step over the steps without resets (keys of
        :data:`PARTS`, plus ``other``: the step's time outside the timed parts);
        ``reset_steps``: the share of steps that reset envs; ``reset_cost``: their time
        spread over all env-steps of the round (us per env-step); ``total``: the round's
        mean time per env-step, resets included; ``num_envs``, ``threads``, ``env_id``.
    """
    env = V.LarynxVectorEnv(env_id, num_envs, threads=threads)
    try:
        env.reset(seed=seed)
        rng = np.random.default_rng(seed)
        actions = rng.uniform(env.single_action_space.low, env.single_action_space.high,
                              (50,) + env.action_space.shape).astype(np.float32)
        for i in range(warmup):
            env.step(actions[i % 50])
        best = None
        totals: dict = {}                              # this step's time per part (the timers add to it)
        with _timers(totals):
            rounds_run = [_round(env, actions, steps, totals) for _ in range(rounds)]
        for sums, n_plain, n_reset, t_reset in rounds_run:
            if not n_plain:
                continue
            per = {k: v / n_plain / num_envs * 1e6 for k, v in sums.items()}
            for key, *_ in PARTS:
                per.setdefault(key, 0.0)
            per["other"] = per["step"] - per["kernel"] - per["features"] - per["prepare"] - per["finish"]
            row = {"parts": per, "reset_steps": n_reset / steps,
                   "reset_cost": t_reset / steps / num_envs * 1e6,
                   "total": (sums["step"] + t_reset) / steps / num_envs * 1e6}
            if best is None or per["step"] < best["parts"]["step"]:
                best = row
        if best is None:
            raise RuntimeError(f"step_parts: every one of the {rounds * steps} steps reset envs")
        best.update(env_id=env_id, num_envs=num_envs, threads=threads)
        return best
    finally:
        env.close()


def _round(env, actions, steps: int, totals: dict) -> tuple:
    """``steps`` steps under the timers (which add to ``totals``): the summed parts of the
    steps without resets, their number, the number of steps with resets and their time (s)."""
    sums: dict = {}
    n_plain, n_reset, t_reset = 0, 0, 0.0
    for i in range(steps):
        totals.clear()
        resets = bool(env._autoreset_envs.any())
        env.step(actions[i % 50])
        if resets:
            n_reset += 1
            t_reset += totals["step"]
        else:
            n_plain += 1
            for k, v in totals.items():
                sums[k] = sums.get(k, 0.0) + v
    return sums, n_plain, n_reset, t_reset


def format_parts(results: list) -> str:
    """A Markdown table of :func:`step_parts` results side by side (one column each)."""
    head = "| part (us per env-step) | " + " | ".join(f"{r['threads']} thread{'s' if r['threads'] > 1 else ''}"
                                                    for r in results) + " |"
    lines = [head, "|---|" + "---:|" * len(results)]
    for key, _, _, text in PARTS:
        if key != "step":
            lines.append(f"| {text} | " + " | ".join(f"{r['parts'][key]:.1f}" for r in results) + " |")
    lines.append("| other (action checks, autoreset bookkeeping, copies) | "
                 + " | ".join(f"{r['parts']['other']:.1f}" for r in results) + " |")
    lines.append("| step without resets | " + " | ".join(f"{r['parts']['step']:.1f}" for r in results) + " |")
    lines.append("| steps that reset envs, spread over all env-steps | "
                 + " | ".join(f"{r['reset_cost']:.1f} ({100 * r['reset_steps']:.0f} % of steps)" for r in results)
                 + " |")
    lines.append("| **mean env-step** | " + " | ".join(f"**{r['total']:.1f}**" for r in results) + " |")
    return "\n".join(lines)
