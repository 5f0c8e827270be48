"""The natively batched vector env: equivalence with separate envs, autoreset, seeding, SB3."""
from __future__ import annotations

import numpy as np
import pytest
import gymnasium as gym
from gymnasium.vector import AutoresetMode

import larynx_env.envs  # noqa: F401
from larynx_env import layout as L
from larynx_env.envs.config import gym_make_kwargs
from larynx_env.simulator import Simulator
from larynx_env.physics.kernel import advance as ADVANCE
from larynx_env.vector import LarynxVectorEnv


def same(a, b, path=""):
    """Deep equality of observations/infos, including dtypes, key order and masks."""
    if isinstance(a, dict):
        assert isinstance(b, dict) and list(a) == list(b), (path, set(a) ^ set(b))
        for k in a:
            same(a[k], b[k], f"{path}/{k}")
        return
    if isinstance(a, (tuple, list)):
        assert isinstance(b, (tuple, list)) and len(a) == len(b), path
        for k, (x, y) in enumerate(zip(a, b)):
            same(x, y, f"{path}[{k}]")
        return
    a, b = np.asarray(a), np.asarray(b)
    assert a.dtype == b.dtype and a.shape == b.shape, (path, a.dtype, b.dtype, a.shape, b.shape)
    if a.dtype == object:
        for x, y in zip(a.ravel(), b.ravel()):
            assert (x is None) == (y is None), path
            if x is not None:
                same(x, y, path)
    else:
        assert np.array_equal(a, b), path


def run_both(env_id, n_envs, steps, mode=AutoresetMode.NEXT_STEP, seed=3, action_seed=0, after_step=None,
             **config):
    """Step the batched env and a SyncVectorEnv of separate envs with the same seeds and
    actions, asserting equal results; ``after_step(t, venv, sync)`` runs after each step.
    Returns the number of episode ends."""
    venv = LarynxVectorEnv(env_id, n_envs, autoreset_mode=mode, **config)
    kwargs = gym_make_kwargs(env_id, config)        # episode_length -> gymnasium's max_episode_steps
    sync = gym.vector.SyncVectorEnv([lambda: gym.make(env_id, **kwargs) for _ in range(n_envs)],
                                    autoreset_mode=mode)
    r1, r2 = venv.reset(seed=seed), sync.reset(seed=seed)
    same(r1, r2, "reset")
    rng = np.random.default_rng(action_seed)
    dones = 0
    for t in range(steps):
        a = rng.uniform(0, 1, venv.action_space.shape).astype(np.float32)
        s1, s2 = venv.step(a), sync.step(a)
        same(s1, s2, f"step {t}")
        dones += int(np.sum(s1[2] | s1[3]))
        if after_step is not None:
            after_step(t, venv, sync)
    venv.close()
    sync.close()
    return dones


@pytest.mark.parametrize("env_id", ["Larynx/PitchTarget-v0", "Larynx/Posture-v0", "Larynx/Hyperfunction-v0",
                                    "Larynx/PitchContour-v0"])
def test_equals_separate_envs_with_autoreset(env_id):
    """Observations, rewards, flags and infos equal SyncVectorEnv's bit for bit, across autoresets."""
    dones = run_both(env_id, 3, 110, episode_length=0.3)
    assert dones >= 3 * 3          # every env ended (and was reset) at least three times


@pytest.mark.parametrize("env_id", ["Larynx/LoudnessTarget-v0", "Larynx/PitchLoudness-v0",
                                    "Larynx/VoicingGesture-v0"])
def test_equals_separate_envs_other_tasks(env_id):
    """The batched finish (task terms on per-env dicts, arrays for obs/infos) for every task."""
    dones = run_both(env_id, 3, 45, episode_length=0.2)
    assert dones >= 3 * 2


