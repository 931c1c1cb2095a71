"""Shared fixtures: the repository, veer's binaries, small pools in a temporary cache."""

import os
import shutil
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="session", autouse=True)
def cache(tmp_path_factory):
    """Default pools go to a temporary cache, never the user's."""
    path = tmp_path_factory.mktemp("veer-cache")
    os.environ["VEER_CACHE"] = str(path)
    return path


def cargo():
    exe = shutil.which("cargo")
    if exe is None:
        pytest.fail("cargo is needed to build veer's binaries for the comparisons")
    return exe


@pytest.fixture(scope="session")
def main_job_output():
    """What the README's main job, `cargo run --release -p veer-sim`, prints."""
    out = subprocess.run([cargo(), "run", "--release", "-q", "-p", "veer-sim"], cwd=REPO,
                         check=True, capture_output=True, text=True)
    return out.stdout


@pytest.fixture(scope="session")
def veer_sim(main_job_output):
    """The release veer-sim binary the main job built."""
    return REPO / "target" / "release" / "veer-sim"


@pytest.fixture(scope="session")
def veer_train():
    """target/debug/veer-train, which README's test command builds; without it the tests that
    compare with it skip, unless VEER_REQUIRE_BINS=1 (CI) makes that a failure."""
    path = REPO / "target" / "debug" / "veer-train"
    if not path.exists():
        msg = f"{path} is not built (cargo test --workspace builds it)"
        if os.environ.get("VEER_REQUIRE_BINS") == "1":
            pytest.fail(msg)
        pytest.skip(msg)
    return path


@pytest.fixture(scope="session")
def pools(tmp_path_factory):
    """Small pools of every model (the ship's CR is the slow one: 1500 scenarios)."""
    import veer

    d = tmp_path_factory.mktemp("pools")
    sizes = {"point-mass": 4000, "robot": 4000, "kvlcc2": 1500}
    out = {}
    for model, size in sizes.items():
        path = d / f"{model}.pool"
        veer.build_pool(path, model=model, size=size, seed=11, progress=False)
        out[model] = path
    return out
