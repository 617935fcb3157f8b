"""Segments (ground-truth annotations and segmenters' output) and events.

A :class:`Segment` covers the sample indices ``start <= i < end`` of one demonstration. Segments
of one *track* (an ``entity`` of one ``arm``: position, orientation or hand, or the whole
demonstration when ``entity`` is None) never overlap; tracks are independent.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any

__all__ = ["CONTROL_MODES", "ENTITIES", "Event", "Segment"]

CONTROL_MODES = ("position", "force")
ENTITIES = ("position", "orientation", "hand")


@dataclass(frozen=True)
class Segment:
    """One segment of a demonstration.

    Attributes
    ----------
    start, end : sample indices, ``start`` inclusive, ``end`` exclusive.
    label : the semantic label ("approach bulb") or the primitive id (``"mp3"``, ``3``).
    frame : name of the coordinate frame the segment is expressed in ("world", an object name,
        a declared frame, "none"), or None when unknown.
    control : per task-space axis "position" or "force", or None.
    entity : "position", "orientation", "hand" or None (the whole robot).
    arm : the arm, or None.
    confidence : the segmenter's confidence in ``frame`` in [0, 1], or None.
    target : the primitive's target in ``frame`` (metres / newtons / quaternion), or None.
    """

    start: int
    end: int
    label: str | int
    frame: str | None = None
    control: tuple[str, ...] | None = None
    entity: str | None = None
    arm: str | None = None
    confidence: float | None = None
    target: tuple[float, ...] | None = None

    @property
    def length(self) -> int:
        return self.end - self.start

    @property
    def track(self) -> tuple[str | None, str | None]:
        return (self.entity, self.arm)

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        for key in ("control", "target"):
            if d[key] is not None:
                d[key] = list(d[key])
        return {k: v for k, v in d.items() if v is not None}

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Segment:
        known = {f for f in cls.__dataclass_fields__}
        unknown = set(d) - known
        if unknown:
            raise ValueError(f"unknown segment field(s) {sorted(unknown)}")
        kw = dict(d)
        for key in ("control", "target"):
            if kw.get(key) is not None:
                kw[key] = tuple(kw[key])
        kw["start"] = int(kw["start"])
        kw["end"] = int(kw["end"])
        return cls(**kw)


@dataclass(frozen=True)
class Event:
    """Something that happened at an instant: an arm switch, a contact change, a correction.

    Attributes
    ----------
    time : seconds, on the demonstration's clock.
    kind : e.g. "arm_switch", "contact_on", "contact_off", "correction_start".
    arm : the arm concerned, or None.
    data : further JSON-serialisable details.
    """

    time: float
    kind: str
    arm: str | None = None
    data: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        d: dict[str, Any] = {"time": float(self.time), "kind": self.kind}
        if self.arm is not None:
            d["arm"] = self.arm
        if self.data:
            d["data"] = self.data
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Event:
        unknown = set(d) - {"time", "kind", "arm", "data"}
        if unknown:
            raise ValueError(f"unknown event field(s) {sorted(unknown)}")
        return cls(float(d["time"]), str(d["kind"]), d.get("arm"), dict(d.get("data", {})))
