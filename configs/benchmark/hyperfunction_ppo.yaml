# Benchmark config: PPO on Hyperfunction-v1 (f0 and SPL targets with hyperfunction penalties).
# scripts/benchmark.py trains it with seeds 0, 1, 2 (train.seed is set per run) and scales
# total_timesteps, eval_freq and checkpoint_freq by --budget-scale.
#
# Training-time reward shaping (the evaluation runs the registered task): the precise goal
# terms' margins narrowed from 1.5 st / 4 dB to 0.5 st / 1 dB. With the task's margins a
# 1.1 dB SPL error costs about 0.02 reward per step, less than the excess-pressure penalty
# saved by under-blowing, so PPO trades accuracy for penalties (0.57 st / 1.13 dB / 65 %
# success against the feedback controller's 0.50 st / 0.23 dB / 85 %); the narrow margins
# make the last decibel and semitone worth learning. The coarse terms keep the wide basin.
#
# Delta actions (env action_mode: delta, max_delta 0.05 per step): the policy outputs
# changes of the activations and of the lung pressure, so that an integral controller
# (change proportional to the observed error, what the feedback controller does) is a
# simple function for it to learn. Evaluations run the same env section (the same task,
# rewards and episodes as the references, in delta action mode).
#
# Hyperfunction-v1 (the signed f0 and SPL errors observed), the recipe otherwise as on v0:
# seed 0, 400k steps: 100 % / 0.10 st / 0.31 dB, penalty sum 0.077, return 38.58 (v0 seed 0:
# 98 % / 0.15 st / 0.46 dB, 0.057, 39.34; feedback controller 92 % / 0.37 st / 0.27 dB, 0.083).
# Tried 2026-12-18 for the SPL error (seed 0, 400k steps, 50 held-out episodes), not kept:
# PitchLoudness's SPL shaping, tol_db 0.1 and margin_db 0.5 in training: 90 % / 0.14 st /
# 0.75 dB, penalty sum 0.071, return 37.87 (230 s); tol_db 0.1 with margin_db 1.0: 92 % /
# 0.12 st / 0.54 dB, 0.068, 38.56 (216 s). Both miss the 91.2 dB held-out target (episode
# 5) by 3-4 dB and scatter more elsewhere: a narrow precise term gives no pull where the
# error is large and the penalties do. excess_pressure weight -0.05 in training (margins as
# this config): 100 % / 0.10 st / 0.31 dB, 0.082, 38.44 (241 s): this recipe's SPL bias
# (under-blowing, -0.12 to -0.18 dB on 20 held-out episodes) goes to +0.06 dB, but the
# scatter grows and the penalty sum nears the feedback controller's. What is left is mostly
# the SPL feature's step-to-step scatter: within-episode SD over the last 5 steps 0.19 dB
# for the seed-1 agent, 0.17 dB for the feedback controller (20 held-out episodes, where
# the agent's error is 0.28 dB and the controller's 0.30 dB).
env_id: Larynx/Hyperfunction-v1
env: {action_mode: delta}
task: {margin_st: 0.5, margin_db: 1.0}
train:
  algo: ppo
  total_timesteps: 400000
  n_envs: 8
  vec: native
  normalize_obs: true
  normalize_reward: true
  policy: MlpPolicy
  policy_kwargs: {net_arch: [64, 64], log_std_init: -0.5}
  hyperparams:
    n_steps: 256
    batch_size: 256
    n_epochs: 10
    learning_rate: 0.0005
    gamma: 0.98
    gae_lambda: 0.95
    clip_range: 0.2
    ent_coef: 0.0
  eval_freq: 40000
  eval_episodes: 10
  checkpoint_freq: 80000
