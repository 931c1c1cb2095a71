"""TD3 speed side by side: Stable-Baselines3, a plain PyTorch loop and veer-train, one thread each.

All three learners step the same environment: veer's point-mass episodes over the six fixed
scenarios of `veer-train bench`, served by `veer-train env-server` through a pipe (so the Python
learners pay a pipe round trip per step, measured on its own and printed as "env only"). Settings
are the paper's (docs/td3.md): actor 20-128-128-2 ReLU/tanh, twin critics 22-128-128-1, batch 32,
buffer 1e5, gamma 0.99, tau 0.001, Adam lr 1e-4, target noise 0.2 clipped at 0.5, policy delay 2,
one update per env step, exploration N(0, 0.1), 5000 uniform warm-up steps (not timed).

Runs are interleaved (round 1: A B C D, round 2: A B C D, ...) so that the machine's load drifts
over all of them alike; the figures to compare are the ratios of the medians.

Usage: bench/peers/run (which makes the venv and builds veer-train) or
    python3 bench/peers/td3_peers.py --veer target/release/veer-train [--rounds 3] [--steps 3000]
"""

import argparse
import os
import statistics
import struct
import subprocess
import sys
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")

import gymnasium as gym  # noqa: E402
import numpy as np  # noqa: E402
import torch  # noqa: E402
import torch.nn as nn  # noqa: E402

torch.set_num_threads(1)

OBS = 20
WARMUP = 5000


class VeerPointMass(gym.Env):
    """veer's point-mass episodes, stepped by `veer-train env-server` (protocol: bench.rs)."""

    def __init__(self, veer):
        self.proc = subprocess.Popen(
            [veer, "env-server"], stdin=subprocess.PIPE, stdout=subprocess.PIPE, bufsize=0
        )
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (OBS,), np.float32)
        self.action_space = gym.spaces.Box(-1.0, 1.0, (2,), np.float32)

    def _read(self, n):
        b = b""
        while len(b) < n:
            chunk = self.proc.stdout.read(n - len(b))
            if not chunk:
                raise RuntimeError("veer-train env-server ended")
            b += chunk
        return b

    def reset(self, seed=None, options=None):
        super().reset(seed=seed)
        self.proc.stdin.write(b"r")
        return np.frombuffer(self._read(4 * OBS), "<f4").astype(np.float32), {}

    def step(self, action):
        a = np.clip(np.asarray(action, np.float32), -1.0, 1.0)
        self.proc.stdin.write(b"s" + struct.pack("<2f", float(a[0]), float(a[1])))
        b = self._read(4 * OBS + 6)
        obs = np.frombuffer(b[: 4 * OBS], "<f4").astype(np.float32)
        reward, done, terminal = struct.unpack("<fBB", b[4 * OBS :])
        return obs, reward, bool(terminal), bool(done and not terminal), {}

    def close(self):
        self.proc.stdin.close()
        self.proc.wait()


def env_only(veer, steps):
    """Env steps/s of the pipe with random actions: the Python learners' environment cost."""
    env, rng = VeerPointMass(veer), np.random.default_rng(0)
    env.reset()
    t0 = time.perf_counter()
    for _ in range(steps):
        _, _, term, trunc, _ = env.step(rng.uniform(-1, 1, 2))
        if term or trunc:
            env.reset()
    rate = steps / (time.perf_counter() - t0)
    env.close()
    return rate


def sb3(veer, steps, seed):
    from stable_baselines3 import TD3
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.noise import NormalActionNoise

    class Clock(BaseCallback):
        start = None

        def _on_step(self):
            if self.num_timesteps == WARMUP:
                self.start = time.perf_counter()
            return True

    env = VeerPointMass(veer)
    model = TD3(
        "MlpPolicy",
        env,
        learning_rate=1e-4,
        buffer_size=100_000,
        learning_starts=WARMUP,
        batch_size=32,
        tau=0.001,
        gamma=0.99,
        train_freq=1,
        gradient_steps=1,
        action_noise=NormalActionNoise(np.zeros(2), 0.1 * np.ones(2)),
        policy_delay=2,
        target_policy_noise=0.2,
        target_noise_clip=0.5,
        policy_kwargs=dict(net_arch=[128, 128]),
        device="cpu",
        seed=seed,
        verbose=0,
    )
    clock = Clock()
    model.learn(total_timesteps=WARMUP + steps, callback=clock)
    rate = steps / (time.perf_counter() - clock.start)
    env.close()
    return rate


def mlp(i, o, tanh):
    layers = [nn.Linear(i, 128), nn.ReLU(), nn.Linear(128, 128), nn.ReLU(), nn.Linear(128, o)]
    return nn.Sequential(*layers, *([nn.Tanh()] if tanh else []))


