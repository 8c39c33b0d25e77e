"""Time per training step and per training episode on path 2, at network widths 64/128/256.

One training step = act + environment step (physics, camera, perception, control, reward) +
store + one gradient step (batch 512), i.e. the runner's inner loop with the paper's schedule.
Per width: a warm-up of random actions fills the replay buffer past one batch, then
``--steps`` timed training steps. Both wall and CPU time (``time.process_time``) are printed:
on a shared machine CPU time is what the step costs on a core of its own. The projected
episode time uses the measured steps of a lap of path 2, and the projected training time the
default budget ``run.episodes``.

    .venv/bin/python bench/bench_train.py [--steps 300] [--widths 64,128,256]
"""

from __future__ import annotations

import argparse
import os
import time

import torch


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=300)
    ap.add_argument("--widths", default="64,128,256")
    ap.add_argument("--path", default="path2")
    a = ap.parse_args()
    torch.set_num_threads(1)
    from lsacpid import config
    from lsacpid.agent.lsac import LSAC
    from lsacpid.env import LineFollowEnv

    base = config.compose([f"path={a.path}"])
    env = LineFollowEnv(config.env_config(base))
    lap_steps = None
    print(f"{a.path}, 1 torch thread, batch {base.algo.batch_size}, load average {os.getloadavg()[0]:.1f}")
    for width in [int(w) for w in a.widths.split(",")]:
        cfg = config.compose([f"path={a.path}", f"algo.hidden={width}", "algo.warmup_steps=600"])
        agent = LSAC(env.observation_space.shape[0], env.action_space.shape[0], config.agent_config(cfg), 0)
        obs, _ = env.reset(seed=0)
        timed, wall, cpu = 0, 0.0, 0.0
        while timed < a.steps:
            learning = agent.total_steps >= cfg.algo.warmup_steps
            t0, c0 = time.perf_counter(), time.process_time()
            action = agent.act(obs)
            nxt, r, term, trunc, info = env.step(action)
            agent.observe(obs, action, r, nxt, term)
            if learning:
                wall += time.perf_counter() - t0
                cpu += time.process_time() - c0
                timed += 1
            obs = nxt
            if term or trunc:
                if info["success"] and lap_steps is None:
                    lap_steps = info["steps"]
                obs, _ = env.reset(seed=agent.total_steps)
        ms_cpu, ms_wall = 1e3 * cpu / timed, 1e3 * wall / timed
        lap = lap_steps or 820
        print(f"width {width:3d}: {ms_cpu:5.1f} ms/step CPU ({ms_wall:5.1f} wall); episode of {lap} steps "
              f"{lap * ms_cpu / 1e3:5.1f} s CPU; {base.run.episodes} episodes "
              f"{base.run.episodes * lap * ms_cpu / 60e3:5.1f} min CPU")
    env.close()


if __name__ == "__main__":
    main()
