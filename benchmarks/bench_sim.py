"""Speed of the simulation: real-time factor of the control loop and time to teach demos.

For each task: the real-time factor (simulated seconds per wall-clock second) of the full
control loop (controller + physics + observation, ``Task.step``) while replaying the commands of
one teacher demonstration, and the wall-clock seconds to teach 10 demonstrations (teacher
included). Targets (issue 4): >= 20x real time on one core, < 60 s for 10 demos. The loop is
replayed ``--repeat`` times and the best is reported beside the median (the machine is shared).

    .venv/bin/python benchmarks/bench_sim.py [--json] [--tasks reach,push] [-n 10] [--repeat 3]
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")          # one core

import argparse  # noqa: E402
import json  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from lfdkit.sim import TASKS, make_task, teach  # noqa: E402
from lfdkit.sim.types import Command  # noqa: E402

RTF_TARGET = 20.0
TEACH_TARGET_S = 60.0


def control_loop_rtf(name: str, seed: int = 0, repeat: int = 1
                     ) -> tuple[float, float, float, float]:
    """``(real-time factor on the wall clock, on this process's CPU time, simulated seconds,
    median CPU-time factor)`` of replaying one demo's commands ``repeat`` times, the first two
    the best of the repeats (as ``timeit`` reports: other processes on a shared machine only
    ever slow a run down). The CPU-time factor is what one core delivers when the machine is
    shared (waiting for the core does not count against it)."""
    task = make_task(name)
    commands: list[Command] = []
    step = task.step

    def recording(cmd: Command):
        commands.append(cmd)
        return step(cmd)

    task.step = recording  # type: ignore[method-assign]
    teach(task, seed)
    del task.step
    sim = len(commands) * task.dt
    walls, cpus = [], []
    for _ in range(repeat):
        task.reset(seed)
        t0, c0 = time.perf_counter(), time.process_time()
        for cmd in commands:
            task.step(cmd)
        walls.append(time.perf_counter() - t0)
        cpus.append(time.process_time() - c0)
    return sim / min(walls), sim / min(cpus), sim, sim / float(np.median(cpus))


def teach_time(name: str, n: int) -> tuple[float, float, int]:
    """``(wall seconds, CPU seconds, successes)`` to teach ``n`` demos (seeds 0 .. n-1)."""
    task = make_task(name)
    t0, c0 = time.perf_counter(), time.process_time()
    ok = sum(teach(task, seed)[1] for seed in range(n))
    return time.perf_counter() - t0, time.process_time() - c0, ok


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true", help="print JSON")
    ap.add_argument("--tasks", default=",".join(sorted(TASKS)))
    ap.add_argument("-n", type=int, default=10, help="demos to teach per task")
    ap.add_argument("--repeat", type=int, default=3,
                    help="replays of the control loop per task (the best is reported)")
    args = ap.parse_args()
    rows = []
    for name in args.tasks.split(","):
        rtf, rtf_cpu, sim, rtf_median = control_loop_rtf(name, repeat=args.repeat)
        wall, cpu, ok = teach_time(name, args.n)
        rows.append({"task": name, "control_loop_rtf": round(rtf, 1),
                     "control_loop_rtf_cpu": round(rtf_cpu, 1),
                     "control_loop_rtf_cpu_median": round(rtf_median, 1),
                     "demo_sim_s": round(sim, 1),
                     f"teach_{args.n}_s": round(wall, 1), f"teach_{args.n}_cpu_s": round(cpu, 1),
                     "teach_ok": f"{ok}/{args.n}", "rtf_ok": rtf_cpu >= RTF_TARGET,
                     "teach_time_ok": wall < TEACH_TARGET_S})
    if args.json:
        print(json.dumps(rows, indent=1))
        return
    n = args.n
    print(f"{'task':<11} {'RTF wall':>9} {'RTF cpu':>8} {'cpu median':>10} {'demo sim s':>11} "
          f"{f'teach {n} wall s':>15} {f'teach {n} cpu s':>14} {'succeeded':>10}  "
          f"targets: RTF >= {RTF_TARGET:g} (cpu), teach < {TEACH_TARGET_S:g} s")
    for r in rows:
        flags = ("ok" if r["rtf_ok"] else "SLOW") + " / " + (
            "ok" if r["teach_time_ok"] else "SLOW")
        print(f"{r['task']:<11} {r['control_loop_rtf']:>9.1f} {r['control_loop_rtf_cpu']:>8.1f} "
              f"{r['control_loop_rtf_cpu_median']:>10.1f} "
              f"{r['demo_sim_s']:>11.1f} {r[f'teach_{n}_s']:>15.1f} "
              f"{r[f'teach_{n}_cpu_s']:>14.1f} {r['teach_ok']:>10}  {flags}")
    print(f"(RTF: best of {args.repeat} replays; load average while running: "
          f"{os.getloadavg()[0]:.1f} on {os.cpu_count()} cores)")


if __name__ == "__main__":
    main()
