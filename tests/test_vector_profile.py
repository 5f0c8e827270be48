"""larynx_env.vector.profile: the step-parts timing runs, adds up, and leaves the env alone."""
import larynx_env.vector.env as V
from larynx_env.envs import features as F
from larynx_env.vector.profile import PARTS, format_parts, step_parts


def test_step_parts_add_up_and_restore():
    originals = [(owner, name, getattr(owner, name)) for _, owner, name, _ in PARTS]
    r = step_parts("Larynx/PitchTarget-v0", num_envs=3, threads=1, steps=60, rounds=2, warmup=10)
    # the timers are removed afterwards
    assert all(getattr(owner, name) is f for owner, name, f in originals)
    assert V.advance_blocks.__module__ == "larynx_env.vector.kernel"
    assert F.slide_and_features.__module__ == "larynx_env.envs.features"
    p = r["parts"]
    for key in ("kernel", "features", "prepare", "noise", "finish", "step"):
        assert p[key] > 0.0, key
    assert p["noise"] <= p["prepare"]
    parts_sum = p["kernel"] + p["features"] + p["prepare"] + p["finish"]
    assert parts_sum <= p["step"] and abs(p["other"] - (p["step"] - parts_sum)) < 1e-9
    # 50-step episodes: the 60 measured steps of a round include the step after an episode end
    assert 0.0 < r["reset_steps"] < 0.5 and r["reset_cost"] > 0.0
    assert r["total"] > 0.0 and (r["num_envs"], r["threads"]) == (3, 1)
    table = format_parts([r])
    assert "kernel (advance_blocks)" in table and "**mean env-step**" in table
