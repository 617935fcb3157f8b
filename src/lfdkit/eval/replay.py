"""Replay a skill on new layouts of its task and report the success rate.

Trial ``i`` runs on layout seed ``seed + i``, skipping the seeds the skill was taught on (the
layouts are new). Trials are independent and deterministic, so running them in ``workers``
processes gives exactly the serial results; they are reported in seed order.

The success rate's 95% confidence interval is Wilson's score interval:
``(p + z^2/2n +- z sqrt(p(1-p)/n + z^2/4n^2)) / (1 + z^2/n)``, ``z = 1.96``.
"""

from __future__ import annotations

import math
import time
from collections import Counter
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from typing import Any

from lfdkit.errors import LfdkitError
from lfdkit.execute.executor import Rollout, execute
from lfdkit.structure.skill import Skill

__all__ = ["evaluate_skill", "replay_once", "trial_seeds", "wilson_interval"]


def wilson_interval(successes: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion (0, 1 for n = 0)."""
    if n == 0:
        return (0.0, 1.0)
    p = successes / n
    den = 1 + z * z / n
    mid = (p + z * z / (2 * n)) / den
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    return (max(0.0, mid - half), min(1.0, mid + half))


def trial_seeds(skill: Skill, trials: int, seed: int) -> list[int]:
    """``trials`` layout seeds from ``seed`` on, none of them a demonstration's."""
    taught = {int(s) for s in skill.meta.get("demo_seeds", []) if s is not None}
    out, s = [], int(seed)
    while len(out) < trials:
        if s not in taught:
            out.append(s)
        s += 1
    return out


def replay_once(skill: Skill, seed: int, *, max_seconds: float | None = None,
                record: bool = False) -> Rollout:
    """One rollout of ``skill`` on its task's layout ``seed`` (the simulator is imported here:
    evaluation sits on top of the executor and the simulator)."""
    from lfdkit.sim import Command, make_task

    task = make_task(skill.task)
    task.reset(int(seed))
    rollout = execute(skill, task, max_seconds=max_seconds, command_type=Command, record=record)
    if rollout.demo is not None:
        rollout.demo.meta["seed"] = int(seed)
    return rollout


def _trial(args: tuple[Skill, int, float | None]) -> dict[str, Any]:
    skill, seed, max_seconds = args
    t0 = time.perf_counter()
    r = replay_once(skill, seed, max_seconds=max_seconds)
    return {"seed": seed, "success": r.success, "reason": r.reason,
            "nodes": r.node_sequence(), "steps": r.steps,
            "seconds": round(time.perf_counter() - t0, 3)}


def map_trials(fn: Callable[[Any], dict[str, Any]], jobs: list[Any], *, workers: int = 1,
               progress: Callable[[dict[str, Any]], None] | None = None
               ) -> list[dict[str, Any]]:
    """``[fn(job) for job in jobs]``, in ``workers`` spawned processes when more than one (same
    results, same order); ``progress`` is called with each result as it arrives."""
    results: list[dict[str, Any]] = []

    def collect(outs: Any) -> None:
        for res in outs:
            results.append(res)
            if progress:
                progress(res)

    if workers <= 1:
        collect(map(fn, jobs))
    else:
        with ProcessPoolExecutor(max_workers=workers, mp_context=get_context("spawn")) as pool:
            collect(pool.map(fn, jobs))
    return results


def evaluate_skill(skill: Skill, trials: int, seed: int = 1000, *, workers: int = 1,
                   max_seconds: float | None = None,
                   progress: Callable[[dict[str, Any]], None] | None = None) -> dict[str, Any]:
    """Replay ``skill`` on ``trials`` new layouts; the summary (see ``lfdkit replay --json``)."""
    if trials < 1:
        raise LfdkitError(f"--trials must be at least 1, got {trials}")
    seeds = trial_seeds(skill, trials, seed)
    results = map_trials(_trial, [(skill, s, max_seconds) for s in seeds], workers=workers,
                         progress=progress)
    k = sum(r["success"] for r in results)
    lo, hi = wilson_interval(k, len(results))
    return {"task": skill.task, "trials": len(results), "successes": k,
            "success_rate": k / len(results), "ci95": [round(lo, 4), round(hi, 4)],
            "failures": dict(Counter(r["reason"] for r in results if not r["success"])),
            "seeds": seeds, "per_trial": results}
