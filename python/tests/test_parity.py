"""Python against veer's Rust side: traces written by veer-sim, the main job's output, pools
written by veer-train, and the vector env against N single environments."""

import csv
import subprocess

import gymnasium as gym
import numpy as np
import pytest

import veer
from conftest import REPO

STATE = ["x", "y", "psi", "u", "v", "r"]


def rust_trace(veer_sim, tmp_path, model, limit):
    """`veer-sim run --trace` of the shipped int8 actor on the first scenarios of the shipped
    validation set: per scenario, its rows (state and action per control step)."""
    path = tmp_path / f"{model}.csv"
    subprocess.run([str(veer_sim), "run", "--model", model, "--limit", str(limit), "--trace",
                    str(path)], check=True, capture_output=True)
    rows = {}
    with open(path) as f:
        for row in csv.DictReader(f):
            rows.setdefault(int(row["scenario"]), []).append(row)
    return rows


@pytest.mark.parametrize("model,limit", [("point-mass", 12), ("robot", 6), ("kvlcc2", 3)])
def test_an_episode_stepped_from_python_is_veer_sims(veer_sim, tmp_path, model, limit):
    """The Python env replays validation scenario i under the actor that veer-sim ran: at every
    step the true state, the observation and the action are the trace's, to the last bit (f32
    printed by Rust's shortest round-trip form reads back exactly)."""
    trace = rust_trace(veer_sim, tmp_path, model, limit)
    actor = veer.Actor.shipped(model, "int8")
    env = veer.VeerEnv(model, source="set")
    for i in range(limit):
        rows = trace[i]
        obs, info = env.reset(options={"episode": i})
        for k, row in enumerate(rows):
            want = np.array([float(row[c]) for c in STATE], dtype=np.float32)
            np.testing.assert_array_equal(np.array(env.state(), np.float32), want,
                                          err_msg=f"scenario {i}, step {k}")
            if row["a_u"] == "":
                assert k == len(rows) - 1 and (term or trunc)
                break
            seen = np.array([float(row[f"in{j + 1}"]) for j in range(len(obs))], np.float32)
            np.testing.assert_array_equal(obs, seen, err_msg=f"scenario {i}, step {k}")
            action = actor.act(obs)
            applied = np.array([float(row["a_u"]), float(row["a_r"])], dtype=np.float32)
            np.testing.assert_array_equal(action, applied, err_msg=f"scenario {i}, step {k}")
            obs, _, term, trunc, info = env.step(action)
            assert (term or trunc) == (k == len(rows) - 2)


def test_the_shipped_int8_actor_scores_what_the_main_job_prints(main_job_output):
    summary = veer.evaluate()
    # The main job's first line names the embedded files; the rest is the table and the ratio.
    assert str(summary) == main_job_output.split("\n", 1)[1].rstrip("\n")
    assert f"{summary.success:.4f}" in main_job_output
    assert summary.count == 2000 and sum(g["count"] for g in summary.per_obstacles.values()) == 2000


def test_a_python_policy_scores_as_its_actor_file():
    """evaluate_policy's lock-step loop (one Python call per control step) against veer-sim's
    closed loop (run_set) for the same actor."""
    for model in ("point-mass", "robot"):
        actor = veer.Actor.shipped(model, "f32")
        calls = []

        def policy(obs):
            calls.append(obs.shape[0])
            return actor.act(obs)

        a = veer.evaluate(policy, model=model)
        b = veer.evaluate(actor, model=model)
        assert a.table() == b.table()
        assert a.outcomes == b.outcomes and a.min_distances == b.min_distances
        assert calls[0] == a.count and calls == sorted(calls, reverse=True)


def test_noise_goes_through_veer_sims_sensor(veer_sim):
    a = veer.evaluate(None, model="robot", noise="multiplicative", level=0.15, seed=4)
    out = subprocess.run([str(veer_sim), "run", "--model", "robot", "--noise",
                          "multiplicative", "--sigma", "0.15", "--seed", "4"],
                         check=True, capture_output=True, text=True).stdout
    assert a.table() in out
    with pytest.raises(veer.VeerError, match="unknown noise"):
        veer.evaluate(None, noise="pink", level=0.1)


