"""Gymnasium environments over veer's episodes (python/README.md).

``VeerEnv`` is one environment of a model. ``source="scenarios"`` (the paper's method) plays
short CR scenarios drawn from a pool by the CR distribution ``cr_dist`` and the obstacle ratio
``obstacles``; ``source="box"`` is the random-box baseline (SPEC §7); ``source="set"`` replays
a scenario set (by default the shipped validation set) in order. The defaults are
``veer-train train``'s: ``cr_dist="mu1-s0.2"``, ``obstacles="1/2/4"``, ``profile="authors"``.
"""

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from veer._veer import Env
from veer.pools import default_pool

# Every observation feature lies in [-10, 10] (veer-core's observation::FEATURE_BOUND).
FEATURE_BOUND = 10.0

# Gymnasium id → veer model name.
MODEL_IDS = {"PointMass": "point-mass", "Robot": "robot", "KVLCC2": "kvlcc2"}


def spaces_of(observation_len):
    """The observation and action spaces of one environment."""
    obs = spaces.Box(-FEATURE_BOUND, FEATURE_BOUND, (observation_len,), np.float32)
    act = spaces.Box(-1.0, 1.0, (2,), np.float32)
    return obs, act


def source_kwargs(model, source, pool, pool_size, scenarios, cr_dist, obstacles, profile,
                  pool_records):
    """The keyword arguments of the Rust ``Env`` / ``VecEnv``, with the default pool filled in."""
    if source == "scenarios" and pool is None:
        pool = default_pool(model, size=pool_size, profile=profile)
    return dict(pool=None if pool is None else str(pool),
                scenarios=None if scenarios is None else str(scenarios), cr_dist=cr_dist,
                obstacles=obstacles, profile=profile, pool_records=pool_records)


class VeerEnv(gym.Env):
    """One veer environment: observation ``Box(-10, 10, (len,), float32)`` (len 20, 21 for the
    ship), action ``Box(-1, 1, (2,), float32)``, the paper's reward; ``info`` holds
    ``collision``, ``min_distance`` (m), ``cr`` (None for the box), ``n_obst``, ``outcome`` and
    ``episode_index``.

    ``reset(seed=s)`` starts episode 0 of seed s, and each later ``reset()`` the next episode:
    episode e of seed s is always the same scenario. ``reset(options={"episode": e})`` plays
    episode e directly.
    """

    metadata = {"render_modes": []}

    def __init__(self, model="point-mass", source="scenarios", *, pool=None, pool_size=None,
                 scenarios=None, cr_dist="mu1-s0.2", obstacles="1/2/4", profile="authors",
                 pool_records=None, render_mode=None):
        if render_mode is not None:
            raise ValueError("veer environments do not render (veer-sim run --plot draws "
                             "trajectories)")
        self.model = model
        self.source = source
        kwargs = source_kwargs(model, source, pool, pool_size, scenarios, cr_dist, obstacles,
                               profile, pool_records)
        self._env = Env(model, source, **kwargs)
        self.observation_space, self.action_space = spaces_of(self._env.observation_len)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        if seed is None and self._env.episode is None:
            # Never seeded: a seed from Gymnasium's own generator (entropy unless seeded).
            seed = int(self.np_random.integers(0, 2**63))
        episode = (options or {}).get("episode")
        return self._env.reset(seed=seed, episode=episode)

    def step(self, action):
        return self._env.step(np.asarray(action, dtype=np.float32))

    def state(self):
        """The agent's true state (x, y, psi, u, v, r), the final one once the episode ended,
        ``None`` before the first reset."""
        return self._env.state()


def register_envs():
    """Registers every veer id with Gymnasium (done on ``import veer``; idempotent)."""
    for name, model in MODEL_IDS.items():
        for suffix, source in (("", "scenarios"), ("-Box", "box")):
            env_id = f"veer/{name}{suffix}-v0"
            if env_id in gym.registry:
                continue
            gym.register(
                id=env_id,
                entry_point="veer.envs:VeerEnv",
                vector_entry_point="veer.vector:VeerVectorEnv",
                kwargs={"model": model, "source": source},
            )