def torch_loop(veer, steps, seed):
    """TD3 as Fujimoto's reference code, written plainly in PyTorch."""
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    actor, actor_t = mlp(OBS, 2, True), mlp(OBS, 2, True)
    q1, q2, q1_t, q2_t = (mlp(OBS + 2, 1, False) for _ in range(4))
    for net, tgt in ((actor, actor_t), (q1, q1_t), (q2, q2_t)):
        tgt.load_state_dict(net.state_dict())
    opt_a = torch.optim.Adam(actor.parameters(), lr=1e-4)
    opt_c = torch.optim.Adam(list(q1.parameters()) + list(q2.parameters()), lr=1e-4)
    cap, n = 100_000, 0
    S, A = np.zeros((cap, OBS), np.float32), np.zeros((cap, 2), np.float32)
    R, S2, D = np.zeros((cap, 1), np.float32), np.zeros((cap, OBS), np.float32), np.zeros((cap, 1), np.float32)
    env = VeerPointMass(veer)
    s, _ = env.reset()
    updates, start = 0, None
    for t in range(WARMUP + steps):
        if t == WARMUP:
            start = time.perf_counter()
        if t < WARMUP:
            a = rng.uniform(-1, 1, 2).astype(np.float32)
        else:
            with torch.no_grad():
                mu = actor(torch.from_numpy(s)).numpy()
            a = np.clip(mu + rng.normal(0, 0.1, 2), -1, 1).astype(np.float32)
        s2, r, term, trunc, _ = env.step(a)
        i = n % cap
        S[i], A[i], R[i], S2[i], D[i] = s, a, r, s2, float(term)
        n += 1
        s = s2
        if term or trunc:
            s, _ = env.reset()
        if t < WARMUP:
            continue
        idx = rng.integers(0, min(n, cap), 32)
        bs, ba, br, bs2, bd = (torch.from_numpy(x[idx]) for x in (S, A, R, S2, D))
        with torch.no_grad():
            noise = (torch.randn_like(ba) * 0.2).clamp(-0.5, 0.5)
            a2 = (actor_t(bs2) + noise).clamp(-1, 1)
            x2 = torch.cat([bs2, a2], 1)
            y = br + 0.99 * (1 - bd) * torch.min(q1_t(x2), q2_t(x2))
        x = torch.cat([bs, ba], 1)
        loss = ((q1(x) - y) ** 2).mean() + ((q2(x) - y) ** 2).mean()
        opt_c.zero_grad()
        loss.backward()
        opt_c.step()
        updates += 1
        if updates % 2 == 0:
            loss_a = -q1(torch.cat([bs, actor(bs)], 1)).mean()
            opt_a.zero_grad()
            loss_a.backward()
            opt_a.step()
            with torch.no_grad():
                for net, tgt in ((actor, actor_t), (q1, q1_t), (q2, q2_t)):
                    for p, pt in zip(net.parameters(), tgt.parameters()):
                        pt.mul_(0.999).add_(p, alpha=0.001)
    rate = steps / (time.perf_counter() - start)
    env.close()
    return rate


def veer_bench(veer, steps, seed, threads):
    out = subprocess.run(
        [veer, "bench", "--steps", str(steps), "--seed", str(seed), "--threads", str(threads)],
        check=True,
        capture_output=True,
        text=True,
    ).stdout
    # "... in X s: N env steps/s with one update per step; update U µs"
    return float(out.split(" env steps/s")[0].rsplit(" ", 1)[1])


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--veer", required=True, help="path to a release veer-train binary")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--steps", type=int, default=3000, help="timed steps of the Python learners")
    ap.add_argument("--veer-steps", type=int, default=20000, help="timed steps of veer-train")
    args = ap.parse_args()
    cpu = next(
        (l.split(":", 1)[1].strip() for l in subprocess.run(["lscpu"], capture_output=True, text=True).stdout.splitlines() if l.startswith("Model name")),
        "unknown CPU",
    )
    print(f"CPU: {cpu}; {os.cpu_count()} cores; load average {os.getloadavg()[0]:.2f} at start")
    import stable_baselines3

    print(f"torch {torch.__version__}, stable-baselines3 {stable_baselines3.__version__}, one thread each")
    runners = [
        ("env only (pipe, random actions)", lambda r: env_only(args.veer, 20000)),
        ("Stable-Baselines3 TD3", lambda r: sb3(args.veer, args.steps, r)),
        ("PyTorch TD3 loop", lambda r: torch_loop(args.veer, args.steps, r)),
        ("veer-train, 1 thread", lambda r: veer_bench(args.veer, args.veer_steps, r, 1)),
        ("veer-train, 2 threads", lambda r: veer_bench(args.veer, args.veer_steps, r, 2)),
    ]
    rates = {name: [] for name, _ in runners}
    for r in range(args.rounds):
        for name, run in runners:
            rates[name].append(run(r))
            print(f"round {r + 1}: {name}: {rates[name][-1]:.0f} env steps/s", flush=True)
    med = {k: statistics.median(v) for k, v in rates.items()}
    print(f"\nload average {os.getloadavg()[0]:.2f} at end; env steps/s over {args.rounds} interleaved rounds")
    print("| learner | min | median | max |\n|---|---:|---:|---:|")
    for k, v in rates.items():
        print(f"| {k} | {min(v):.0f} | {med[k]:.0f} | {max(v):.0f} |")
    v1, v2 = med["veer-train, 1 thread"], med["veer-train, 2 threads"]
    print(f"\nratios of medians ({cpu}):")
    print(f"  veer 1 thread / SB3 TD3:      {v1 / med['Stable-Baselines3 TD3']:.1f}x")
    print(f"  veer 1 thread / PyTorch loop: {v1 / med['PyTorch TD3 loop']:.1f}x")
    print(f"  veer 2 threads / SB3 TD3:     {v2 / med['Stable-Baselines3 TD3']:.1f}x")
    print(f"  veer 2 threads / 1 thread:    {v2 / v1:.2f}x")


if __name__ == "__main__":
    sys.exit(main())
