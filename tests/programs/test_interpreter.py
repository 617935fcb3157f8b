"""Algorithm 1: returning on r > alpha, ACT changing the environment, the limits."""

import pytest

from lfdkit.programs.npi.addition import AdditionEnv
from lfdkit.programs.npi.errors import DepthLimitError, NPIError, StepLimitError
from lfdkit.programs.npi.interpreter import run_program

from .scripted import FixedCore

PROGRAMS = ["ACT", "addition/ADD", "addition/ADD1", "addition/CARRY", "addition/LSHIFT",
            "addition/RSHIFT"]


def test_returns_when_r_exceeds_alpha():
    core = FixedCore(PROGRAMS, r=0.6, nxt="ACT", args=(0, 3, 7))
    env = AdditionEnv(1, 2)
    result = run_program(core, env, "ADD", alpha=0.5)
    assert result.steps == 1
    assert env.result() is None  # the stopping step called nothing


def test_does_not_return_at_or_below_alpha():
    core = FixedCore(PROGRAMS, r=0.5, nxt="ACT", args=(0, 3, 7))
    env = AdditionEnv(1, 2)
    with pytest.raises(StepLimitError, match="within 25 NPI steps"):
        run_program(core, env, "ADD", alpha=0.5, max_steps=25)
    assert env.result() == 7  # ACT changed the environment


def test_depth_limit_is_a_clear_error():
    core = FixedCore(PROGRAMS, r=0.0, nxt="addition/ADD1")
    with pytest.raises(DepthLimitError, match=r"call depth limit 4 reached: ADD > ADD1 > ADD1"):
        run_program(core, AdditionEnv(1, 2), "ADD", max_depth=4)
    assert core.steps == 4


def test_unknown_program():
    core = FixedCore(PROGRAMS, r=1.0, nxt="ACT")
    with pytest.raises(NPIError, match="not in the model's program table"):
        run_program(core, AdditionEnv(1, 2), "MULTIPLY")