def test_nonfinite_output_terminates_like_separate_env():
    """Outputs that are not finite while the fold state stays bounded (here the lip
    radiation memory) end that env with the single env's error, in both kernels' paths."""
    env_id = "Larynx/PitchTarget-v0"
    venv = LarynxVectorEnv(env_id, 3)
    sync = gym.vector.SyncVectorEnv([lambda: gym.make(env_id) for _ in range(3)])
    same(venv.reset(seed=4), sync.reset(seed=4))
    venv.envs[2].sim.state[L.PO] = np.inf
    sync.envs[2].unwrapped.sim.state[L.PO] = np.inf
    a = np.full((3, 5), 0.4, np.float32)
    s1, s2 = venv.step(a), sync.step(a)
    same(s1, s2)
    assert s1[2].tolist() == [False, False, True]
    assert "non-finite" in s1[4]["simulation_error"][2]
    for _ in range(3):                                  # autoreset, then on as before
        same(venv.step(a), sync.step(a))


def test_block_kernel_equals_per_env_kernel():
    """advance_blocks and advance_block (tract waves across envs) equal advance (one env)
    bit for bit: any block size, held and per-sample activations, noise on/off, inactive
    and diverging envs, the arytenoid-collision regime, shared and per-env tract
    coefficients."""
    from larynx_env.vector.kernel import advance_batch, advance_block, advance_blocks
    venv = LarynxVectorEnv("Larynx/PitchTarget-v0", 7)
    venv.reset(seed=2)
    rng = np.random.default_rng(1)
    for _ in range(15):
        a = rng.uniform(0, 1, (7, 5)).astype(np.float32)
        a[0] = (1.0, 1.0, 0.0, 0.3, 0.3)                  # strong adduction: env 0 collides (x02 <= 0)
        venv.step(a)
    B, n = 7, venv._n
    s0 = venv._states.copy()
    assert s0[0, L.X02] <= 0.0
    s0[1, L.N_SAMPLE] += 2                                # another posture phase than the others
    s0[5, L.XU] = np.nan                                  # diverges at its first sample
    s0[6, L.PO] = np.inf                                  # bounded x_u, U; non-finite radiation state
    pl = np.full((B, n), 1200.0)
    w = rng.standard_normal((B, n))
    use = np.array([1, 0, 1, 1, 0, 1, 1], dtype=np.bool_)
    active = np.array([1, 1, 1, 0, 1, 1, 1], dtype=np.bool_)
    held = rng.uniform(0, 1, (B, 1, 5))
    held[0, 0, :3] = (1.0, 1.0, 0.0)
    ramp = held + np.linspace(0, 0.2, n)[None, :, None]
    sub2 = venv._sub.copy()
    sub2[4, L.TR_ATT:L.TR_ATT + 5] *= 0.999                # one env's tract differs: per-env coefficients
    sup3 = venv._sup.copy()                                # and one has fewer supraglottal sections
    sup3[2] = Simulator(vowel="i", tract_set="female1998").sup
    assert sup3[2, L.TR_N] != sup3[1, L.TR_N]
    for act, sub, sup in ((held, venv._sub, venv._sup), (ramp, venv._sub, venv._sup), (held, sub2, venv._sup),
                          (ramp, venv._sub, sup3)):
        results = []
        for blocks in (None, 1, 3, 64, "all"):
            st, out, status = s0.copy(), np.zeros((B, L.N_OUT, n)), np.full(B, -1, dtype=np.int64)
            args = (st, venv._tissue, venv._vf, sub, sup, act, pl, w, use, out.transpose(0, 2, 1),
                    status, active)
            if blocks is None:
                advance_batch(*args)
            elif blocks == "all":                         # the block kernel on every active env
                advance_block(*args[:-1], np.flatnonzero(active))
            else:
                advance_blocks(*args, blocks)
            results.append((st, out, status))
        ref = results[0]
        assert ref[2][5] == 0 and ref[2][6] == 0 and ref[2][3] == -1
        assert np.array_equal(ref[0][3], s0[3])           # inactive env untouched
        for st, out, status in results[1:]:
            assert np.array_equal(st, ref[0], equal_nan=True)
            assert np.array_equal(out, ref[1], equal_nan=True)
            assert np.array_equal(status, ref[2])
        assert results[0][0][0, L.X02] <= 0.0              # still colliding


def test_equals_separate_envs_same_step_mode():
    dones = run_both("Larynx/PitchLoudness-v0", 3, 70, mode=AutoresetMode.SAME_STEP, episode_length=0.3)
    assert dones >= 6


