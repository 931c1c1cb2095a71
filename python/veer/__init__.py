"""veer for Python: the paper's collision-risk (CR) scenario environments on veer's Rust core.

Importing ``veer`` registers the Gymnasium environments (``veer/PointMass-v0``,
``veer/Robot-v0``, ``veer/KVLCC2-v0`` and their random-box baselines ``veer/PointMass-Box-v0``
etc.), each with a native vector env as its ``vector_entry_point``. The dynamics, observation,
reward, episode rules, CR and evaluation are veer-core's and veer-sim's, the same code that
veer-train trains with and that the firmware runs (python/README.md).
"""

from veer._veer import (
    MODELS,
    Actor,
    Env,
    Summary,
    VecEnv,
    VeerError,
    __version__,
    build_pool,
    evaluate_actor,
    evaluate_policy,
    load_scenarios,
    observation_len,
    pool_info,
)
from veer.pools import cache_dir, default_pool
from veer.envs import VeerEnv, register_envs
from veer.vector import VeerVectorEnv


def evaluate(policy=None, *, model=None, scenarios=None, profile="authors", **noise):
    """Scores ``policy`` on a scenario set (by default the model's shipped validation set).

    ``policy`` is a ``veer.Actor``, a path to a ``.veer`` / ``.q8`` actor file, ``None`` (the
    shipped int8 actor of ``model``) or any callable mapping a float32 batch of observations
    (k, len) to actions (k, 2). Actor files may take ``noise=`` (``multiplicative``,
    ``additive``, ``dropout``), ``level=`` and ``seed=``. Returns a ``veer.Summary``;
    ``print(summary)`` prints the table ``veer-sim run`` prints.
    """
    if policy is None or isinstance(policy, (Actor, str)) or hasattr(policy, "__fspath__"):
        return evaluate_actor(policy, model=model, scenarios=scenarios, profile=profile, **noise)
    if noise:
        raise VeerError("sensor noise is evaluated for actor files only (veer-sim's closed loop)")
    return evaluate_policy(
        policy, model=model or "point-mass", scenarios=scenarios, profile=profile
    )


register_envs()

__all__ = [
    "MODELS",
    "Actor",
    "Env",
    "Summary",
    "VecEnv",
    "VeerEnv",
    "VeerError",
    "VeerVectorEnv",
    "build_pool",
    "cache_dir",
    "default_pool",
    "evaluate",
    "evaluate_actor",
    "evaluate_policy",
    "load_scenarios",
    "observation_len",
    "pool_info",
    "register_envs",
    "__version__",
]
