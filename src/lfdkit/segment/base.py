"""The segmenter interface, the :class:`Segmentation` result, and the registry.

A segmenter follows the scikit-learn contract: the constructor stores keyword parameters only,
``fit(demos) -> self`` learns (attributes ending in ``_``), ``segment(demo) -> list[Segment]``
applies, ``fit_segment(demos) -> Segmentation`` does both. ``demos`` is a list (or
:class:`~lfdkit.data.DemoSet`) of variable-length demonstrations, never a concatenated array.
"""

from __future__ import annotations

import importlib
import json
import os
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

from lfdkit.data.demonstration import Demonstration
from lfdkit.data.segment import Segment
from lfdkit.errors import LfdkitError

__all__ = ["Segmentation", "Segmenter", "get_segmenter", "register_segmenter", "segmenters"]

SEGMENTATION_SCHEMA = 1


@dataclass
class Segmentation:
    """Per demo, its ordered segments, plus what the method reports (K, BIC curve, ...).

    Attributes
    ----------
    method : the segmenter's registry name.
    demos : the demos' names, in order.
    segments : ``segments[i]`` is the list of segments of ``demos[i]``, ordered by start.
    info : JSON-serialisable details (chosen K, BIC curve, log-likelihood, parameters).
    """

    method: str
    demos: list[str]
    segments: list[list[Segment]]
    info: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if len(self.demos) != len(self.segments):
            raise ValueError(f"{len(self.demos)} demo names for {len(self.segments)} segment lists")

    def __len__(self) -> int:
        return len(self.demos)

    def __getitem__(self, key: int | str) -> list[Segment]:
        if isinstance(key, str):
            return self.segments[self.demos.index(key)]
        return self.segments[key]

    def labels(self) -> list[str | int]:
        """Every distinct label, in order of first appearance."""
        seen: dict[str | int, None] = {}
        for segs in self.segments:
            for s in segs:
                seen.setdefault(s.label, None)
        return list(seen)

    def write_to(self, store: Any, name: str | None = None) -> None:
        """Store each demo's segments in ``store`` (a :class:`~lfdkit.data.DemoStore`) as the
        annotation set ``name`` (default: the method), each demo atomically; the ground truth
        is never overwritten."""
        for demo, segs in zip(self.demos, self.segments, strict=True):
            store.write_annotations(demo, name or self.method, segs)

    def to_dict(self) -> dict[str, Any]:
        return {"lfdkit_segmentation": SEGMENTATION_SCHEMA, "method": self.method,
                "demos": list(self.demos),
                "segments": [[s.to_dict() for s in segs] for segs in self.segments],
                "info": self.info}

    @classmethod
    def from_dict(cls, d: dict[str, Any], *, source: str = "<dict>") -> Segmentation:
        schema = d.get("lfdkit_segmentation")
        if schema is None:
            raise LfdkitError(f"{source}: not an lfdkit segmentation (no 'lfdkit_segmentation')")
        if int(schema) > SEGMENTATION_SCHEMA:
            raise LfdkitError(f"{source}: segmentation schema {schema} is newer than supported "
                              f"({SEGMENTATION_SCHEMA}); upgrade lfdkit")
        try:
            return cls(str(d["method"]), [str(n) for n in d["demos"]],
                       [[Segment.from_dict(s) for s in segs] for segs in d["segments"]],
                       dict(d.get("info", {})))
        except (KeyError, TypeError, ValueError) as err:
            raise LfdkitError(f"{source}: malformed segmentation ({err})") from None

    def save(self, path: str | os.PathLike) -> None:
        tmp = f"{os.fspath(path)}.tmp{os.getpid()}"
        with open(tmp, "w") as fh:
            json.dump(self.to_dict(), fh, indent=1)
        os.replace(tmp, path)

    @classmethod
    def load(cls, path: str | os.PathLike) -> Segmentation:
        try:
            with open(path) as fh:
                d = json.load(fh)
        except (OSError, ValueError) as err:
            raise LfdkitError(f"{os.fspath(path)}: cannot read segmentation ({err})") from None
        return cls.from_dict(d, source=os.fspath(path))


class Segmenter:
    """Base of all segmenters. Subclasses implement ``fit`` and ``segment``."""

    name: str = "segmenter"

    def fit(self, demos: Sequence[Demonstration]) -> Segmenter:
        raise NotImplementedError

    def segment(self, demo: Demonstration) -> list[Segment]:
        raise NotImplementedError

    def fit_segment(self, demos: Iterable[Demonstration]) -> Segmentation:
        demos = list(demos)
        self.fit(demos)
        names = [d.name or f"demo_{i}" for i, d in enumerate(demos)]
        return Segmentation(self.name, names, [self.segment(d) for d in demos],
                            self.info() if hasattr(self, "info") else {})

    def get_params(self) -> dict[str, Any]:
        import inspect

        sig = inspect.signature(type(self).__init__)
        return {p: getattr(self, p) for p in sig.parameters if p != "self"}


_REGISTRY: dict[str, str] = {
    # name -> "module:Class"; modules are imported on first use.
}


def register_segmenter(name: str, target: str | None = None) -> Callable[[type], type]:
    """Register a segmenter class under ``name`` (as a decorator), or a lazy ``module:Class``."""
    if target is not None:
        _REGISTRY[name] = target
        return lambda cls: cls

    def deco(cls: type) -> type:
        _REGISTRY[name] = f"{cls.__module__}:{cls.__qualname__}"
        cls.name = name
        return cls

    return deco


def segmenters() -> list[str]:
    """Names of the registered segmenters."""
    _load_builtin()
    return sorted(_REGISTRY)


def _load_builtin() -> None:
    import pkgutil

    import lfdkit.segment as pkg

    for mod in pkgutil.iter_modules(pkg.__path__):
        if not mod.name.startswith("_") and mod.name not in ("base", "metrics"):
            importlib.import_module(f"lfdkit.segment.{mod.name}")


def get_segmenter(name: str, **params: Any) -> Segmenter:
    """A segmenter by registry name, constructed with ``params``."""
    if name not in _REGISTRY:
        _load_builtin()
    if name not in _REGISTRY:
        raise LfdkitError(f"unknown segmentation method {name!r}; known: {sorted(_REGISTRY)}")
    module, cls = _REGISTRY[name].split(":")
    return getattr(importlib.import_module(module), cls)(**params)
