"""rl-zoo3 hyperparameter files from the project's tuned training configs.

    python scripts/rl_zoo_configs.py --write larynx_env/configs/rl_zoo   # larynx_env/configs/rl_zoo/ppo.yml, sac.yml
    python scripts/rl_zoo_configs.py --check larynx_env/configs/rl_zoo   # exit 1 if they are out of date

Each ``larynx_env/configs/train_*.yaml`` becomes the entry of its env id in ``<algo>.yml``, in
rl-zoo's format: ``n_envs``, ``n_timesteps`` (``total_timesteps``), ``policy``,
``normalize`` (the ``VecNormalize`` flags; rl-zoo adds the algorithm's ``gamma`` as
``scripts/train.py`` does), ``policy_kwargs``, the algorithm's hyperparameters unchanged,
and ``env_kwargs``: the ``env:`` section (``episode_length`` as ``max_episode_steps``)
with ``normalize_action: true`` — actions in [-1, 1], the map of the ``RescaleAction``
wrapper that ``scripts/train.py`` puts around every env — and ``task_options``.
Then::

    python -m rl_zoo3.train --algo ppo --env Larynx/PitchTarget-v0 --gym-packages larynx_env \\
        -conf larynx_env/configs/rl_zoo/ppo.yml
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from larynx_env.configs import CONFIG_DIR
from larynx_env.envs.config import gym_make_kwargs, load_yaml

HEADER = """\
# rl-zoo3 hyperparameters ({algo}) of larynx-env, written by scripts/rl_zoo_configs.py from the
# project's tuned configs (the test suite checks they agree): {sources}
#   python -m rl_zoo3.train --algo {algo} --env <env id> --gym-packages larynx_env -conf larynx_env/configs/rl_zoo/{algo}.yml
"""


def zoo_entry(path: Path) -> tuple[str, str, dict]:
    """``(algo, env_id, hyperparameters)`` of one training config in rl-zoo's format."""
    import yaml

    cfg = load_yaml(path)
    tr = cfg.get("train") or {}
    env_id = cfg["env_id"]
    env_kwargs = {**gym_make_kwargs(env_id, dict(cfg.get("env") or {})), "normalize_action": True}
    if cfg.get("task"):
        env_kwargs["task_options"] = dict(cfg["task"])
    hp: dict = {
        "n_envs": int(tr.get("n_envs", 8)),
        "n_timesteps": int(tr.get("total_timesteps", 100000)),
        "policy": tr.get("policy", "MlpPolicy"),
        "normalize": (f"dict(norm_obs={bool(tr.get('normalize_obs', True))}, "
                      f"norm_reward={bool(tr.get('normalize_reward', True))})"),
    }
    if tr.get("policy_kwargs"):
        hp["policy_kwargs"] = "dict(" + ", ".join(f"{k}={v!r}" for k, v in tr["policy_kwargs"].items()) + ")"
    hp.update(tr.get("hyperparams") or {})
    hp["env_kwargs"] = env_kwargs
    yaml.safe_dump(hp)                               # plain YAML types only
    return tr.get("algo", "ppo"), env_id, hp


def zoo_files(config_dir: Path = CONFIG_DIR) -> dict[str, str]:
    """File name -> YAML text of every algorithm's rl-zoo file."""
    import yaml
    by_algo: dict[str, dict] = {}
    sources: dict[str, list] = {}
    for path in sorted(config_dir.glob("train_*.yaml")):
        algo, env_id, hp = zoo_entry(path)
        if env_id in by_algo.setdefault(algo, {}):
            raise ValueError(f"{path}: a second {algo} config for {env_id}")
        by_algo[algo][env_id] = hp
        sources.setdefault(algo, []).append(f"larynx_env/configs/{path.name}")
    out = {}
    for algo, entries in sorted(by_algo.items()):
        text = HEADER.format(algo=algo, sources=", ".join(sources[algo]))
        text += yaml.safe_dump(entries, sort_keys=False, default_flow_style=None, width=100)
        out[f"{algo}.yml"] = text
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--write", metavar="DIR", help="write <algo>.yml files to DIR")
    g.add_argument("--check", metavar="DIR", help="exit 1 if the files in DIR differ")
    args = p.parse_args(argv)
    files = zoo_files()
    folder = Path(args.write or args.check)
    if args.check:
        stale = [n for n, t in files.items() if not (folder / n).is_file()
                 or (folder / n).read_text(encoding="utf-8") != t]
        if stale:
            print(f"{folder}: out of date: {stale}; run scripts/rl_zoo_configs.py --write {folder}", file=sys.stderr)
            return 1
        return 0
    folder.mkdir(parents=True, exist_ok=True)
    for name, text in files.items():
        (folder / name).write_text(text, encoding="utf-8")
        print(f"wrote {folder / name}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