def test_equals_with_ramp_delta_and_noise_off():
    run_both("Larynx/PitchTarget-v0", 2, 40, interpolation="ramp", action_mode="delta", noise=False)


def test_next_step_autoreset_semantics():
    venv = LarynxVectorEnv("Larynx/PitchTarget-v0", 2, episode_length=0.05)     # 5 steps
    obs, _ = venv.reset(seed=0)
    a = np.full((2, 5), 0.4, np.float32)
    for _ in range(4):
        _, _, term, trunc, _ = venv.step(a)
        assert not (term | trunc).any()
    _, _, term, trunc, _ = venv.step(a)
    assert trunc.all() and not term.any()
    obs2, rew, term, trunc, info = venv.step(a)          # the autoreset step
    assert (rew == 0).all() and not (term | trunc).any()
    assert np.all(info["time"] == 0.0)                    # first observation of a new episode
    venv.close()


def test_seeding_per_env_and_reproducible():
    v1 = LarynxVectorEnv("Larynx/PitchTarget-v0", 3)
    v2 = LarynxVectorEnv("Larynx/PitchTarget-v0", 3)
    o1, i1 = v1.reset(seed=7)
    o2, i2 = v2.reset(seed=[7, 8, 9])
    same((o1, i1), (o2, i2))
    targets = i1["target_f0"]
    assert len(set(np.round(targets, 6))) == 3           # per-env targets differ
    a = np.full((3, 5), 0.3, np.float32)
    for _ in range(5):
        same(v1.step(a), v2.step(a))
    o3, _ = v1.reset(seed=8)
    assert not np.array_equal(o3, o1)
    with pytest.raises(ValueError, match="seed"):
        v1.reset(seed=[1, 2])


def test_bad_input():
    with pytest.raises(ValueError, match="num_envs"):
        LarynxVectorEnv("Larynx/PitchTarget-v0", 0)
    with pytest.raises(ValueError, match="env_id"):
        LarynxVectorEnv("Larynx/Nope-v0", 2)
    with pytest.raises(ValueError, match="control_period|unknown key"):
        LarynxVectorEnv("Larynx/PitchTarget-v0", 2, no_such_option=1)
    venv = LarynxVectorEnv("Larynx/PitchTarget-v0", 2)
    venv.reset(seed=0)
    with pytest.raises(ValueError, match=r"actions: expected shape \(2, 5\)"):
        venv.step(np.zeros((3, 5)))
    with pytest.raises(ValueError, match="action"):
        venv.step(np.full((2, 5), np.nan))


def test_simulation_error_terminates_one_env_only():
    venv = LarynxVectorEnv("Larynx/PitchTarget-v0", 3)
    venv.reset(seed=0)
    venv.envs[1].sim.state[L.XU] = np.nan                 # corrupt one simulator's fold state
    obs, rew, term, trunc, info = venv.step(np.full((3, 5), 0.4, np.float32))
    assert term.tolist() == [False, True, False]
    assert info["_simulation_error"].tolist() == [False, True, False]
    assert np.all(np.isfinite(obs))
    obs, rew, term, trunc, info = venv.step(np.full((3, 5), 0.4, np.float32))   # env 1 autoresets
    assert not term.any() and np.all(np.isfinite(obs))
    venv.close()


def test_lane_order_by_phase_then_collision():
    """Lane groups are filled by posture phase and, in a phase, colliding envs (x02 <= 0)
    after the others, each class in its given order: colliding envs share groups."""
    from larynx_env.vector.kernel import _lane_order
    st = np.zeros((6, L.N_SAMPLE + 1))
    st[:, L.N_SAMPLE] = (5, 6, 5, 5, 10, 6)                # phases 0 1 0 0 0 1
    st[:, L.X02] = (1e-4, 1e-4, -1e-4, 1e-4, 0.0, -1e-4)   # envs 2, 4, 5 collide
    assert _lane_order(st, np.arange(6)).tolist() == [0, 3, 2, 4, 1, 5]
    assert _lane_order(st, np.array([5, 4, 1, 0])).tolist() == [0, 4, 1, 5]


