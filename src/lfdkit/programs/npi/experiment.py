"""Recipes that wire the parts: build, train, evaluate and save NPI models per task.

``train_task("addition")`` trains one core on addition traces; ``"sort"`` on bubble sort;
``"multi"`` one core on both; ``"max"`` adds RJMP and MAX to a trained array model and trains
only their embeddings (frozen core). :func:`accuracy` runs Algorithm 1 on fresh problems.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from lfdkit.programs.npi.errors import NPIError
from lfdkit.programs.npi.interpreter import run_program
from lfdkit.programs.npi.model import NPI, NPIConfig, NumpyCore
from lfdkit.programs.npi.tasks import DOMAINS, TASKS
from lfdkit.programs.npi.trace import ACT
from lfdkit.programs.npi.train import CallSet, TrainLog, called_programs, fit, freeze_except

SINGLE = ("addition", "sort", "canon")
RECIPES = ("addition", "sort", "canon", "multi", "max")
TASKS_OF = {"canon": ["canon", "canon-unseen"]}  # what a recipe's model is evaluated on
# The tasks of the multi-task model: one core for all of them, as in the paper's Table 1.
# With canonicalisation (18 programs, the CNN in the batches) it needs about 40 minutes here
# (6,601 iterations in 2,436 s to 0 step error on every program), against 11 for addition and
# sorting alone; hence its longer default budget.
MULTI = ("addition", "sort", "canon")
TRAIN_MINUTES = {"multi": 45.0}
"""Default training budget per recipe, minutes (14 for the others)."""


def new_model(domains: list[str], seed: int = 0) -> NPI:
    """A fresh NPI whose program table holds ACT and every base program of ``domains``."""
    programs = [ACT] + [f"{d}/{p}" for d in domains for p in DOMAINS[d].programs]
    config = NPIConfig(domains={d: list(DOMAINS[d].obs_sizes) for d in domains},
                       programs=programs,
                       images={d: list(DOMAINS[d].image_shape) for d in domains
                               if hasattr(DOMAINS[d], "image_shape")})
    return NPI(config, seed=seed)


def task_traces(task: str, examples: int | None, seed: int,
                lengths: tuple[int, ...] | None = None) -> list:
    """Reference traces of ``examples`` random problems per training length of ``task``."""
    t = TASKS[task]
    rng = np.random.default_rng([seed, list(TASKS).index(task)])
    per = t.examples_per_length if examples is None else examples
    return [t.trace(p) for p in t.problems(rng, lengths or t.train_lengths, per)]


def train_task(recipe: str, *, examples: int | None = None, seed: int = 0,
               base: NPI | None = None, iterations: int = 20000,
               max_seconds: float | None = 840.0,
               callback: Callable[[int, dict[str, float]], None] | None = None
               ) -> tuple[NPI, dict]:
    """Train a model by ``recipe`` (one of :data:`RECIPES`); returns ``(model, meta)``.

    ``examples`` is the number of problems per training length (default: the paper's, 32 for
    addition and 64 for sorting). For ``"max"``, ``base`` is a trained model with the array
    domain (a sort or multi model); for the others, ``base`` (optional) is a model to go on
    training. It is modified in place.
    """
    import time

    import torch

    torch.set_num_threads(1)
    start = time.perf_counter()

    def left() -> float | None:  # the budget covers making the traces too
        return None if max_seconds is None else max_seconds - (time.perf_counter() - start)

    if recipe not in RECIPES:
        raise NPIError(f"unknown NPI task {recipe!r}; choose one of {', '.join(RECIPES)}")
    if recipe in SINGLE:
        model = base if base is not None else new_model([TASKS[recipe].domain], seed)
        traces = task_traces(recipe, examples, seed)
        log = fit(model, CallSet.from_traces(traces, model.config.programs), seed=seed,
                  iterations=iterations, max_seconds=left(), callback=callback)
        tasks = TASKS_OF.get(recipe, [recipe])
    elif recipe == "multi":
        model = base if base is not None else new_model([TASKS[t].domain for t in MULTI], seed)
        traces = [tr for t in MULTI for tr in task_traces(t, examples, seed)]
        log = fit(model, CallSet.from_traces(traces, model.config.programs), seed=seed,
                  iterations=iterations, max_seconds=left(), callback=callback)
        tasks = [t for task in MULTI for t in TASKS_OF.get(task, [task])]
    else:
        if base is None or "array" not in base.config.domains:
            raise NPIError("the max task needs a trained sort or multi model to extend "
                           "(--base MODEL_DIR)")
        model = base
        # RJMP starts from BUBBLE's embedding, the program it resembles most: both move
        # pointer 2 right and then call a sub-program until pointer 2 leaves the array.
        rows = model.add_programs(["array/RJMP", "array/MAX"], seed=seed,
                                  like={"array/RJMP": "array/BUBBLE"})
        # MAX on every array of length 2 too: 16 random pairs left RJMP's first move wrong
        # on half of the two-digit arrays (there every pointer is at the start).
        data = CallSet.from_traces(task_traces("max", examples, seed)
                                   + [TASKS["max"].trace([a, b]) for a in range(10)
                                      for b in range(10)], model.config.programs)
        # Old calls replayed: sorts of 32 arrays per length and of every array of length 2
        # (the moved BUBBLESORT key captured BSTEP's calls on two-digit arrays).
        pairs = [TASKS["sort"].trace([a, b]) for a in range(10) for b in range(10)]
        replay = CallSet.from_traces(task_traces("sort", 32, seed + 1) + pairs,
                                     model.config.programs)
        # Only the new programs' calls are learned; old calls are replayed so that the new
        # keys do not capture them. Keys never learned before (BUBBLESORT's) may move.
        data.by_program = {p: data.by_program[p] for p in rows}
        unlearned = [j for j in model.config.domain_programs("array")
                     if j not in rows and j not in called_programs(replay)]
        freeze_except(model, rows, unlearned)
        log = fit(model, data, seed=seed, iterations=iterations, max_seconds=left(),
                  replay=replay, guard=rows + unlearned, lr=5e-2, callback=callback)
        tasks = [t for task in SINGLE for t in TASKS_OF.get(task, [task])
                 if TASKS[t].domain in model.config.domains]
        tasks.append("max")
        model.requires_grad_(True)
    meta = {"recipe": recipe, "tasks": tasks, "seed": seed, "examples": examples,
            "train": _log_dict(log, time.perf_counter() - start)}
    return model, meta


def _log_dict(log: TrainLog, total: float) -> dict:
    return {"iterations": log.iterations, "seconds": round(total, 1),
            "fit_seconds": round(log.seconds, 1),
            "errors": log.last_errors(), "history": log.history}


def accuracy(model_or_core, task: str, length: int | None, n: int, seed: int = 1234,
             max_depth: int = 10) -> dict:
    """Per-sequence accuracy of ``task`` on ``n`` fresh problems of size ``length`` (``None``:
    the task's own mix, a random pose for canonicalisation).

    A problem counts as solved when the run returns and the environment is right; a run that
    exceeds its step budget (four times the reference trace, plus 100) counts as wrong.
    Returns ``{"accuracy", "n", "steps", "seconds", "cpu_seconds"}`` (wall clock and this
    process's CPU time; they differ when other processes share the cores).
    """
    import time

    core = model_or_core if isinstance(model_or_core, NumpyCore) else NumpyCore(model_or_core)
    t = TASKS[task]
    rng = np.random.default_rng([seed, 10**6 if length is None else length,
                                 list(TASKS).index(task)])
    problems = [t.sample(rng, length) for _ in range(n)]
    budgets = [4 * t.trace(p).n_steps + 100 for p in problems]  # (renders views if need be)
    ok = steps = 0
    start, cpu = time.perf_counter(), time.process_time()
    for problem, budget in zip(problems, budgets, strict=True):
        env = t.make_env(problem)
        try:
            steps += run_program(core, env, t.top, max_depth=max_depth, max_steps=budget).steps
            ok += bool(t.check(env))
        except NPIError:
            steps += budget
    secs = time.perf_counter() - start
    return {"accuracy": ok / n, "n": n, "steps": steps, "seconds": round(secs, 3),
            "cpu_seconds": round(time.process_time() - cpu, 3)}