def test_build_pool_writes_veer_trains_file(veer_train, tmp_path):
    ours = tmp_path / "py.pool"
    theirs = tmp_path / "cli.pool"
    report = veer.build_pool(ours, model="robot", size=700, seed=9, threads=2, progress=False)
    assert report["total"] == 700
    subprocess.run([str(veer_train), "pool", "build", "--model", "robot", "--size", "700",
                    "--seed", "9", "--out", str(theirs)], check=True, capture_output=True)
    assert ours.read_bytes() == theirs.read_bytes()
    # A finished pool is not rebuilt.
    assert veer.build_pool(ours, model="robot", size=700, seed=9, progress=False)["written"] == 0


def next_step_reference(envs, actions_seq, seed):
    """N single environments under Gymnasium's NEXT_STEP autoreset, stepped one by one."""
    n = len(envs)
    out = []
    obs = [e.reset(seed=seed + i)[0] for i, e in enumerate(envs)]
    out.append(np.stack(obs))
    ended = [False] * n
    for actions in actions_seq:
        rows, rewards, terms, truncs = [], [], [], []
        for i, e in enumerate(envs):
            if ended[i]:
                o, _ = e.reset()
                r, te, tr = 0.0, False, False
            else:
                o, r, te, tr, _ = e.step(actions[i])
            ended[i] = te or tr
            rows.append(o)
            rewards.append(r)
            terms.append(te)
            truncs.append(tr)
        out.append((np.stack(rows), np.array(rewards), np.array(terms), np.array(truncs)))
    return out


@pytest.mark.parametrize("source", ["scenarios", "box"])
def test_the_vector_env_is_n_single_envs(pools, source):
    n, seed = 6, 40
    kwargs = {"pool": pools["point-mass"]} if source == "scenarios" else {}
    vec = gym.make_vec("veer/PointMass-v0" if source == "scenarios" else "veer/PointMass-Box-v0",
                       num_envs=n, vectorization_mode="vector_entry_point", threads=2, **kwargs)
    assert isinstance(vec, veer.VeerVectorEnv)
    assert vec.metadata["autoreset_mode"] == gym.vector.AutoresetMode.NEXT_STEP
    singles = [veer.VeerEnv("point-mass", source, **kwargs) for _ in range(n)]
    rng = np.random.default_rng(1)
    actions_seq = [rng.uniform(-1, 1, (n, 2)).astype(np.float32) for _ in range(700)]
    ref = next_step_reference(singles, actions_seq, seed)
    obs, info = vec.reset(seed=seed)
    np.testing.assert_array_equal(obs, ref[0])
    ends = 0
    for actions, (o, r, te, tr) in zip(actions_seq, ref[1:]):
        vo, vr, vte, vtr, vinfo = vec.step(actions)
        np.testing.assert_array_equal(vo, o)
        np.testing.assert_array_equal(vr, r)
        np.testing.assert_array_equal(vte, te)
        np.testing.assert_array_equal(vtr, tr)
        assert vo.dtype == np.float32 and vr.dtype == np.float64
        ends += int((vte | vtr).sum())
    assert ends >= n  # every copy ended an episode and was reset
    assert vec.observation_space.shape == (n, 20)
    vec.close()


def test_vector_env_refuses_bad_shapes(pools):
    vec = veer.VecEnv(3, "point-mass", pool=str(pools["point-mass"]))
    vec.reset(None)
    with pytest.raises(veer.VeerError, match="shape"):
        vec.step(np.zeros((2, 2), np.float32))
    with pytest.raises(veer.VeerError, match="copy 1"):
        vec.step(np.array([[0, 0], [np.nan, 0], [0, 0]], np.float32))
    with pytest.raises(veer.VeerError, match="seeds"):
        vec.reset([1, 2])
    with pytest.raises(veer.VeerError, match="at least 1"):
        veer.VecEnv(0, "point-mass", pool=str(pools["point-mass"]))
