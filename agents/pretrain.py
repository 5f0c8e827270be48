"""Behaviour cloning of a non-learned reference: a warm start for PPO (``train.pretrain``).

A training config may name a reference agent (``agents.make_agent`` names: ``schedule``,
``inverse``, ``feedback``, ...) whose demonstrations initialise the policy before
reinforcement learning::

    train:
      pretrain: {agent: schedule, episodes: 40, epochs: 30}

:func:`demonstrations` runs the reference in an env of the training config (same env
options, task options, wrappers; seeds ``seed + PRETRAIN_SEED_OFFSET + i``, apart from the
training and evaluation seeds). The reference acts in absolute mode; in a delta-action env
its commands become delta actions through ``LarynxEnv.action_for_command``, so it is cloned
under the same rate limit the agent has. :func:`clone` then

1. feeds the demonstrations' observations (and, with reward normalisation, their running
   discounted returns) into the ``VecNormalize`` statistics, as if PPO had seen them;
2. fits the policy's mean action to the reference's actions (mean squared error, in the
   policy's [-1, 1] action space) and, with ``value: true``, the value head to the
   discounted returns of the (normalised) demonstration rewards;

with Adam over ``epochs`` passes of minibatches of ``batch_size``. The policy's log-std is
left as configured: it sets PPO's exploration around the cloned mean.
"""
from __future__ import annotations

import numpy as np

from larynx_env.envs.config import gym_make_kwargs

from .registry import make_agent
from .vec import make_env_fn

#: keys of ``train.pretrain`` and their defaults (``agent`` is required)
PRETRAIN_KEYS = {"agent": None, "episodes": 40, "epochs": 30, "batch_size": 256, "learning_rate": 1e-3,
                 "value": True, "noise": 0.0}
#: demonstration episodes use reset seeds ``train.seed + PRETRAIN_SEED_OFFSET + i``
PRETRAIN_SEED_OFFSET = 20_000


def resolve_pretrain(spec, algo: str) -> dict | None:
    """``train.pretrain`` with its defaults filled in (None when absent); each bad key or value named."""
    if spec is None or spec is False:
        return None
    if not isinstance(spec, dict):
        raise ValueError(f"train.pretrain: expected a mapping such as {{agent: schedule}}, got {spec!r}")
    bad = [k for k in spec if k not in PRETRAIN_KEYS]
    if bad:
        raise ValueError(f"train.pretrain: unknown key(s) {bad}; valid: {sorted(PRETRAIN_KEYS)}")
    out = dict(PRETRAIN_KEYS)
    out.update(spec)
    if algo != "ppo":
        raise ValueError(f"train.pretrain: behaviour cloning is implemented for ppo, not {algo!r}")
    if not isinstance(out["agent"], str) or not out["agent"]:
        raise ValueError(f"train.pretrain.agent: expected a reference agent name (e.g. 'schedule'), got {out['agent']!r}")
    for key in ("episodes", "epochs", "batch_size"):
        v = out[key]
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1:
            raise ValueError(f"train.pretrain.{key}: must be an integer >= 1, got {v!r}")
    nz = out["noise"]
    if isinstance(nz, bool) or not isinstance(nz, (int, float)) or not 0.0 <= nz <= 2.0:
        raise ValueError(f"train.pretrain.noise: must be a number in [0, 2] (SD of the executed actions' "
                         f"perturbation), got {nz!r}")
    lr = out["learning_rate"]
    if isinstance(lr, bool) or not isinstance(lr, (int, float)) or not np.isfinite(lr) or lr <= 0:
        raise ValueError(f"train.pretrain.learning_rate: must be a positive number, got {lr!r}")
    if not isinstance(out["value"], bool):
        raise ValueError(f"train.pretrain.value: expected true or false, got {out['value']!r}")
    return out


def _reference(cfg: dict, name: str):
    """The reference agent ``name``, built on an absolute-mode twin of the config's env."""
    import gymnasium as gym
    env_cfg = {k: v for k, v in cfg["env"].items() if k not in ("action_mode", "max_delta", "normalize_action")}
    twin = gym.make(cfg["env_id"], task_options=cfg["task"] or None, **gym_make_kwargs(cfg["env_id"], env_cfg))
    return make_agent(name, twin), twin


def demonstrations(cfg: dict, name: str, episodes: int, seed: int, noise: float = 0.0) -> dict:
    """Run reference ``name`` for ``episodes`` episodes in an env of ``cfg`` (training wrappers).

    Returns a dict of arrays: ``obs`` (raw observations), ``actions`` (in the policy's
    [-1, 1] space), ``rewards``, ``episode_start`` (True at each episode's first step), and
    the reference's ``mean_return`` and ``success_rate`` (final step) over the episodes.
    With ``noise`` > 0 the executed actions are the reference's plus Gaussian noise of that
    SD (policy units, clipped to [-1, 1]), while the recorded actions stay the reference's:
    the demonstrations then show how the reference corrects states off its own path (DART).
    """
    agent, twin = _reference(cfg, name)
    env = make_env_fn(cfg["env_id"], cfg["env"], cfg["task"], seed, 0, monitor=False)()
    base = env.unwrapped
    inner = env.env            # RescaleAction(env) -> the env in its own action space
    lo, hi = inner.action_space.low.astype(np.float64), inner.action_space.high.astype(np.float64)
    obs_l, act_l, rew_l, start_l, returns, successes = [], [], [], [], [], []
    rng = np.random.default_rng(seed)
    try:
        for i in range(episodes):
            obs, info = env.reset(seed=seed + i)
            agent.reset()
            done, ret, first = False, 0.0, True
            while not done:
                env_action = base.action_for_command(np.clip(agent.act(obs), 0.0, 1.0)).astype(np.float64)
                policy_action = np.clip(-1.0 + 2.0 * (env_action - lo) / (hi - lo), -1.0, 1.0)
                obs_l.append(np.asarray(obs, dtype=np.float64))
                act_l.append(policy_action)
                start_l.append(first)
                executed = policy_action
                if noise > 0.0:
                    executed = np.clip(policy_action + noise * rng.standard_normal(policy_action.shape), -1.0, 1.0)
                obs, r, term, trunc, info = env.step(executed.astype(np.float32))
                rew_l.append(float(r))
                ret += float(r)
                first, done = False, term or trunc
            returns.append(ret)
            successes.append(bool(info.get("success", False)))
    finally:
        env.close()
        twin.close()
    return {"obs": np.array(obs_l), "actions": np.array(act_l), "rewards": np.array(rew_l),
            "episode_start": np.array(start_l), "mean_return": float(np.mean(returns)),
            "success_rate": float(np.mean(successes))}