@pytest.mark.parametrize("n_envs, alone", [(5, 1), (6, 2), (7, 0)])
def test_short_last_lane_group_runs_env_by_env(monkeypatch, n_envs, alone):
    """On one thread a block's last lane group of at most ALONE_MAX envs (5 envs: 4 + 1,
    6: 4 + 2) steps those envs through the single-env kernel (kernel.lane_plan), a group
    of 3 (7 envs) stays a lane group; the observations, rewards, flags and infos equal
    separate envs' bit for bit, with a colliding env, episodes of different lengths and a
    masked reset (steps with fewer envs active, other groupings)."""
    from larynx_env.vector import kernel as K
    env_id = "Larynx/PitchTarget-v0"
    calls = []
    monkeypatch.setattr(K, "advance", lambda *a: calls.append(1) or ADVANCE(*a))
    venv = LarynxVectorEnv(env_id, n_envs, threads=1)
    assert venv._kernel_job is None                        # the batched kernels (no background compile)
    sync = gym.vector.SyncVectorEnv([lambda: gym.make(env_id) for _ in range(n_envs)])
    same(venv.reset(seed=8), sync.reset(seed=8))
    lengths = [12 + 3 * i for i in range(n_envs)]          # envs end (and reset) at different steps
    venv.set_attr("max_steps", lengths)
    sync.set_attr("_max_episode_steps", lengths)
    rng = np.random.default_rng(4)
    for t in range(30):
        a = rng.uniform(0, 1, venv.action_space.shape).astype(np.float32)
        a[1] = (1.0, 1.0, 0.0, 0.3, 0.3)                  # strong adduction: env 1 collides
        if t == 3:
            blocks, lone = K.lane_plan(venv._states, np.arange(n_envs), K.block_size(n_envs, 1))
            order = K._lane_order(venv._states, np.arange(n_envs)).tolist()
            assert lone == order[n_envs - alone:] and np.concatenate(blocks).tolist() == order[:n_envs - alone]
            assert venv._states[1, L.X02] <= 0.0
            before = len(calls)
        same(venv.step(a), sync.step(a), f"step {t}")
        if t == 3:
            assert len(calls) - before == alone
        if t == 20:
            mask = np.zeros(n_envs, dtype=bool)
            mask[::2] = True
            same(venv.reset(seed=30, options={"reset_mask": mask}),
                 sync.reset(seed=30, options={"reset_mask": mask}), "masked reset")
    assert calls                    # also with 7 envs: steps with envs being reset leave short groups


@pytest.mark.parametrize("env_id", ["Larynx/ParalysisCompensation-v0", "Larynx/Posture-v0"])
def test_five_bilateral_or_posture_envs_keep_their_kernels(monkeypatch, env_id):
    """Bilateral and posture-only envs step in their own batched kernels, never in lane
    groups nor env by env (no lone fifth env); 5 envs equal separate envs bit for bit."""
    from larynx_env.vector import kernel as K
    calls = []
    monkeypatch.setattr(K, "advance", lambda *a: calls.append(1) or ADVANCE(*a))
    run_both(env_id, 5, 8)
    assert not calls


@pytest.mark.parametrize("n_envs", [16, 5])
def test_threads_do_not_change_results(n_envs):
    """1 and 2 threads give the same results (5 envs: on one thread the fifth env runs
    alone, kernel.lane_plan; on two, every env in a lane group)."""
    from larynx_env.vector import set_threads
    out = []
    for th in (1, 2):
        set_threads(th)
        venv = LarynxVectorEnv("Larynx/PitchTarget-v0", n_envs, threads=th)
        venv.reset(seed=1)
        a = np.random.default_rng(0).uniform(0, 1, (n_envs, 5)).astype(np.float32)
        out.append([venv.step(a)[:2] for _ in range(3)])
        venv.close()
    for (o1, r1), (o2, r2) in zip(*out):
        assert np.array_equal(o1, o2) and np.array_equal(r1, r2)


