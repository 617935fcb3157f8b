"""Multi-digit addition on a scratch pad (Reed & de Freitas 2016, Sec. 4.1, Fig. 3).

The pad has four rows, ``INP1``, ``INP2``, ``CARRY`` and ``OUT``, and one pointer per row.
Columns are numbered from the right (column 0 holds the least significant digits); every
pointer starts at column 0 and ``LEFT`` moves it to the next more significant column. Cells
hold a digit 0-9 or the blank symbol (10). The observation is the symbol under each pointer,
``(4,)`` integers in 0..10.

``ACT`` takes three integers ``(action, row, value)``: ``(0, row, d)`` is WRITE digit ``d`` into
``row`` under its pointer, ``(1, row, 0)`` moves the row's pointer LEFT and ``(1, row, 1)``
RIGHT. The programs:

- ``ADD``: while some input or carry digit is under the pointers: ``ADD1``, ``LSHIFT``;
- ``ADD1``: write (inp1 + inp2 + carry) mod 10 into OUT; if the sum is >= 10, ``CARRY``;
- ``CARRY``: carry pointer LEFT, write 1, carry pointer RIGHT;
- ``LSHIFT`` / ``RSHIFT``: move all four pointers LEFT / RIGHT (``RSHIFT`` is in the program
  set as in the paper, but no addition trace calls it).

>>> print(addition_trace(96, 125).format(AdditionEnv(96, 125)).splitlines()[:4])
['ADD', '  ADD1', '    ACT (WRITE OUT 1)', '    CARRY']
"""

from __future__ import annotations

import numpy as np

from lfdkit.programs.npi.errors import NPIError
from lfdkit.programs.npi.trace import NO_ARGS, Trace, Tracer

BLANK = 10
ROWS = ("INP1", "INP2", "CARRY", "OUT")
INP1, INP2, CARRY_ROW, OUT = range(4)
WRITE, PTR = 0, 1
LEFT, RIGHT = 0, 1


class AdditionEnv:
    """The scratch pad holding ``a + b``; ``observe()`` -> (4,) symbols under the pointers."""

    domain = "addition"
    programs = ("ADD", "ADD1", "CARRY", "LSHIFT", "RSHIFT")
    obs_sizes = (11, 11, 11, 11)
    top = "ADD"

    def __init__(self, a: int, b: int):
        if a < 0 or b < 0:
            raise NPIError(f"addition works on non-negative integers, got {a} and {b}")
        self.a, self.b = int(a), int(b)
        width = max(len(str(a)), len(str(b))) + 2
        self.pad = np.full((4, width), BLANK, dtype=np.int64)
        for row, value in ((INP1, a), (INP2, b)):
            digits = [int(c) for c in reversed(str(value))]
            self.pad[row, : len(digits)] = digits
        self.ptr = np.zeros(4, dtype=np.int64)

    def observe(self) -> np.ndarray:
        """Symbols under the four pointers, (4,) int64 in 0..10 (10 = blank)."""
        return self.pad[np.arange(4), self.ptr]

    def act(self, args: tuple[int, int, int]) -> None:
        """Apply ``ACT(action, row, value)``; an out-of-range request does nothing."""
        action, row, value = (int(x) for x in args)
        if not 0 <= row < 4:
            return
        if action == WRITE and 0 <= value <= 9:
            self.pad[row, self.ptr[row]] = value
        elif action == PTR and value in (LEFT, RIGHT):
            step = 1 if value == LEFT else -1
            new = self.ptr[row] + step
            if new >= self.pad.shape[1]:
                self.pad = np.concatenate(
                    [self.pad, np.full((4, self.pad.shape[1]), BLANK, dtype=np.int64)], axis=1)
            self.ptr[row] = max(new, 0)

    def format_act(self, args: tuple[int, int, int]) -> str:
        action, row, value = args
        row_name = ROWS[row] if 0 <= row < 4 else str(row)
        if action == WRITE:
            return f"WRITE {row_name} {value}"
        if action == PTR:
            return f"PTR {row_name} {'LEFT' if value == LEFT else 'RIGHT'}"
        return f"? {action} {row} {value}"

    def result(self) -> int | None:
        """The number in the OUT row (None when a blank sits between digits)."""
        digits = [int(d) for d in self.pad[OUT]]
        while digits and digits[-1] == BLANK:
            digits.pop()
        if not digits or BLANK in digits:
            return None
        return int("".join(str(d) for d in reversed(digits)))

    def correct(self) -> bool:
        """Whether OUT holds ``a + b``."""
        return self.result() == self.a + self.b


def _add(t: Tracer, args: tuple) -> None:
    while True:
        i1, i2, c, _ = t.env.observe()
        if i1 == BLANK and i2 == BLANK and c == BLANK:
            return
        t.call("ADD1")
        t.call("LSHIFT")


def _add1(t: Tracer, args: tuple) -> None:
    i1, i2, c, _ = (0 if v == BLANK else int(v) for v in t.env.observe())
    total = i1 + i2 + c
    t.act((WRITE, OUT, total % 10))
    if total >= 10:
        t.call("CARRY")


def _carry(t: Tracer, args: tuple) -> None:
    t.act((PTR, CARRY_ROW, LEFT))
    t.act((WRITE, CARRY_ROW, 1))
    t.act((PTR, CARRY_ROW, RIGHT))


def _shift(direction: int):
    def body(t: Tracer, args: tuple) -> None:
        for row in range(4):
            t.act((PTR, row, direction))
    return body


BODIES = {"ADD": _add, "ADD1": _add1, "CARRY": _carry, "LSHIFT": _shift(LEFT),
          "RSHIFT": _shift(RIGHT)}


def addition_trace(a: int, b: int) -> Trace:
    """The reference trace of ``ADD`` on ``a + b`` (the paper's Figure 3 for 96 + 125)."""
    return Tracer(AdditionEnv(a, b), BODIES).run("ADD", NO_ARGS)


def sample_problem(rng: np.random.Generator, n_digits: int) -> tuple[int, int]:
    """Two random integers, the longer of which has exactly ``n_digits`` digits."""
    def number(n: int) -> int:
        if n == 1:
            return int(rng.integers(0, 10))
        return int(rng.integers(1, 10)) * 10 ** (n - 1) + int(rng.integers(0, 10 ** (n - 1)))

    def big(n: int) -> int:  # exact for any n (numpy integers stop at 19 digits)
        head = str(int(rng.integers(1, 10))) if n > 1 else ""
        tail = "".join(str(d) for d in rng.integers(0, 10, size=n - 1 if n > 1 else 1))
        return int(head + tail)

    make = number if n_digits < 18 else big
    other = int(rng.integers(1, n_digits + 1))
    pair = (make(n_digits), make(other))
    return pair if rng.random() < 0.5 else pair[::-1]
