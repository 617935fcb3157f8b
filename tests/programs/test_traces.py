"""Trace generators: the paper's Figure 3, and every trace solving its problem."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from lfdkit.programs.npi.addition import AdditionEnv, addition_trace
from lfdkit.programs.npi.interpreter import run_program
from lfdkit.programs.npi.sort import ArrayEnv, max_trace, sort_trace
from lfdkit.programs.npi.tasks import DOMAINS, TASKS
from lfdkit.programs.npi.trace import ACT

from .scripted import TraceCore

LSHIFT = ["  LSHIFT"] + [f"    ACT (PTR {r} LEFT)" for r in ("INP1", "INP2", "CARRY", "OUT")]
CARRY = ["    CARRY", "      ACT (PTR CARRY LEFT)", "      ACT (WRITE CARRY 1)",
         "      ACT (PTR CARRY RIGHT)"]
# Reed & de Freitas 2016, Figure 3: 96 + 125 = 221, written column by column from the right.
FIGURE_3 = (["ADD", "  ADD1", "    ACT (WRITE OUT 1)"] + CARRY + LSHIFT
            + ["  ADD1", "    ACT (WRITE OUT 2)"] + CARRY + LSHIFT
            + ["  ADD1", "    ACT (WRITE OUT 2)"] + LSHIFT)


def programs_of(domain):
    return [ACT] + [f"{domain}/{p}" for p in DOMAINS[domain].programs
                    + getattr(DOMAINS[domain], "new_programs", ())]


def test_figure_3_trace():
    assert addition_trace(96, 125).format(AdditionEnv(96, 125)).splitlines() == FIGURE_3


def test_figure_3_env_answer():
    env = AdditionEnv(96, 125)
    replay_acts(addition_trace(96, 125), env)
    assert env.result() == 221


def replay_acts(trace, env):
    for _, name, args in trace.events:
        if name == ACT:
            env.act(args)


def replay_through_interpreter(trace, env, domain, top):
    core = TraceCore(trace, programs_of(domain))
    result = run_program(core, env, top, record=True)
    assert result.events == trace.events
    assert core.mismatches == 0
    assert core.next_call == len(trace.calls)
    assert result.steps == trace.n_steps
    return env


@settings(max_examples=60, deadline=None, derandomize=True)
@given(st.integers(0, 10**30), st.integers(0, 10**30))
def test_addition_traces_add(a, b):
    trace = addition_trace(a, b)
    env = AdditionEnv(a, b)
    replay_acts(trace, env)
    assert env.result() == a + b
    env = replay_through_interpreter(trace, AdditionEnv(a, b), "addition", "ADD")
    assert env.result() == a + b


@settings(max_examples=40, deadline=None, derandomize=True)
@given(st.lists(st.integers(0, 9), min_size=1, max_size=14))
def test_sort_and_max_traces(values):
    env = ArrayEnv(values)
    replay_acts(sort_trace(values), env)
    assert env.values() == sorted(values)
    env = replay_through_interpreter(sort_trace(values), ArrayEnv(values), "array",
                                     "BUBBLESORT")
    assert env.sorted_ok()
    env = replay_through_interpreter(max_trace(values), ArrayEnv(values), "array", "MAX")
    assert env.max_ok()


def test_calls_end_with_a_return_step():
    for trace in (addition_trace(57, 8), sort_trace([3, 1, 2])):
        for call in trace.calls:
            assert call.steps[-1].end
            assert not any(s.end for s in call.steps[:-1])


def test_sampled_problems_have_the_asked_length():
    rng = np.random.default_rng(0)
    for n in (1, 5, 19, 40):
        a, b = TASKS["addition"].sample(rng, n)
        assert max(len(str(a)), len(str(b))) == n
    assert len(TASKS["sort"].sample(rng, 7)) == 7


def test_wrong_answer_is_detected():
    env = AdditionEnv(5, 6)
    env.act((0, 3, 1))  # WRITE OUT 1: only the last digit of 11
    assert env.result() == 1 and not env.correct()
    env = ArrayEnv([2, 1])
    assert not env.sorted_ok()


@settings(max_examples=20, deadline=None, derandomize=True)
@given(st.lists(st.integers(0, 9), min_size=2, max_size=12))
def test_rshift_always_starts_with_pointer_2_right_of_pointer_1(values):
    """MAX reuses RSHIFT only in the configurations BSTEP taught it (the frozen core):
    pointer 2 on pointer 1's right neighbour, pointer 3 off the end."""
    env = ArrayEnv(values)
    jumps = None
    for _, name, args in max_trace(values).events:
        if name == "RSHIFT":
            assert env.ptr[1] == env.ptr[0] + 1
            assert env.ptr[2] < env.n - 1 and not env.observe()[8]
            jumps = None if jumps is None else jumps + 1
        if name == "RJMP":
            jumps = 0
        if name == ACT:
            env.act(args)
    assert jumps == len(values) - 1  # RJMP's own shifts, after the sort's


def test_max_trace_puts_pointer_3_back_before_rjmp():
    top = [(name, args) for depth, name, args in max_trace([3, 1, 2]).events if depth == 1]
    assert top == [("BUBBLESORT", (0, 0, 0)), (ACT, (0, 2, 0)), ("RJMP", (0, 0, 0))]
