"""Our LSAC agent (lambda = 0: plain rewards) against Stable-Baselines3 SAC on Pendulum-v1.

Same budget, network width, batch, learning rate, discount, Polyak coefficient, buffer, random
warm-up and one gradient step per environment step for both; the temperature is tuned
automatically by both (target entropy -act_dim, initial alpha 1.0) unless ``--alpha X`` fixes it
for both. The difference left is the algorithm: ours is the paper's V-net SAC (V and target V,
JV/JQ/Jpi), SB3's is the later V-less SAC with twin target critics. Each run ends with
``--eval-episodes`` deterministic episodes on fixed seeds; their mean is the run's score.

    .venv/bin/python bench/compare_sb3.py            # 3 seeds x 2 agents x 15k steps
    .venv/bin/python bench/compare_sb3.py --steps 5000 --seeds 1 --workers 1
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from concurrent.futures import ProcessPoolExecutor

import gymnasium as gym
import numpy as np
import torch


def evaluate(policy, episodes: int) -> float:
    """Mean return of a deterministic policy (obs -> action in env units) on fixed seeds."""
    env = gym.make("Pendulum-v1")
    returns = []
    for ep in range(episodes):
        obs, _ = env.reset(seed=10_000 + ep)
        total, done = 0.0, False
        while not done:
            obs, r, term, trunc, _ = env.step(policy(obs))
            total += float(r)
            done = term or trunc
        returns.append(total)
    return float(np.mean(returns))


def run_ours(seed: int, a: argparse.Namespace) -> float:
    from lsacpid.agent.lsac import LSAC, LSACConfig

    env = gym.make("Pendulum-v1")
    high = env.action_space.high
    cfg = LSACConfig(hidden=a.hidden, batch_size=a.batch, buffer_size=a.steps, lr=a.lr,
                     warmup_steps=a.warmup, auto_alpha=a.alpha == "auto",
                     alpha=1.0 if a.alpha == "auto" else float(a.alpha), device="cpu",
                     cpu_matmul=a.cpu_matmul)
    agent = LSAC(env.observation_space.shape[0], env.action_space.shape[0], cfg, seed)
    obs, _ = env.reset(seed=seed)
    for _ in range(a.steps):
        k = agent.act(obs)
        nxt, r, term, trunc, _ = env.step(high * k)
        agent.observe(obs, k, float(r), nxt, term)
        obs = nxt if not (term or trunc) else env.reset()[0]
    return evaluate(lambda o: high * agent.act(o, deterministic=True), a.eval_episodes)


def run_sb3(seed: int, a: argparse.Namespace) -> float:
    from stable_baselines3 import SAC

    env = gym.make("Pendulum-v1")
    model = SAC("MlpPolicy", env, learning_rate=a.lr, buffer_size=a.steps, learning_starts=a.warmup,
                batch_size=a.batch, tau=0.005, gamma=0.99, train_freq=1, gradient_steps=1,
                ent_coef="auto_1.0" if a.alpha == "auto" else float(a.alpha),
                policy_kwargs=dict(net_arch=[a.hidden, a.hidden]), seed=seed, device="cpu")
    model.learn(total_timesteps=a.steps)
    return evaluate(lambda o: model.predict(o, deterministic=True)[0], a.eval_episodes)


def job(args: tuple[str, int, argparse.Namespace]) -> tuple[str, int, float, float]:
    name, seed, a = args
    torch.set_num_threads(1)
    t0 = time.perf_counter()
    score = (run_ours if name == "ours" else run_sb3)(seed, a)
    wall = time.perf_counter() - t0
    print(f"  {name:4s} seed {seed}: {score:8.1f}  ({wall:.0f} s)", file=sys.stderr, flush=True)
    return name, seed, score, wall


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--steps", type=int, default=15_000)
    p.add_argument("--seeds", type=int, default=3)
    p.add_argument("--hidden", type=int, default=256)
    p.add_argument("--batch", type=int, default=256)
    p.add_argument("--lr", type=float, default=3e-4)
    p.add_argument("--warmup", type=int, default=1000)
    p.add_argument("--alpha", default="auto", help="'auto' (both tune alpha) or a fixed value for both")
    p.add_argument("--eval-episodes", type=int, default=10)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--cpu-matmul", default="fp32", choices=["fp32", "bf16"], help="our agent's cpu_matmul")
    p.add_argument("--agents", default="ours,sb3", help="comma-separated subset of ours,sb3")
    a = p.parse_args()
    print(f"Pendulum-v1: {a.steps} steps, 2 x {a.hidden} hidden, batch {a.batch}, lr {a.lr}, "
          f"warm-up {a.warmup}, alpha {a.alpha}, ours' cpu_matmul {a.cpu_matmul}, {a.seeds} seeds, "
          f"{a.workers} workers", flush=True)
    agents = a.agents.split(",")
    jobs = [(name, s, a) for s in range(a.seeds) for name in agents]
    with ProcessPoolExecutor(a.workers) as pool:
        results = list(pool.map(job, jobs))
    scores = {name: [r[2] for r in results if r[0] == name] for name in agents}
    walls = {name: [r[3] for r in results if r[0] == name] for name in agents}
    print(f"{'seed':>4}" + "".join(f" {name:>9}" for name in agents))
    for s in range(a.seeds):
        print(f"{s:>4}" + "".join(f" {scores[name][s]:9.1f}" for name in agents))
    for name in agents:
        xs = scores[name]
        sd = statistics.stdev(xs) if len(xs) > 1 else 0.0
        print(f"{name}: mean {np.mean(xs):8.1f}  std {sd:6.1f}  range [{min(xs):.1f}, {max(xs):.1f}]  "
              f"wall {np.mean(walls[name]):.0f} s/run")
    if agents != ["ours", "sb3"]:
        return
    lo, hi = min(scores["sb3"]), max(scores["sb3"])
    inside = lo <= np.mean(scores["ours"]) <= hi or np.mean(scores["ours"]) >= np.mean(scores["sb3"])
    print(f"final mean return ours {np.mean(scores['ours']):.1f} vs sb3 {np.mean(scores['sb3']):.1f}: "
          f"{'within or above' if inside else 'outside'} SB3's range [{lo:.1f}, {hi:.1f}]")


if __name__ == "__main__":
    main()
