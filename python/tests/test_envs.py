"""The Gymnasium environments: registration, Gymnasium's own checker, seeds, errors."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import veer
from conftest import REPO

IDS = {
    "veer/PointMass-v0": ("point-mass", "scenarios"),
    "veer/Robot-v0": ("robot", "scenarios"),
    "veer/KVLCC2-v0": ("kvlcc2", "scenarios"),
    "veer/PointMass-Box-v0": ("point-mass", "box"),
    "veer/Robot-Box-v0": ("robot", "box"),
    "veer/KVLCC2-Box-v0": ("kvlcc2", "box"),
}


def make(env_id, pools, **kwargs):
    model, source = IDS[env_id]
    if source == "scenarios":
        kwargs.setdefault("pool", pools[model])
    return gym.make(env_id, **kwargs)


def test_every_id_is_registered_with_its_vector_entry_point():
    for env_id in IDS:
        spec = gym.spec(env_id)
        assert spec.entry_point == "veer.envs:VeerEnv"
        assert spec.vector_entry_point == "veer.vector:VeerVectorEnv"
    veer.register_envs()  # idempotent: no second registration


@pytest.mark.parametrize("env_id", list(IDS))
def test_gymnasium_env_checker_passes(env_id, pools):
    env = make(env_id, pools)
    model = IDS[env_id][0]
    n = veer.observation_len(model)
    assert n == (21 if model == "kvlcc2" else 20)
    assert env.observation_space == gym.spaces.Box(-10, 10, (n,), np.float32)
    assert env.action_space == gym.spaces.Box(-1, 1, (2,), np.float32)
    check_env(env.unwrapped, skip_render_check=True)


def test_make_without_arguments_builds_the_default_pool(cache):
    env = gym.make("veer/PointMass-v0")
    obs, info = env.reset(seed=0)
    assert obs.shape == (20,)
    pool = veer.default_pool("point-mass", progress=False)
    assert pool.parent.parent == cache
    header = veer.pool_info(pool)
    assert header["model"] == "point-mass"
    assert header["records"] == veer.pools.DEFAULT_SIZE["point-mass"]


def play(env, seed=None, episode=None, steps=400, rng_seed=0):
    """Observations, rewards and flags of a fixed random action sequence."""
    rng = np.random.default_rng(rng_seed)
    options = None if episode is None else {"episode": episode}
    obs, info = env.reset(seed=seed, options=options)
    trace = [obs.copy()]
    for _ in range(steps):
        obs, r, term, trunc, info = env.step(rng.uniform(-1, 1, 2).astype(np.float32))
        trace.append((obs.copy(), r, term, trunc, info["min_distance"]))
        if term or trunc:
            break
    return trace, info


def same(a, b):
    assert len(a) == len(b)
    for x, y in zip(a, b):
        if isinstance(x, np.ndarray):
            np.testing.assert_array_equal(x, y)
        else:
            np.testing.assert_array_equal(x[0], y[0])
            assert x[1:] == y[1:]


def test_a_seed_fixes_every_episode(pools):
    env = make("veer/Robot-v0", pools).unwrapped
    first, info0 = play(env, seed=5)
    second, _ = play(env)  # episode 1 of seed 5
    assert env._env.episode == 1
    same(play(env, seed=5)[0], first)
    same(play(env, seed=5, episode=1)[0], second)
    assert info0["cr"] * 121 == pytest.approx(round(info0["cr"] * 121), abs=1e-4)
    assert info0["n_obst"] in (1, 2, 3)
    # `episode` belongs to Gymnasium's and SB3's episode statistics (a dict they add at the end).
    assert info0["episode_index"] == 0 and "episode" not in info0
    other, _ = play(env, seed=6)
    assert not all(np.array_equal(a if isinstance(a, np.ndarray) else a[0],
                                  b if isinstance(b, np.ndarray) else b[0])
                   for a, b in zip(first, other))


def test_episodes_end_by_veer_core_rules(pools):
    env = make("veer/PointMass-v0", pools).unwrapped
    outcomes = set()
    for e in range(40):
        trace, info = play(env, seed=3, episode=e, steps=10_000)
        _, _, term, trunc, _ = trace[-1]
        assert term != trunc
        assert info["outcome"] in ("passed", "collision", "time cap")
        assert term == (info["outcome"] != "time cap")
        assert info["collision"] == (info["outcome"] == "collision")
        outcomes.add(info["outcome"])
    assert {"passed", "collision"} <= outcomes


def test_the_box_truncates_and_never_terminates(pools):
    env = make("veer/PointMass-Box-v0", pools).unwrapped
    trace, info = play(env, seed=2, steps=100_000)
    assert trace[-1][3] and not any(t[2] for t in trace[1:])
    assert info["cr"] is None


def test_bad_input_is_a_clear_error(pools, tmp_path):
    env = make("veer/PointMass-v0", pools).unwrapped
    with pytest.raises(veer.VeerError, match="reset"):
        env.step(np.zeros(2, np.float32))
    env.reset(seed=1)
    with pytest.raises(veer.VeerError, match="finite"):
        env.step(np.array([np.nan, 0.0], np.float32))
    for bad in (np.inf, -np.inf):
        with pytest.raises(veer.VeerError, match="finite"):
            env.step(np.array([0.0, bad], np.float32))
    with pytest.raises(veer.VeerError, match="2 numbers"):
        env.step(np.zeros(3, np.float32))
    with pytest.raises(veer.VeerError, match="unknown model"):
        veer.Env("boat", pool=pools["robot"])
    with pytest.raises(veer.VeerError, match="robot"):
        veer.Env("point-mass", pool=pools["robot"])
    with pytest.raises(veer.VeerError, match="CR distribution"):
        veer.Env("robot", pool=pools["robot"], cr_dist="mu7")
    truncated = tmp_path / "short.pool"
    truncated.write_bytes(pools["robot"].read_bytes()[:100])
    with pytest.raises(veer.VeerError):
        veer.Env("robot", pool=truncated)
    with pytest.raises(veer.VeerError, match="nowhere.pool"):
        veer.Env("robot", pool=tmp_path / "nowhere.pool")
    with pytest.raises(ValueError):
        gym.make("veer/Robot-v0", pool=pools["robot"], render_mode="human")
    # Actor files: missing, damaged (the path named), ONNX (the conversion command named).
    with pytest.raises(veer.VeerError, match="missing.veer"):
        veer.Actor(tmp_path / "missing.veer")
    broken = tmp_path / "broken.q8"
    broken.write_bytes((REPO / "data" / "robot.actor.q8").read_bytes()[:500])
    with pytest.raises(veer.VeerError, match="broken.q8"):
        veer.Actor(broken)
    with pytest.raises(veer.VeerError, match="veer-train convert"):
        veer.Actor(tmp_path / "model.onnx")
    with pytest.raises(veer.VeerError, match="actor"):
        veer.evaluate(str(broken))


def test_load_scenarios_is_the_set_the_envs_play():
    s = veer.load_scenarios("robot")
    assert s["model"] == "robot" and len(s["u0"]) == 2000
    assert np.bincount(s["n_obst"])[1:].tolist() == [667, 667, 666]
    np.testing.assert_array_equal(s["cr"], (s["hits"] / 121).astype(np.float32))
    assert s["obstacles"].shape == (2000, 3, 4)
    assert np.all(s["obstacles"][s["n_obst"] == 1][:, 1:] == 0)
    env = veer.VeerEnv("robot", source="set")
    for i in (0, 7, 1999):
        _, info = env.reset(options={"episode": i})
        assert info["n_obst"] == s["n_obst"][i] and info["cr"] == s["cr"][i]
        assert env.state()[3] == s["u0"][i]
