"""Bubble sort and MAX on an array with three pointers (Reed & de Freitas 2016, Sec. 4.2, 4.5).

The array holds ``n`` digits 0-9. Pointer positions run over 0..n, where position ``n`` is
one past the end and reads as blank (10). Pointers 1 and 2 compare neighbours; pointer 3
counts finished passes. The observation, ``(9,)`` integers, is for each pointer the value under
it (0..10), a start bit (at position 0) and an end bit (at position >= n - 1).

``ACT`` takes ``(action, x, y)``: ``(0, p, 0)`` moves pointer ``p`` (0-based) LEFT, ``(0, p, 1)``
RIGHT; ``(1, p, q)`` swaps the values under pointers ``p`` and ``q``. The programs:

- ``BUBBLESORT``: while pointer 3 is not at the end: ``BUBBLE``, ``RESET``;
- ``BUBBLE``: pointer 2 RIGHT, then ``BSTEP`` while pointer 2 is on the array;
- ``BSTEP``: ``COMPSWAP``, ``RSHIFT``;
- ``COMPSWAP``: swap the values under pointers 1 and 2 if the first is larger;
- ``RSHIFT`` / ``LSHIFT``: move pointers 1 and 2 RIGHT / LEFT;
- ``RESET``: ``LSHIFT`` while pointer 1 is not at the start, pointer 2 LEFT, pointer 3 RIGHT;
- ``RJMP`` (learned later with a frozen core): pointer 2 RIGHT, then ``RSHIFT`` while pointer 1
  is not at the end;
- ``MAX``: ``BUBBLESORT``, pointer 3 LEFT, then ``RJMP``; the maximum is then under pointer 1.

The paper does not spell out where ``RESET`` leaves pointer 2; it is put back on pointer 1
here, so every ``BUBBLE`` starts from the same configuration.

A frozen core reuses a sub-program reliably only in the observation contexts it was learned
in, and ``RSHIFT`` is learned only inside ``BSTEP``: pointer 2 on pointer 1's right neighbour,
pointer 3 before the end. ``BUBBLESORT`` leaves pointer 2 on pointer 1 and pointer 3 at the
end, so ``MAX`` puts pointer 3 back one cell and ``RJMP`` first moves pointer 2 right; every
``RSHIFT`` of a MAX run then sees what it saw in the sort's last pass. Out of those contexts a
frozen ``RSHIFT`` stopped after its first move: with both pointers on one cell in about half
of the MAX runs, with pointer 3 at the end on 5% of its calls (digits 2 and 5 under the
pointers), which failed 5-25% of the MAX runs of 10-20 digits. ``ACT(PTR 3 LEFT)``,
``(0, 2, 0)``, is an argument combination the sort core never emits; it is learned in
``MAX``, between two calls whose arguments ``(0, 0, 0)`` differ from it only in the second
one. Inside ``RJMP``, next to ``PTR 2 RIGHT`` ``(0, 1, 1)``, the frozen argument head mixed
up the third argument of the two (4-9% of RJMP's steps wrong after 8-12 minutes).
"""

from __future__ import annotations

import numpy as np

from lfdkit.programs.npi.errors import NPIError
from lfdkit.programs.npi.trace import NO_ARGS, Trace, Tracer

BLANK = 10
MOVE, SWAP = 0, 1
LEFT, RIGHT = 0, 1


