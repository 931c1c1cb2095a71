"""Environment steps per second from Python (docs/benchmarks.md, "Python environments").

    python3 python/bench/envs.py [--seconds S] [--num-envs N] [--rounds R]

Measures, in one run on one machine, interleaved round by round: one ``VeerEnv`` stepped from
Python (random actions drawn beforehand, resets included), the native ``VeerVectorEnv`` with
N copies on every core, and Gymnasium's own ``AsyncVectorEnv`` and ``SyncVectorEnv`` over N
copies of the same ``VeerEnv``. Prints the CPU model beside the figures and the ratios measured
side by side; the figures are medians over the rounds.
"""

import argparse
import os
import statistics
import subprocess
import time

import gymnasium as gym
import numpy as np

import veer

ENV_ID = "veer/PointMass-v0"


def cpu_model():
    try:
        out = subprocess.run(["lscpu"], capture_output=True, text=True, check=True).stdout
        for line in out.splitlines():
            if line.startswith("Model name:"):
                return line.split(":", 1)[1].strip()
    except (OSError, subprocess.CalledProcessError):
        pass
    return "unknown CPU"


def single(pool, seconds):
    env = veer.VeerEnv("point-mass", pool=pool)
    env.reset(seed=0)
    actions = np.random.default_rng(0).uniform(-1, 1, (100_000, 2)).astype(np.float32)
    steps, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        for a in actions[:10_000]:
            _, _, term, trunc, _ = env.step(a)
            if term or trunc:
                env.reset()
        steps += 10_000
    return steps / (time.perf_counter() - start)


def vector(make, n, seconds):
    envs = make()
    envs.reset(seed=0)
    actions = np.random.default_rng(0).uniform(-1, 1, (64, n, 2)).astype(np.float32)
    calls, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        envs.step(actions[calls % 64])
        calls += 1
    rate = calls * n / (time.perf_counter() - start)
    envs.close()
    return rate


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seconds", type=float, default=5.0, help="time per measurement")
    p.add_argument("--num-envs", type=int, default=64)
    p.add_argument("--rounds", type=int, default=3)
    args = p.parse_args()
    n = args.num_envs
    pool = str(veer.default_pool("point-mass"))
    kinds = {
        "one VeerEnv from Python": lambda: single(pool, args.seconds),
        f"VeerVectorEnv, {n} copies": lambda: vector(
            lambda: gym.make_vec(ENV_ID, num_envs=n, vectorization_mode="vector_entry_point",
                                 pool=pool), n, args.seconds),
        f"gymnasium AsyncVectorEnv, {n} copies": lambda: vector(
            lambda: gym.make_vec(ENV_ID, num_envs=n, vectorization_mode="async", pool=pool),
            n, args.seconds),
        f"gymnasium SyncVectorEnv, {n} copies": lambda: vector(
            lambda: gym.make_vec(ENV_ID, num_envs=n, vectorization_mode="sync", pool=pool),
            n, args.seconds),
    }
    rates = {k: [] for k in kinds}
    for r in range(args.rounds):
        for name, run in kinds.items():
            rates[name].append(run())
            print(f"round {r + 1}: {name}: {rates[name][-1]:,.0f} steps/s", flush=True)
    print(f"\nCPU: {cpu_model()}, {os.cpu_count()} cores; veer {veer.__version__}, "
          f"gymnasium {gym.__version__}, numpy {np.__version__}; medians of {args.rounds} "
          f"rounds of {args.seconds:g} s")
    med = {k: statistics.median(v) for k, v in rates.items()}
    for name, rate in med.items():
        print(f"{name:<40} {rate:>12,.0f} env steps/s")
    native = med[f"VeerVectorEnv, {n} copies"]
    for other in (f"gymnasium AsyncVectorEnv, {n} copies", f"gymnasium SyncVectorEnv, {n} copies"):
        print(f"VeerVectorEnv / {other.split(',')[0].split()[-1]}: {native / med[other]:.1f}x")


if __name__ == "__main__":
    main()
