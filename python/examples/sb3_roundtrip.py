"""The round trip: Stable-Baselines3 TD3 on veer/PointMass-v0 → ONNX → veer → the M4F firmware.

    pip install ./python stable-baselines3 onnx       # torch comes with stable-baselines3
    python3 python/examples/sb3_roundtrip.py --steps 200000 --seed 1 --out target/sb3-seed1

1. Trains SB3's TD3 with the paper's hyperparameters (docs/td3.md: actor 20-128-128-2
   ReLU/tanh, twin critics, batch 32, buffer 10^5, gamma 0.99, tau 0.001, Adam 1e-4, target
   noise 0.2 clipped at 0.5, policy delay 2, one update per step, exploration N(0, 0.1), 5000
   uniform warm-up steps) on the paper's CR scenarios (cr_dist mu1-s0.2, obstacles 1/2/4, the
   default pool).
2. Scores the trained policy from Python on the shipped validation set (`veer.evaluate` with a
   callable: the policy sees batches of observations).
3. Exports its actor to ONNX, and with --tools DIR (veer's release binaries, e.g.
   target/release after `cargo build --release -p veer-train -p veer-sim`) runs
   `veer-train convert` (ONNX → .veer), `veer-sim run --actor` (the same score, through veer's
   closed loop), `veer-train quantize` (→ int8 .q8); prints the firmware cross-check command.

The score in step 2 and in `veer-sim run` must be equal: the same actor on the same MDP.
"""

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch
from stable_baselines3 import TD3
from stable_baselines3.common.noise import NormalActionNoise

import veer

WARMUP = 5000


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--steps", type=int, default=200_000, help="environment steps in all")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--out", type=Path, default=Path("target/sb3-roundtrip"))
    p.add_argument("--pool", type=Path, help="pool file (default: veer.default_pool)")
    p.add_argument("--tools", type=Path, help="directory holding veer-train and veer-sim")
    args = p.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    torch.set_num_threads(1)

    env = gym.make("veer/PointMass-v0", pool=args.pool)
    env.reset(seed=args.seed)
    model = TD3(
        "MlpPolicy", env, learning_rate=1e-4, buffer_size=100_000, learning_starts=WARMUP,
        batch_size=32, tau=0.001, gamma=0.99, train_freq=1, gradient_steps=1,
        action_noise=NormalActionNoise(np.zeros(2), 0.1 * np.ones(2)), policy_delay=2,
        target_policy_noise=0.2, target_noise_clip=0.5,
        policy_kwargs=dict(net_arch=[128, 128]), device="cpu", seed=args.seed, verbose=0,
    )
    start = time.perf_counter()
    model.learn(total_timesteps=args.steps, progress_bar=False)
    seconds = time.perf_counter() - start

    actor = model.actor.mu.eval()

    def policy(obs):
        with torch.no_grad():
            return actor(torch.from_numpy(obs)).numpy()

    summary = veer.evaluate(policy, model="point-mass")
    print(summary)

    onnx = args.out / "actor.onnx"
    torch.onnx.export(actor, torch.zeros(1, 20), onnx, input_names=["obs"],
                      output_names=["action"], dynamic_axes={"obs": {0: "batch"}},
                      opset_version=13, dynamo=False)
    record = {"steps": args.steps, "seed": args.seed, "seconds": round(seconds, 1),
              "python_success": summary.success, "onnx": str(onnx)}
    if args.tools:
        train, sim = args.tools / "veer-train", args.tools / "veer-sim"
        veer_actor, q8 = args.out / "actor.veer", args.out / "actor.q8"
        subprocess.run([train, "convert", onnx, "--model", "point-mass", "--out", veer_actor],
                       check=True)
        out = subprocess.run([sim, "run", "--actor", veer_actor], check=True,
                             capture_output=True, text=True).stdout
        print(out)
        record["veer_sim_success"] = summary_ratio(out)
        subprocess.run([train, "quantize", veer_actor, "--calibrate", "data/point-mass.val",
                        "--out", q8], check=True)
        record["int8_success"] = veer.evaluate(str(q8)).success
        print(f"firmware cross-check: VEER_ACTOR_Q8={q8.resolve()} "
              f"VEER_ACTOR_F32={veer_actor.resolve()} firmware-sim/firmware/run actor")
    (args.out / "roundtrip.json").write_text(json.dumps(record, indent=2) + "\n")
    print(json.dumps(record, indent=2))
    return 0


def summary_ratio(table):
    """The `all` row's ratio of a `veer-sim run` table."""
    for line in table.splitlines():
        if line.startswith("all "):
            return float(line.split()[3])
    raise ValueError("no `all` row in veer-sim's output")


if __name__ == "__main__":
    sys.exit(main())