def _discounted(rewards: np.ndarray, starts: np.ndarray, gamma: float, forward: bool) -> np.ndarray:
    """Running discounted sums per episode: forward (VecNormalize's return) or backward (value target)."""
    out = np.empty_like(rewards)
    acc = 0.0
    if forward:
        for t in range(rewards.size):
            acc = rewards[t] + (0.0 if starts[t] else gamma * acc)
            out[t] = acc
    else:
        for t in range(rewards.size - 1, -1, -1):
            end = t + 1 >= rewards.size or starts[t + 1]
            acc = rewards[t] + (0.0 if end else gamma * acc)
            out[t] = acc
    return out


def clone(model, venv, demos: dict, spec: dict, gamma: float, seed: int) -> dict:
    """Fit ``model``'s policy (SB3 PPO) to ``demos``; update ``venv``'s normalisation; return losses."""
    import torch
    from stable_baselines3.common.vec_env import VecNormalize
    obs, act, rew = demos["obs"], demos["actions"], demos["rewards"]
    starts = demos["episode_start"]
    norm = venv if isinstance(venv, VecNormalize) else None
    if norm is not None and norm.norm_obs:
        norm.obs_rms.update(obs)
        obs = norm.normalize_obs(obs)
    if norm is not None and norm.norm_reward:
        norm.ret_rms.update(_discounted(rew, starts, gamma, forward=True))
        rew = norm.normalize_reward(rew)
    target_v = _discounted(np.asarray(rew, dtype=np.float64), starts, gamma, forward=False)
    policy = model.policy
    policy.set_training_mode(True)
    torch.manual_seed(seed)
    gen = np.random.default_rng(seed)
    o_t = torch.as_tensor(obs, dtype=torch.float32)
    a_t = torch.as_tensor(act, dtype=torch.float32)
    v_t = torch.as_tensor(target_v, dtype=torch.float32)
    opt = torch.optim.Adam(policy.parameters(), lr=float(spec["learning_rate"]))
    n, bs = len(o_t), int(spec["batch_size"])
    first = last = None
    for epoch in range(int(spec["epochs"])):
        idx = gen.permutation(n)
        tot_a = tot_v = 0.0
        for b in range(0, n, bs):
            j = torch.as_tensor(idx[b:b + bs])
            features = policy.extract_features(o_t[j], policy.pi_features_extractor)
            latent_pi, latent_vf = policy.mlp_extractor(features)
            mean = policy.action_net(latent_pi)
            loss_a = torch.mean((mean - a_t[j]) ** 2)
            loss = loss_a
            loss_v = torch.zeros(())
            if spec["value"]:
                loss_v = torch.mean((policy.value_net(latent_vf).squeeze(-1) - v_t[j]) ** 2)
                loss = loss + loss_v
            opt.zero_grad()
            loss.backward()
            opt.step()
            tot_a += float(loss_a.detach()) * len(j)
            tot_v += float(loss_v.detach()) * len(j)
        cur = {"action_mse": tot_a / n, "value_mse": tot_v / n if spec["value"] else None}
        first = first or cur
        last = cur
    policy.set_training_mode(False)
    return {"first_epoch": first, "last_epoch": last}


def pretrain(model, venv, cfg: dict, spec: dict, log=print) -> dict:
    """Demonstrations of ``spec["agent"]``, then :func:`clone`; the summary stored in ``run.json``."""
    tr = cfg["train"]
    seed = int(tr["seed"]) + PRETRAIN_SEED_OFFSET
    demos = demonstrations(cfg, spec["agent"], int(spec["episodes"]), seed, float(spec["noise"]))
    losses = clone(model, venv, demos, spec, float(tr["hyperparams"].get("gamma", 0.99)), int(tr["seed"]))
    summary = {"agent": spec["agent"], "episodes": int(spec["episodes"]), "steps": int(len(demos["obs"])),
               "reference_return": demos["mean_return"], "reference_success": demos["success_rate"],
               "epochs": int(spec["epochs"]), **losses}
    log(f"pretrained on {summary['steps']} steps of '{spec['agent']}' ({spec['episodes']} episodes, return "
        f"{demos['mean_return']:.2f}); action MSE {losses['first_epoch']['action_mse']:.4f} -> "
        f"{losses['last_epoch']['action_mse']:.4f}")
    return summary
