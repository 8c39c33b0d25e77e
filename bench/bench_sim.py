"""Simulation speed: control steps per second on one core, with a camera frame every step.

A ground-truth pure-pursuit driver (no perception) laps the path; each control step is timed in
three parts: physics (one control period of ``physics_substeps`` PyBullet steps), render (one
``ER_TINY_RENDERER`` camera frame) and the driver's own bookkeeping (lap tracker + pursuit).
Target: >= 500 steps/s for physics + render. PyBullet is single-threaded. Each part is timed by
the wall clock and by this process's CPU time: on a loaded machine the wall figure falls with the
load, the CPU figure much less (the load average is printed).

    .venv/bin/python bench/bench_sim.py                      # path2, 3000 steps, default config
    .venv/bin/python bench/bench_sim.py --path path3 --steps 1000 --substeps 12
"""

from __future__ import annotations

import argparse
import os
import time

from lsacpid.sim import SimConfig, Simulation
from lsacpid.sim.pursuit import pure_pursuit
from lsacpid.track import load_path


def bench(path: str, steps: int, substeps: int, iterations: int, clock=time.perf_counter) -> dict[str, float]:
    """Seconds (by ``clock``) spent in physics, render and driver over ``steps`` control steps."""
    track = load_path(path)
    cfg = SimConfig(physics_substeps=substeps, solver_iterations=iterations)
    t = {"physics": 0.0, "render": 0.0, "driver": 0.0}
    with Simulation(track, cfg) as sim:
        sim.camera_image()  # build the renderer outside the timed loop
        lap = track.lap_tracker()
        for _ in range(steps):
            t0 = clock()
            x, y, yaw = sim.pose()
            if lap.update(x, y):  # lap done: start another
                sim.reset(track.start_pose)
                lap = track.lap_tracker()
                x, y, yaw = sim.pose()
                lap.update(x, y)
            cmd = pure_pursuit(track, (x, y, yaw), lap.s, lookahead=0.3, v=0.35)
            t1 = clock()
            sim.step(*cmd)
            t2 = clock()
            sim.camera_image()
            t3 = clock()
            t["driver"] += t1 - t0
            t["physics"] += t2 - t1
            t["render"] += t3 - t2
    return t


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--path", default="path2")
    ap.add_argument("--steps", type=int, default=3000)
    ap.add_argument("--substeps", type=int, default=SimConfig.physics_substeps)
    ap.add_argument("--iterations", type=int, default=SimConfig.solver_iterations)
    a = ap.parse_args()
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores; {a.path}, {a.steps} steps, "
          f"{a.substeps} physics substeps per 0.1 s, {a.iterations} solver iterations")
    for label, clock in (("wall", time.perf_counter), ("cpu", time.process_time)):
        t = bench(a.path, a.steps, a.substeps, a.iterations, clock)
        parts = ", ".join(f"{k} {v / a.steps * 1e3:.3f}" for k, v in t.items())
        sim_rate = a.steps / (t["physics"] + t["render"])
        print(f"{label:4s}: {parts} ms/step; physics + render {sim_rate:.0f} steps/s (target >= 500), "
              f"with the driver {a.steps / sum(t.values()):.0f} steps/s")


if __name__ == "__main__":
    main()
