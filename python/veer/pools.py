"""The default pools: built once per (model, profile, size, seed) into a cache directory.

``gymnasium.make("veer/PointMass-v0")`` with no ``pool=`` plays scenarios from
``default_pool("point-mass")``: a pool built with veer's own builder (``veer.build_pool``, the
one behind ``veer-train pool build``) the first time it is asked for, with a progress bar, and
read from the cache afterwards. The cache is ``$VEER_CACHE``, else ``$XDG_CACHE_HOME/veer``,
else ``~/.cache/veer``. An interrupted build resumes where it stopped.
"""

import os
from pathlib import Path

from veer._veer import build_pool

# Default pool sizes: enough scenarios that every (N_obst, CR level) cell the sampler asks for
# is populated for the point mass and the robot (10^5 builds in seconds); the ship's CR costs
# more per scenario, so its default is 2·10^4 (docs/python.md gives the build times).
DEFAULT_SIZE = {"point-mass": 100_000, "robot": 100_000, "kvlcc2": 20_000}
DEFAULT_SEED = 1


def cache_dir() -> Path:
    """Where default pools live."""
    if os.environ.get("VEER_CACHE"):
        return Path(os.environ["VEER_CACHE"])
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(Path.home(), ".cache")
    return Path(base) / "veer"


def default_pool(model="point-mass", *, size=None, seed=DEFAULT_SEED, profile="authors",
                 progress=True) -> Path:
    """The path of the default pool of ``model``, built first if the cache does not hold it."""
    if model not in DEFAULT_SIZE:
        raise ValueError(f"unknown model {model!r} (expected one of: {', '.join(DEFAULT_SIZE)})")
    size = DEFAULT_SIZE[model] if size is None else int(size)
    path = cache_dir() / "pools" / f"{model}-{profile}-{size}-seed{seed}.pool"
    path.parent.mkdir(parents=True, exist_ok=True)
    # build_pool resumes a partial file and returns at once for a complete one.
    build_pool(path, model=model, size=size, seed=seed, profile=profile, progress=progress)
    return path