@pytest.mark.train
def test_sb3_adapter_matches_dummy_vec_env_and_trains(tmp_path):
    pytest.importorskip("stable_baselines3")
    from gymnasium.wrappers import RescaleAction
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import DummyVecEnv
    from larynx_env.vector.sb3 import LarynxVecEnv

    def make():
        return RescaleAction(gym.make("Larynx/PitchTarget-v0", max_episode_steps=10),
                             np.full(5, -1, np.float32), np.full(5, 1, np.float32))
    native = LarynxVecEnv("Larynx/PitchTarget-v0", 2, seed=5, episode_length=0.1)
    dummy = DummyVecEnv([make, make])
    dummy.seed(5)
    same(native.reset(), dummy.reset())
    rng = np.random.default_rng(0)
    for t in range(25):
        a = rng.uniform(-1, 1, (2, 5)).astype(np.float32)
        native.step_async(a)
        dummy.step_async(a)
        o1, r1, d1, i1 = native.step_wait()
        o2, r2, d2, i2 = dummy.step_wait()
        same(o1, o2, f"obs {t}")
        assert np.array_equal(r1, r2.astype(np.float32)) and np.array_equal(d1, d2)
        for x, y in zip(i1, i2):
            assert x["TimeLimit.truncated"] == y["TimeLimit.truncated"]
            assert ("terminal_observation" in x) == ("terminal_observation" in y)
            if "terminal_observation" in x:
                same(x["terminal_observation"], y["terminal_observation"])
            assert x["f0"] == y["f0"]
    model = PPO("MlpPolicy", native, n_steps=64, batch_size=64, n_epochs=1, seed=0, device="cpu")
    model.learn(256)
    model.save(tmp_path / "m.zip")
    assert (tmp_path / "m.zip").exists()
    native.close()


def test_lane_glottis_equals_single_env_functions():
    """The lane group's glottis (vector registers across envs) gives, lane by lane, the
    single-env kernel's TBCM step, flow and noise bit for bit, for envs in different
    states (one colliding) and pressures that open and close the glottis."""
    from larynx_env.physics.flow import aspiration_noise, glottal_flow_pre, inverse_reduced_area, viscous_term
    from larynx_env.physics.tbcm import N_TBCM_COEFS, cover_geometry, tbcm_advance, tbcm_coefficients
    from larynx_env.vector.kernel import LANES, glottis_step, lane_array, load_lane
    venv = LarynxVectorEnv("Larynx/PitchTarget-v0", 3)
    venv.reset(seed=4)
    rng = np.random.default_rng(3)
    for _ in range(8):
        a = rng.uniform(0, 1, (3, 5)).astype(np.float32)
        a[2] = (1.0, 1.0, 0.0, 0.3, 0.3)
        venv.step(a)
    m = 3
    states = venv._states.copy()
    h = lane_array()
    coef, gm, geo = np.empty((m, N_TBCM_COEFS)), np.empty(m), np.empty((m, 6))
    use = (True, False, True)
    for e in range(m):
        load_lane(h, e, states[e], venv._sub[e], venv._sup[e], use[e], coef, gm, geo)
    ref = states.copy()
    c = np.empty((m, N_TBCM_COEFS))
    g = []
    for e in range(m):
        tbcm_coefficients(ref[e], venv._sup[e, L.TR_A1], c[e])
        g.append(cover_geometry(ref[e], c[e]))
    n_open = 0
    for s in range(200):
        ps = rng.uniform(-500, 2500, m)
        pe = rng.uniform(-300, 300, m)
        psp, pem, w = 0.5 * ps, 0.5 * pe, rng.standard_normal(m)
        glottis_step(h, m, m, ps, pe, psp, pem, w)
        for e in range(m):
            st = ref[e]
            p_col, g[e] = tbcm_advance(st, ps[e], pe[e], c[e], g[e])
            am = max(0.0, min(g[e][4], g[e][5]))
            n_open += am > 0.0
            ae, a_s = venv._sup[e, L.TR_A1], venv._sub[e, L.TR_A1]
            ug = glottal_flow_pre(am + st[L.A_PGO], psp[e], pem[e], 1.0 / ae, inverse_reduced_area(ae, a_s),
                                  viscous_term(st[L.TG]))
            u = ug + aspiration_noise(st, ug, w[e]) if use[e] else ug
            lane = h.reshape(-1, LANES)[:, e]
            assert lane[:6].tolist() == [st[L.XU], st[L.VU], st[L.XL], st[L.VL], st[L.XB], st[L.VB]]
            assert lane[L.GL_U] == u and lane[L.GL_PCOL] == p_col
            assert [lane[L.GL_NZ1], lane[L.GL_NZ2], lane[L.GL_NZW]] == [st[L.NZ_U1], st[L.NZ_U2], st[L.NZ_W1]]
    assert 0 < n_open < 200 * m                            # both open and closed samples


