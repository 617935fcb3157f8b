"""Speed of the simulation: real-time factor of the control loop and time to teach demos.

For each task: the real-time factor (simulated seconds per wall-clock second) of the full
control loop (controller + physics + observation, ``Task.step``) while replaying the commands of
one teacher demonstration, and the wall-clock seconds to teach 10 demonstrations (teacher
included). Targets (issue 4): >= 20x real time on one core, < 60 s for 10 demos.

    .venv/bin/python benchmarks/bench_sim.py [--json] [--tasks reach,push] [-n 10]
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")          # one core

import argparse  # noqa: E402
import json  # noqa: E402
import time  # noqa: E402

from lfdkit.sim import TASKS, make_task, teach  # noqa: E402
from lfdkit.sim.types import Command  # noqa: E402

RTF_TARGET = 20.0
TEACH_TARGET_S = 60.0


def control_loop_rtf(name: str, seed: int = 0) -> tuple[float, float]:
    """``(real-time factor, simulated seconds)`` of replaying one demo's commands."""
    task = make_task(name)
    commands: list[Command] = []
    step = task.step

    def recording(cmd: Command):
        commands.append(cmd)
        return step(cmd)

    task.step = recording  # type: ignore[method-assign]
    teach(task, seed)
    del task.step
    task.reset(seed)
    t0 = time.perf_counter()
    for cmd in commands:
        task.step(cmd)
    wall = time.perf_counter() - t0
    sim = len(commands) * task.dt
    return sim / wall, sim


def teach_time(name: str, n: int) -> tuple[float, int]:
    """``(wall seconds, successes)`` to teach ``n`` demos (seeds 0 .. n-1)."""
    task = make_task(name)
    t0 = time.perf_counter()
    ok = sum(teach(task, seed)[1] for seed in range(n))
    return time.perf_counter() - t0, ok


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true", help="print JSON")
    ap.add_argument("--tasks", default=",".join(sorted(TASKS)))
    ap.add_argument("-n", type=int, default=10, help="demos to teach per task")
    args = ap.parse_args()
    rows = []
    for name in args.tasks.split(","):
        rtf, sim = control_loop_rtf(name)
        wall, ok = teach_time(name, args.n)
        rows.append({"task": name, "control_loop_rtf": round(rtf, 1),
                     "demo_sim_s": round(sim, 1), f"teach_{args.n}_s": round(wall, 1),
                     "teach_ok": f"{ok}/{args.n}",
                     "rtf_ok": rtf >= RTF_TARGET, "teach_time_ok": wall < TEACH_TARGET_S})
    if args.json:
        print(json.dumps(rows, indent=1))
        return
    head = (f"{'task':<11} {'loop RTF':>9} {'demo (sim s)':>13} {f'teach {args.n} (s)':>13} "
            f"{'succeeded':>10}  targets: RTF >= {RTF_TARGET:g}, teach < {TEACH_TARGET_S:g} s")
    print(head)
    for r in rows:
        flags = ("ok" if r["rtf_ok"] else "SLOW") + " / " + (
            "ok" if r["teach_time_ok"] else "SLOW")
        print(f"{r['task']:<11} {r['control_loop_rtf']:>9.1f} {r['demo_sim_s']:>13.1f} "
              f"{r[f'teach_{args.n}_s']:>13.1f} {r['teach_ok']:>10}  {flags}")


if __name__ == "__main__":
    main()
