"""The native vector env: N copies of a veer environment stepped in one Rust call.

``VeerVectorEnv.step`` passes the (N, 2) action array to Rust, which steps every copy with the
GIL released on rayon's threads and returns numpy arrays (no per-copy Python objects).
Autoreset is Gymnasium 1.x's ``NEXT_STEP``: when copy i's episode ends at step t
(``terminated[i] or truncated[i]``), the observation returned at t is that episode's last one,
and the next ``step`` resets copy i instead of stepping it (its action is ignored, its reward 0,
``info["reset"][i]`` true). Copy i with base seed s plays exactly what ``VeerEnv`` with seed
``s + i`` plays.
"""

import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from veer._veer import VecEnv
from veer.envs import source_kwargs, spaces_of


class VeerVectorEnv(VectorEnv):
    """``num_envs`` veer environments of one model and source (``VeerEnv``'s keyword
    arguments, plus ``threads``: the worker threads, by default one per core)."""

    metadata = {"render_modes": [], "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs, model="point-mass", source="scenarios", *, pool=None,
                 pool_size=None, scenarios=None, cr_dist="mu1-s0.2", obstacles="1/2/4",
                 profile="authors", pool_records=None, threads=None, render_mode=None,
                 max_episode_steps=None):
        if render_mode is not None:
            raise ValueError("veer environments do not render")
        if max_episode_steps is not None:
            raise ValueError("veer episodes end by their own rules (the 4·t_lim time cap)")
        kwargs = source_kwargs(model, source, pool, pool_size, scenarios, cr_dist, obstacles,
                               profile, pool_records)
        self._vec = VecEnv(num_envs, model, source, threads=threads, **kwargs)
        self.num_envs = num_envs
        self.model = model
        self.single_observation_space, self.single_action_space = spaces_of(
            self._vec.observation_len)
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self._seeded = False

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        if options:
            raise ValueError("VeerVectorEnv.reset takes no options")
        if seed is None:
            # Never seeded: base seed from Gymnasium's generator; later, each copy's next
            # episode.
            seeds = None if self._seeded else int(self.np_random.integers(0, 2**62))
        else:
            seeds = seed
        if isinstance(seeds, (int, np.integer)):
            seeds = [int(seeds) + i for i in range(self.num_envs)]
        elif seeds is not None:
            seeds = [int(s) for s in seeds]
        self._seeded = True
        return self._vec.reset(seeds)

    def step(self, actions):
        return self._vec.step(np.asarray(actions, dtype=np.float32))

    def state(self, i):
        """Copy i's true agent state (x, y, psi, u, v, r)."""
        return self._vec.state(i)
