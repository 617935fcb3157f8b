"""An ordered collection of demonstrations sharing one schema."""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator
from typing import overload

import numpy as np

from lfdkit.data.demonstration import Demonstration
from lfdkit.data.errors import DemoError

__all__ = ["DemoSet"]


class DemoSet:
    """Demonstrations of one task family: same arms, same objects, same channel widths.

    Indexing with an int gives a :class:`Demonstration`; with a slice or a list of ints, a
    :class:`DemoSet`. Iteration is in order.
    """

    def __init__(self, demos: Iterable[Demonstration] = ()) -> None:
        self._demos: list[Demonstration] = []
        for d in demos:
            self.append(d)

    def append(self, demo: Demonstration) -> None:
        if not isinstance(demo, Demonstration):
            raise TypeError(f"expected a Demonstration, got {type(demo).__name__}")
        if self._demos and demo.schema() != self._demos[0].schema():
            ref = dict(self._demos[0].schema())
            got = dict(demo.schema())
            missing = sorted(set(ref) - set(got))
            extra = sorted(set(got) - set(ref))
            widths = sorted(k for k in set(ref) & set(got) if ref[k] != got[k])
            raise DemoError(
                "schema differs from the set's first demo "
                f"(missing {missing}, extra {extra}, other widths {widths})",
                demo=demo.name or f"#{len(self._demos)}")
        self._demos.append(demo)

    def __len__(self) -> int:
        return len(self._demos)

    def __iter__(self) -> Iterator[Demonstration]:
        return iter(self._demos)

    @overload
    def __getitem__(self, key: int) -> Demonstration: ...
    @overload
    def __getitem__(self, key: slice | list[int]) -> DemoSet: ...

    def __getitem__(self, key):
        if isinstance(key, int | np.integer):
            return self._demos[int(key)]
        if isinstance(key, slice):
            return DemoSet(self._demos[key])
        return DemoSet(self._demos[int(i)] for i in key)

    def __repr__(self) -> str:
        return f"DemoSet({len(self)} demos, tasks={self.tasks}, arms={self.arms})"

    @property
    def tasks(self) -> list[str]:
        return sorted({d.task for d in self._demos if d.task is not None})

    @property
    def arms(self) -> list[str]:
        return self._demos[0].arms if self._demos else []

    @property
    def objects(self) -> list[str]:
        return self._demos[0].objects if self._demos else []

    def select(
        self,
        predicate: Callable[[Demonstration], bool] | None = None,
        *,
        task: str | None = None,
        source: str | None = None,
    ) -> DemoSet:
        """The demos that match every given condition, in order."""
        def keep(d: Demonstration) -> bool:
            return ((task is None or d.task == task)
                    and (source is None or d.source == source)
                    and (predicate is None or predicate(d)))
        return DemoSet(d for d in self._demos if keep(d))

    def split(self, test: float | int = 0.2, *, random_state: int | None = 0
              ) -> tuple[DemoSet, DemoSet]:
        """Random split into (train, test); ``test`` is a fraction in (0, 1) or a count."""
        n = len(self)
        n_test = int(round(test * n)) if isinstance(test, float) else int(test)
        if not 0 <= n_test <= n:
            raise ValueError(f"cannot put {n_test} of {n} demos in the test set")
        order = np.random.default_rng(random_state).permutation(n)
        test_idx = sorted(order[:n_test].tolist())
        train_idx = sorted(order[n_test:].tolist())
        return self[train_idx], self[test_idx]

    def validate(self, file: str | None = None) -> DemoSet:
        for d in self._demos:
            d.validate(file=file)
        return self
