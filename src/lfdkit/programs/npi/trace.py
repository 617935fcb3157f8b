"""Execution traces: what the teacher's programs did, one call at a time.

A *trace* is the list of every program call made while a reference program runs, in call
order. Each :class:`Call` holds the steps of one call; step ``t`` records what the NPI core
sees (the environment observation ``e_t``; the call's own program and arguments are on the
call) and what it must emit (the stop bit ``r_t``, the next program and its three integer
arguments). Every call starts from a zero LSTM state (Reed & de Freitas 2016, Algorithm 1), so
calls are independent training sequences.

Semantics (the paper's Algorithm 1 read with its evident intent): the step whose stop bit is
set returns at once and calls nothing, so each call ends with one extra "return" step that
sees the environment after its last sub-call. Calling ``ACT`` changes the environment and
is not a call (no LSTM runs for it).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

ACT = "ACT"
NO_ARGS = (0, 0, 0)


class Environment(Protocol):
    """What an NPI environment offers (addition pad, array, rendered object view)."""

    domain: str
    programs: tuple[str, ...]

    def observe(self) -> np.ndarray: ...

    def act(self, args: tuple[int, int, int]) -> None: ...

    def format_act(self, args: tuple[int, int, int]) -> str: ...


@dataclass
class Step:
    """One NPI step: observation in, (stop, next program, next arguments) out."""

    obs: np.ndarray
    end: bool
    prog: str
    args: tuple[int, int, int]


@dataclass
class Call:
    """One program call: its program, its arguments, its depth and its steps."""

    program: str
    args: tuple[int, int, int]
    depth: int
    steps: list[Step] = field(default_factory=list)


@dataclass
class Trace:
    """All calls of one run, plus the flat list of events ``(depth, program, args)``."""

    domain: str
    calls: list[Call]
    events: list[tuple[int, str, tuple[int, int, int]]]

    def format(self, env: Environment) -> str:
        """The trace as text, one event a line, indented two spaces per call depth."""
        lines = []
        for depth, name, args in self.events:
            text = f"ACT ({env.format_act(args)})" if name == ACT else name
            lines.append("  " * depth + text)
        return "\n".join(lines)

    @property
    def n_steps(self) -> int:
        """Number of NPI steps (LSTM evaluations) a perfect model makes on this run."""
        return sum(len(c.steps) for c in self.calls)


class Tracer:
    """Records the calls that reference programs make in an environment.

    Reference programs are plain functions ``body(tracer, args)``; they call sub-programs with
    :meth:`call` and change the environment with :meth:`act`, exactly as the learned model will.
    """

    def __init__(self, env: Environment, bodies: dict[str, Callable[[Tracer, tuple], None]]):
        self.env = env
        self.bodies = bodies
        self.calls: list[Call] = []
        self.events: list[tuple[int, str, tuple[int, int, int]]] = []
        self._stack: list[Call] = []

    def run(self, program: str, args: tuple[int, int, int] = NO_ARGS) -> Trace:
        """Run ``program`` from the top and return its trace."""
        self._enter(program, args)
        return Trace(self.env.domain, self.calls, self.events)

    def _enter(self, program: str, args: tuple[int, int, int]) -> None:
        call = Call(program, tuple(args), len(self._stack))
        self.calls.append(call)
        self.events.append((len(self._stack), program, tuple(args)))
        self._stack.append(call)
        self.bodies[program](self, tuple(args))
        call.steps.append(Step(self.env.observe(), True, ACT, NO_ARGS))
        self._stack.pop()

    def call(self, program: str, args: tuple[int, int, int] = NO_ARGS) -> None:
        """Call sub-program ``program`` from the current call."""
        self._stack[-1].steps.append(Step(self.env.observe(), False, program, tuple(args)))
        self._enter(program, args)

    def act(self, args: tuple[int, int, int]) -> None:
        """Emit ``ACT(args)`` from the current call: it changes the environment."""
        self._stack[-1].steps.append(Step(self.env.observe(), False, ACT, tuple(args)))
        self.events.append((len(self._stack), ACT, tuple(args)))
        self.env.act(tuple(args))
