"""Inference by the paper's Algorithm 1, with an explicit call stack.

Each frame of the stack is one call: its program, its arguments and its own LSTM state, which
starts at zero. At every step the top frame's core reads the environment and emits
``(r, k, a')``. If ``r > alpha`` the call returns (the frame is popped, nothing is called);
otherwise the program ``i' = argmax_j M_key[j] . k`` runs: ``ACT`` changes the environment
(``f_env``), any other program pushes a new frame. The paper's pseudo-code tests ``r`` at the
top of its loop, which would still run the sub-program chosen at the stopping step; we return
first, so a call can stop on what its last sub-call left behind (the evident intent: ADD must
see the blank column after its last LSHIFT to know it is done).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from lfdkit.programs.npi.errors import DepthLimitError, NPIError, StepLimitError
from lfdkit.programs.npi.trace import ACT, NO_ARGS


@dataclass
class RunResult:
    """What a run did: its NPI steps and the events ``(depth, program, args)`` it emitted."""

    steps: int
    events: list = field(default_factory=list)


def run_program(core, env, program: str, args=NO_ARGS, *, alpha: float = 0.5,
                max_depth: int = 10, max_steps: int = 1_000_000,
                record: bool = False) -> RunResult:
    """Run ``program`` (a name of ``env``'s domain, unqualified or qualified) in ``env``.

    ``core`` is anything with ``config``, ``zero_state()`` and ``step(domain, prog, args, obs,
    state) -> (r, next_prog, next_args)``, e.g. :class:`~lfdkit.programs.npi.model.NumpyCore`.
    Raises :class:`DepthLimitError` when a call would nest deeper than ``max_depth`` and
    :class:`StepLimitError` after ``max_steps`` steps. BLAS runs single-threaded meanwhile
    (the matrices are small; threads only fight over the cores).
    """
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1, user_api="blas"):
        return _run(core, env, program, args, alpha, max_depth, max_steps, record)


def _run(core, env, program, args, alpha, max_depth, max_steps, record) -> RunResult:
    names = core.config.programs
    domain = env.domain
    qualified = program if "/" in program else f"{domain}/{program}"
    if qualified not in names:
        raise NPIError(f"program {program!r} is not in the model's program table "
                       f"({', '.join(n for n in names if n.startswith(domain + '/'))})")
    act = names.index(ACT)
    stack = [(names.index(qualified), tuple(args), core.zero_state())]
    result = RunResult(0)
    if record:
        result.events.append((0, qualified.split("/", 1)[1], tuple(args)))
    while stack:
        if result.steps >= max_steps:
            raise StepLimitError(f"{program} did not finish within {max_steps} NPI steps "
                                 f"(call depth {len(stack)}, in {names[stack[-1][0]]})")
        prog, call_args, state = stack[-1]
        r, nxt, nxt_args = core.step(domain, prog, call_args, env.observe(), state)
        result.steps += 1
        if r > alpha:
            stack.pop()
            continue
        if record:
            name = ACT if nxt == act else names[nxt].split("/", 1)[1]
            result.events.append((len(stack), name, nxt_args))
        if nxt == act:
            env.act(nxt_args)
        elif len(stack) >= max_depth:
            chain = " > ".join(names[f[0]].split("/", 1)[-1] for f in stack)
            raise DepthLimitError(f"call depth limit {max_depth} reached: {chain} > "
                                  f"{names[nxt].split('/', 1)[-1]}")
        else:
            stack.append((nxt, nxt_args, core.zero_state()))
    return result