class ArrayEnv:
    """An array of digits and three pointers; ``observe()`` -> (9,) integers."""

    domain = "array"
    programs = ("BUBBLESORT", "BUBBLE", "RESET", "BSTEP", "COMPSWAP", "LSHIFT", "RSHIFT")
    new_programs = ("RJMP", "MAX")
    obs_sizes = (11, 2, 2) * 3
    top = "BUBBLESORT"

    def __init__(self, values):
        values = [int(v) for v in values]
        if not values or any(not 0 <= v <= 9 for v in values):
            raise NPIError(f"the array must hold at least one digit 0-9, got {values}")
        self.initial = list(values)
        self.a = np.array(values + [BLANK], dtype=np.int64)
        self.n = len(values)
        self.ptr = np.zeros(3, dtype=np.int64)

    def observe(self) -> np.ndarray:
        """(value, at_start, at_end) for pointers 1, 2, 3 -> (9,) int64."""
        out = np.empty(9, dtype=np.int64)
        out[0::3] = self.a[self.ptr]
        out[1::3] = self.ptr == 0
        out[2::3] = self.ptr >= self.n - 1
        return out

    def act(self, args: tuple[int, int, int]) -> None:
        """Apply ``ACT(action, x, y)``; an out-of-range request does nothing."""
        action, x, y = (int(v) for v in args)
        if action == MOVE and 0 <= x < 3 and y in (LEFT, RIGHT):
            self.ptr[x] = min(max(self.ptr[x] + (1 if y == RIGHT else -1), 0), self.n)
        elif action == SWAP and 0 <= x < 3 and 0 <= y < 3:
            i, j = self.ptr[x], self.ptr[y]
            if i < self.n and j < self.n:
                self.a[i], self.a[j] = self.a[j], self.a[i]

    def format_act(self, args: tuple[int, int, int]) -> str:
        action, x, y = args
        if action == MOVE:
            return f"PTR {x + 1} {'LEFT' if y == LEFT else 'RIGHT'}"
        if action == SWAP:
            return f"SWAP {x + 1} {y + 1}"
        return f"? {action} {x} {y}"

    def values(self) -> list[int]:
        return [int(v) for v in self.a[: self.n]]

    def sorted_ok(self) -> bool:
        """Whether the array now holds its initial values in ascending order."""
        return self.values() == sorted(self.initial)

    def max_ok(self) -> bool:
        """Whether the array is sorted and pointer 1 shows the maximum (the MAX task)."""
        return self.sorted_ok() and int(self.a[self.ptr[0]]) == max(self.initial)


def _at_end(env: ArrayEnv, p: int) -> bool:
    return env.ptr[p] >= env.n - 1


def _bubblesort(t: Tracer, args: tuple) -> None:
    while not _at_end(t.env, 2):
        t.call("BUBBLE")
        t.call("RESET")


def _bubble(t: Tracer, args: tuple) -> None:
    t.act((MOVE, 1, RIGHT))
    while t.env.ptr[1] < t.env.n:
        t.call("BSTEP")


def _bstep(t: Tracer, args: tuple) -> None:
    t.call("COMPSWAP")
    t.call("RSHIFT")


def _compswap(t: Tracer, args: tuple) -> None:
    env = t.env
    if env.a[env.ptr[0]] > env.a[env.ptr[1]]:
        t.act((SWAP, 0, 1))


def _shift(direction: int):
    def body(t: Tracer, args: tuple) -> None:
        t.act((MOVE, 0, direction))
        t.act((MOVE, 1, direction))
    return body


def _reset(t: Tracer, args: tuple) -> None:
    while t.env.ptr[0] > 0:
        t.call("LSHIFT")
    t.act((MOVE, 1, LEFT))
    t.act((MOVE, 2, RIGHT))


def _rjmp(t: Tracer, args: tuple) -> None:
    t.act((MOVE, 1, RIGHT))
    while not _at_end(t.env, 0):
        t.call("RSHIFT")


def _max(t: Tracer, args: tuple) -> None:
    t.call("BUBBLESORT")
    t.act((MOVE, 2, LEFT))
    t.call("RJMP")


BODIES = {"BUBBLESORT": _bubblesort, "BUBBLE": _bubble, "RESET": _reset, "BSTEP": _bstep,
          "COMPSWAP": _compswap, "LSHIFT": _shift(LEFT), "RSHIFT": _shift(RIGHT),
          "RJMP": _rjmp, "MAX": _max}


def sort_trace(values) -> Trace:
    """The reference trace of ``BUBBLESORT`` on ``values`` (digits 0-9)."""
    return Tracer(ArrayEnv(values), BODIES).run("BUBBLESORT", NO_ARGS)


def max_trace(values) -> Trace:
    """The reference trace of ``MAX`` (``BUBBLESORT``, pointer 3 LEFT, ``RJMP``) on ``values``."""
    return Tracer(ArrayEnv(values), BODIES).run("MAX", NO_ARGS)


def sample_array(rng: np.random.Generator, length: int) -> list[int]:
    """``length`` random digits."""
    return [int(v) for v in rng.integers(0, 10, size=length)]
