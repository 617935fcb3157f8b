"""The NPI tasks: which environment, which top-level program, which problems, what is right.

>>> TASKS["addition"].check(TASKS["addition"].solve((96, 125)))
True

``canon`` and ``canon-unseen`` are canonicalisation on the seen and the unseen cars; their
"length" is the distance to the canonical view in 15-degree steps, and ``None`` (what they are
trained and reported on) draws a uniformly random pose.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from lfdkit.programs.npi import addition, canon, sort
from lfdkit.programs.npi.trace import NO_ARGS, Trace, Tracer


@dataclass(frozen=True)
class Task:
    """One task: ``sample(rng, length)`` draws a problem, ``make_env(problem)`` sets it up,
    ``top`` is the program that solves it and ``check(env)`` says whether it did."""

    name: str
    domain: str
    env_class: type
    bodies: dict
    top: str
    sample: Callable[[np.random.Generator, int | None], object]
    make_env: Callable[[object], object]
    check: Callable[[object], bool]
    train_lengths: tuple[int | None, ...]
    examples_per_length: int

    def trace(self, problem) -> Trace:
        """The reference trace of the top program on ``problem``."""
        return Tracer(self.make_env(problem), self.bodies).run(self.top, NO_ARGS)

    def solve(self, problem):
        """Run the reference program; returns the final environment."""
        env = self.make_env(problem)
        Tracer(env, self.bodies).run(self.top, NO_ARGS)
        return env

    def problems(self, rng: np.random.Generator, lengths, per_length: int) -> list:
        """``per_length`` random problems of every length in ``lengths``."""
        return [self.sample(rng, n) for n in lengths for _ in range(per_length)]


TASKS = {
    "addition": Task("addition", "addition", addition.AdditionEnv, addition.BODIES, "ADD",
                     addition.sample_problem, lambda p: addition.AdditionEnv(*p),
                     lambda env: env.correct(), tuple(range(1, 21)), 32),
    "sort": Task("sort", "array", sort.ArrayEnv, sort.BODIES, "BUBBLESORT", sort.sample_array,
                 sort.ArrayEnv, lambda env: env.sorted_ok(), tuple(range(2, 21)), 64),
    "max": Task("max", "array", sort.ArrayEnv, sort.BODIES, "MAX", sort.sample_array,
                sort.ArrayEnv, lambda env: env.max_ok(), tuple(range(2, 21)), 16),
    "canon": Task("canon", "canon", canon.CanonEnv, canon.BODIES, "GOTO", canon.sampler("seen"),
                  canon.make_env, lambda env: env.canonical(), (None,), 3000),
    "canon-unseen": Task("canon-unseen", "canon", canon.CanonEnv, canon.BODIES, "GOTO",
                         canon.sampler("unseen"), canon.make_env, lambda env: env.canonical(),
                         (None,), 3000),
}

DOMAINS = {"addition": addition.AdditionEnv, "array": sort.ArrayEnv, "canon": canon.CanonEnv}