def test_lane_posture_steps_equal_per_env_kernel():
    """Lane groups whose envs share their posture phase step the posture across the group
    (Kelvin tissues, joints, rules and caches in vector registers): bit for bit the
    single-env kernel, with held and per-sample activations and with two phases in a block
    (the block is ordered by phase)."""
    from larynx_env.vector.kernel import advance_batch, advance_blocks
    B = 8
    venv = LarynxVectorEnv("Larynx/PitchTarget-v0", B)
    venv.reset(seed=6)
    rng = np.random.default_rng(5)
    for _ in range(12):
        venv.step(rng.uniform(0.2, 0.8, (B, 5)).astype(np.float32))
    s0 = venv._states.copy()
    assert (s0[:, L.X02] > 0.0).all()                     # no collision: every group can step together
    n = venv._n
    pl = np.full((B, n), 900.0)
    w = rng.standard_normal((B, n))
    use = np.ones(B, dtype=np.bool_)
    active = np.ones(B, dtype=np.bool_)
    held = rng.uniform(0, 1, (B, 1, 5))
    ramp = held + np.linspace(0, 0.3, n)[None, :, None]
    shifted = s0.copy()
    shifted[1::2, L.N_SAMPLE] += 3                        # half the envs at another phase
    for start in (s0, shifted):
        for act in (held, ramp):
            results = []
            for blocks in (None, 8, 4):
                st, out, status = start.copy(), np.zeros((B, L.N_OUT, n)), np.full(B, -1, dtype=np.int64)
                args = (st, venv._tissue, venv._vf, venv._sub, venv._sup, act, pl, w, use, out.transpose(0, 2, 1),
                        status, active)
                advance_batch(*args) if blocks is None else advance_blocks(*args, blocks)
                results.append((st, out, status))
            for st, out, status in results[1:]:
                assert np.array_equal(st, results[0][0])
                assert np.array_equal(out, results[0][1])
                assert (status == -1).all() and (results[0][2] == -1).all()


def test_noise_generators_assigned_mid_episode():
    # the batched noise draws follow each env's current generator: one replaced mid-episode
    # by another PCG64, one by an MT19937 (drawn by NumPy, not the compiled loop), as the
    # same assignment on separate envs
    def assign(t, venv, sync):
        if t == 1:
            for sims in ([e.sim for e in venv.envs], [e.unwrapped.sim for e in sync.envs]):
                sims[0].rng = np.random.default_rng(77)
                sims[2].rng = np.random.Generator(np.random.MT19937(78))
        if t == 5:
            assert type(venv.envs[2].sim.rng.bit_generator) is np.random.MT19937
    run_both("Larynx/PitchTarget-v0", 3, 6, seed=4, action_seed=1, after_step=assign)


def test_noise_rows_by_numpy_when_compiled_draws_are_off(monkeypatch):
    # were the compiled draws to fail their self-check, every env's rows are NumPy's own
    # draws: the same steps as separate envs
    from larynx_env.physics import normal
    monkeypatch.setattr(normal, "_checked", False)

    def numpy_rows(t, venv, sync):
        assert not venv._noise_addresses.any()
    run_both("Larynx/PitchTarget-v0", 3, 3, seed=5, action_seed=3, after_step=numpy_rows)


def test_env_features_dict_as_separate_envs():
    # each sub-env's features (LarynxEnv._feats, read by render and the per-env reward
    # terms) are left as a row of the batch and built when read: the same names and values
    def features_equal(t, venv, sync):
        for i in range(venv.num_envs):
            f1, f2 = venv.envs[i]._feats, sync.envs[i].unwrapped._feats
            assert list(f1) == list(f2) and len(f1) > 3
            assert all(np.float64(f1[k]) == np.float64(f2[k]) for k in f1), (t, i)
            assert venv.envs[i]._feats is f1             # built once per step
    run_both("Larynx/PitchLoudness-v0", 3, 3, seed=6, action_seed=2, after_step=features_equal)
