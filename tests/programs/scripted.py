"""Scripted stand-ins for the NPI core, for testing the interpreter without learning."""

from __future__ import annotations

import numpy as np

from lfdkit.programs.npi.trace import ACT, Trace


class _Config:
    def __init__(self, programs):
        self.programs = programs


class TraceCore:
    """Replays a reference trace through the interpreter, checking every observation.

    Calls are taken in trace order as the interpreter opens frames (depth first), so a
    faithful interpreter reproduces the trace exactly.
    """

    def __init__(self, trace: Trace, programs: list[str]):
        self.trace = trace
        self.config = _Config(programs)
        self.next_call = 0
        self.mismatches = 0

    def zero_state(self):
        state = {"call": self.trace.calls[self.next_call], "t": 0}
        self.next_call += 1
        return state

    def step(self, domain, prog, args, obs, state):
        call = state["call"]
        assert self.config.programs[prog].split("/")[-1] == call.program
        assert tuple(args) == call.args
        step = call.steps[state["t"]]
        state["t"] += 1
        self.mismatches += int(not np.array_equal(obs, step.obs))
        if step.end:
            return 1.0, 0, (0, 0, 0)
        name = ACT if step.prog == ACT else f"{domain}/{step.prog}"
        return 0.0, self.config.programs.index(name), step.args


class FixedCore:
    """Always emits the same (r, next program, args)."""

    def __init__(self, programs, r, nxt, args=(0, 0, 0)):
        self.config = _Config(programs)
        self.out = (r, programs.index(nxt), args)
        self.steps = 0

    def zero_state(self):
        return None

    def step(self, domain, prog, args, obs, state):
        self.steps += 1
        return self.out
