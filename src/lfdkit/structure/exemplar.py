"""Exemplars: one demonstrated segment as the FSA and ASM of Niekum et al. (2013) use it.

An :class:`Exemplar` is a segment of one demonstration (BP-AR-HMM segmentation, Sec. IV-A)
together with everything structure learning and replay need of it: its motion category
(``label``), arm and coordinate frame, its end-effector and gripper trajectory, the pose of its
frame at its end (so that its goal's 6-DOF offset from the frame can be carried into a new
scene, Sec. IV-C) and the observations at its first and last samples (the transition
classifiers' data, Sec. IV-B).

Observation feature vector
--------------------------
:func:`observation_features` (one observation) and :func:`demo_features` (every sample of a
demonstration) produce the same vector, used at learning and at replay time::

    for arm in arms (in the order given):      x, y, z, c * R (9, row-major)   ee_pose/<arm>
                                               g * opening                     gripper/<arm>
    for name in objects (in the order given):  x, y, z, c * R (9, row-major)   objects/<name>

so ``d = 13 len(arms) + 12 len(objects)`` (:func:`feature_width`); positions in metres (world
frame), ``R`` the pose's rotation matrix, ``c =`` :data:`ROTATION_SCALE` (0.1 m) and
``g =`` :data:`GRIPPER_SCALE` (0.1 m). The rotation enters as its matrix, not its quaternion:
``q`` and ``-q`` are one rotation, and no choice of sign is continuous everywhere (a gripper
pointing down has ``qw ~ 0``, where "``qw >= 0``" flips with noise). The scales make the
Euclidean distance of the nearest-neighbour choices compare like with like: 1 cm of position,
about 4 degrees of rotation (``|dR|_F = 2 sqrt(2) sin(theta / 2)``) and 10 % of the gripper's
opening each count about 1 cm. A missing gripper channel reads as 1 (open).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from lfdkit.data import transforms as tf
from lfdkit.data.demonstration import Demonstration
from lfdkit.data.segment import Segment
from lfdkit.errors import LfdkitError

__all__ = ["FORCE_THRESHOLD", "GRIPPER_SCALE", "ROTATION_SCALE", "UNSHIFTED_FRAMES", "Exemplar",
           "PUSHES", "StructureError", "category_pushes", "contact_force", "final_rest",
           "push_onset",
           "demo_features", "exemplars_from_demos", "feature_names", "feature_width",
           "check_gripper_weight", "observation_features", "weigh_grippers"]

UNSHIFTED_FRAMES = ("none", "torso", "world")
"""Frames whose goals replay unshifted, in world coordinates (the torso does not move)."""
ROTATION_SCALE = 0.1
"""Metres per unit of rotation-matrix entry in the observation features."""
GRIPPER_SCALE = 0.1
"""Metres per unit of gripper opening in the observation features."""


class StructureError(LfdkitError, ValueError):
    """A malformed structure dict or bad input to a structure learner; ``field`` names the part
    (``"nodes[3].label"``), relative to the structure dict."""

    def __init__(self, field: str, message: str) -> None:
        super().__init__(f"{field}: {message}")
        self.field = field
        self.message = message


def feature_width(arms: Sequence[str], objects: Sequence[str]) -> int:
    """Length of the observation feature vector: ``13 len(arms) + 12 len(objects)``."""
    return 13 * len(arms) + 12 * len(objects)


def check_gripper_weight(value: Any, field: str) -> float:
    """``value`` as a structure's ``gripper_weight`` (a positive number), else
    :class:`StructureError` naming ``field``."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not value > 0:
        raise StructureError(field, f"expected a positive number, got {value!r}")
    return float(value)


def weigh_grippers(x: np.ndarray, arms: Sequence[str] | None, weight: float) -> np.ndarray:
    """``x`` (features ``(..., d)``) with every arm's gripper opening multiplied by ``weight``
    (a copy; ``x`` itself when ``weight`` is 1). The structures' ``gripper_weight``: how much
    "is the hand closed on something" counts against the poses in nearest-neighbour choices."""
    if weight == 1.0:
        return x
    if arms is None:
        raise StructureError("arms", "a gripper_weight other than 1 needs the features' layout "
                             "(arms and objects)")
    out = np.array(x, dtype=float, copy=True)
    # the arms' features come first: their gripper columns, by name
    out[..., [i for i, n in enumerate(feature_names(arms, ())) if n.startswith("gripper/")]] \
        *= weight
    return out


def feature_names(arms: Sequence[str], objects: Sequence[str]) -> list[str]:
    """The names of the observation features, in order (``"ee_pose/right.r01"``, ...)."""
    pose = ("x", "y", "z", *(f"r{i}{j}" for i in range(3) for j in range(3)))
    out = []
    for arm in arms:
        out += [f"ee_pose/{arm}.{c}" for c in pose] + [f"gripper/{arm}"]
    for name in objects:
        out += [f"objects/{name}.{c}" for c in pose]
    return out


def _pose_features(pose: np.ndarray) -> np.ndarray:
    """``(..., 7)`` poses -> ``(..., 12)``: position, ``ROTATION_SCALE *`` rotation matrix."""
    pose = np.asarray(pose, dtype=float)
    flat = pose.reshape(-1, 7)
    rot = tf.as_rotation(flat).as_matrix().reshape(len(flat), 9)
    return np.concatenate([flat[:, :3], ROTATION_SCALE * rot], axis=1).reshape(
        *pose.shape[:-1], 12)


def _from_channels(ch: Mapping[str, Any], arms: Sequence[str], objects: Sequence[str],
                   n: int | None) -> np.ndarray:
    """Features from channels that are rows ``(w,)`` (``n`` None) or arrays ``(n, w)``."""

    def get(key: str, width: int, default: float | None = None) -> np.ndarray:
        if key not in ch:
            if default is None:
                raise LfdkitError(f"observation features: no channel {key!r}; has "
                                  f"{sorted(ch)}")
            return np.full((width,) if n is None else (n, width), default)
        a = np.asarray(ch[key], dtype=float)
        a = a.reshape(-1) if n is None else a.reshape(n, -1)
        if a.shape[-1] != width:
            raise LfdkitError(f"observation features: channel {key!r} has width "
                              f"{a.shape[-1]}, expected {width}")
        return a

    parts = []
    for arm in arms:
        parts.append(_pose_features(get(f"ee_pose/{arm}", 7)))
        parts.append(GRIPPER_SCALE * get(f"gripper/{arm}", 1, 1.0))
    for name in objects:
        parts.append(_pose_features(get(f"objects/{name}", 7)))
    return np.concatenate(parts, axis=-1)


def observation_features(obs: Any, arms: Sequence[str], objects: Sequence[str]) -> np.ndarray:
    """The feature vector ``(13 len(arms) + 12 len(objects),)`` of one observation.

    ``obs`` is an observation with ``channels()`` (:class:`lfdkit.sim.Observation`) or a mapping
    of channel name -> row (one sample of a demonstration, e.g. ``{"ee_pose/right": (7,),
    "gripper/right": (1,), "objects/leg": (7,)}``). Order and units: module docstring.

    >>> row = {"ee_pose/right": [0.1, 0, 0.3, 0, 1, 0, 0], "gripper/right": [0.5],
    ...        "objects/leg": [0.4, 0.1, 0, 1, 0, 0, 0]}
    >>> f = observation_features(row, ["right"], ["leg"])
    >>> f.shape, f[:3].tolist(), np.round(f[3:12] / ROTATION_SCALE, 6).tolist()
    ((25,), [0.1, 0.0, 0.3], [1.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, -1.0])
    >>> float(f[12]), f[13:16].tolist()
    (0.05, [0.4, 0.1, 0.0])
    """
    ch = obs.channels() if hasattr(obs, "channels") and callable(obs.channels) else obs
    return _from_channels(ch, arms, objects, None)


def demo_features(demo: Demonstration, arms: Sequence[str], objects: Sequence[str]
                  ) -> np.ndarray:
    """:func:`observation_features` of every sample of ``demo``: ``(T, d)``."""
    return _from_channels(demo.channels, arms, objects, len(demo))


@dataclass
class Exemplar:
    """One demonstrated segment (module docstring).

    Attributes
    ----------
    demo : index of its demonstration in the list it was built from.
    index : its position in that demonstration's segment sequence.
    start, end : sample indices in the demonstration, ``end`` exclusive.
    label : motion category ("right:3").  arm : the arm that moves.
    frame : an object/declared frame name, or one of :data:`UNSHIFTED_FRAMES`.
    t : ``(n,)`` seconds since the segment's start.
    pose : ``(n, 7)`` the arm's end-effector pose (world; quaternions made continuous).
    gripper : ``(n, 1)`` the arm's gripper opening.
    frame_pose : ``(7,)`` world pose of ``frame`` at the segment's last sample (identity for the
        unshifted frames).
    first_obs, last_obs : ``(d,)`` observation features at its first and last sample.
    force : ``(3,)`` world-frame force (N) the hand applied along each axis it pushed on at rest
        (:func:`contact_force`), 0 on the other axes: replay holds those axes by force control.
    force_from : seconds from the segment's start at which that push begins (in its final
        rest, :func:`push_onset`); replay controls every axis by position until then.
    carried : the object the hand carries, steadily, during the segment (its frame moves with
        the hand and it travels, :func:`lfdkit.segment.frames.carried_object`; its grip changes
        less than :data:`GRIP_STEADY`; it is held :data:`LIFTED` at the start), or one that the
        hand picks up or turns in its fingers first and then holds steadily for at least
        :data:`SETTLED` of the segment, lifted by then (:func:`settled_grip`); "" if none or if
        the segment's frame is not shifted or lies on that object.
    carried_grip : ``(7,)`` the hand's pose in the carried object's frame at the segment's
        start (or where the grip settled): a goal planned once, at the start, is corrected by
        the difference of the grip the hand has from this one
        (:func:`lfdkit.structure.fsa.shifted_goal`).
    carried_grip_end : ``(7,)`` the same where the carry ends, as the hand comes to its final
        rest (:func:`final_rest`; default ``carried_grip``). Replay re-aims the carried object
        with the grip the hand has at every step, so it compares that grip with this one: the
        object then ends where the demonstration put it, however the demonstrated grip changed
        on the way. Not the last sample's grip: there the contact has turned the object in the
        fingers (a leg's screw straightened by the bottom of its hole, a further 2.7 degrees in a
        table leg correction), which says nothing of how it was carried there.
    """

    demo: int
    index: int
    start: int
    end: int
    label: str
    arm: str
    frame: str
    t: np.ndarray
    pose: np.ndarray
    gripper: np.ndarray
    frame_pose: np.ndarray
    first_obs: np.ndarray
    last_obs: np.ndarray
    force: np.ndarray = field(default_factory=lambda: np.zeros(3))
    force_from: float = 0.0
    carried: str = ""
    carried_grip: np.ndarray = field(default_factory=lambda: tf.IDENTITY.copy())
    carried_grip_end: np.ndarray | None = None

    def __post_init__(self) -> None:
        if self.carried_grip_end is None:
            self.carried_grip_end = np.array(self.carried_grip, dtype=float)

    @property
    def length(self) -> int:
        """Number of samples."""
        return int(self.end - self.start)

    @property
    def duration(self) -> float:
        """Seconds from its first to its last sample."""
        return float(self.t[-1] - self.t[0]) if len(self.t) else 0.0

    @property
    def shifted(self) -> bool:
        """Whether replay carries its goal along with its frame."""
        return self.frame not in UNSHIFTED_FRAMES

    @property
    def goal_offset(self) -> np.ndarray:
        """``(7,)`` the final pose in its frame: ``F_end^-1 * pose[-1]``."""
        return tf.relative(self.frame_pose, self.pose[-1])

    _ARRAYS = (("t", 1, None), ("pose", 2, 7), ("gripper", 2, 1), ("frame_pose", 1, 7),
               ("first_obs", 1, None), ("last_obs", 1, None), ("force", 1, 3),
               ("carried_grip", 1, 7), ("carried_grip_end", 1, 7))
    _OPTIONAL = {"force": np.zeros(3), "carried_grip": tf.IDENTITY}
    """Defaults of arrays a file may lack; a missing ``carried_grip_end`` is ``carried_grip``
    (files written before it existed)."""

    def to_dict(self) -> dict[str, Any]:
        d: dict[str, Any] = {"demo": int(self.demo), "index": int(self.index),
                             "start": int(self.start), "end": int(self.end),
                             "label": self.label, "arm": self.arm, "frame": self.frame,
                             "carried": self.carried}
        for name, _, _ in self._ARRAYS:
            d[name] = np.array(getattr(self, name), dtype=float)
        d["force_from"] = float(self.force_from)
        return d

    @classmethod
    def from_dict(cls, d: Mapping[str, Any], where: str = "exemplar") -> Exemplar:
        """Inverse of :meth:`to_dict`; :class:`StructureError` names a bad field."""
        if not isinstance(d, Mapping):
            raise StructureError(where, "expected an object")
        kw: dict[str, Any] = {}
        for name in ("demo", "index", "start", "end"):
            v = d.get(name)
            if isinstance(v, bool) or not isinstance(v, int | np.integer):
                raise StructureError(f"{where}.{name}", f"expected an integer, got {v!r}")
            kw[name] = int(v)
        for name in ("label", "arm", "frame", "carried"):
            v = d.get(name, "" if name == "carried" else None)
            if not isinstance(v, str):
                raise StructureError(f"{where}.{name}", f"expected a string, got {v!r}")
            kw[name] = v
        for name, ndim, width in cls._ARRAYS:
            v = d.get(name, kw["carried_grip"] if name == "carried_grip_end"
                      else cls._OPTIONAL.get(name))
            try:
                a = np.array(v, dtype=float)
            except (TypeError, ValueError):
                raise StructureError(f"{where}.{name}", "not a numeric array") from None
            if a.ndim != ndim or (width is not None and a.shape[-1] != width):
                raise StructureError(f"{where}.{name}", f"has shape {a.shape}, expected "
                                     f"{'(n,)' if ndim == 1 else f'(n, {width})'}")
            if not np.all(np.isfinite(a)):
                raise StructureError(f"{where}.{name}", "is not finite")
            kw[name] = a
        v = d.get("force_from", 0.0)
        if isinstance(v, bool) or not isinstance(v, int | float) or not 0.0 <= v < np.inf:
            raise StructureError(f"{where}.force_from", f"expected seconds >= 0, got {v!r}")
        kw["force_from"] = float(v)
        n = len(kw["t"])
        if n < 1 or len(kw["pose"]) != n or len(kw["gripper"]) != n:
            raise StructureError(f"{where}.t", f"t, pose and gripper have {n}, "
                                 f"{len(kw['pose'])} and {len(kw['gripper'])} samples")
        if np.any(np.diff(kw["t"]) <= 0):
            raise StructureError(f"{where}.t", "is not strictly increasing")
        if kw["first_obs"].shape != kw["last_obs"].shape:
            raise StructureError(f"{where}.last_obs", "differs in length from first_obs")
        if abs(np.linalg.norm(kw["frame_pose"][3:]) - 1.0) > 1e-6:
            raise StructureError(f"{where}.frame_pose", "quaternion is not of unit norm")
        if kw["end"] - kw["start"] != n:
            raise StructureError(f"{where}.end", f"spans {kw['end'] - kw['start']} samples "
                                 f"but t has {n}")
        return cls(**kw)


FORCE_THRESHOLD = 2.5
"""Newtons of contact force above which an axis is force-controlled (Manschitz et al. 2020)."""
REST_RADIUS = 0.005
"""How far (m) the hand may move from where a segment ends and still be at rest there."""
MIN_REST = 0.2
"""Shortest final rest (s) over which a push is measured."""


def final_rest(pose: np.ndarray, rest_radius: float = REST_RADIUS) -> int:
    """Index into ``pose (n, 7)`` where the segment's final rest begins: the first of the
    samples at its end that all lie within ``rest_radius`` m of its final position.

    >>> pose = np.zeros((5, 7)); pose[:, 2] = [0.1, 0.05, 0.002, 0.001, 0.0]
    >>> final_rest(pose)
    2
    """
    pose = np.asarray(pose, dtype=float)
    away = np.flatnonzero(np.linalg.norm(pose[:, :3] - pose[-1, :3], axis=1) > rest_radius)
    return int(away[-1]) + 1 if len(away) else 0


def contact_force(t: np.ndarray, pose: np.ndarray, wrench: np.ndarray, *,
                  threshold: float = FORCE_THRESHOLD, rest_radius: float = REST_RADIUS,
                  min_rest: float = MIN_REST, tare: np.ndarray | None = None) -> np.ndarray:
    """``(3,)`` the force a segment's hand applied to the world at rest, per world axis.

    The wrist reads the wrench the arm exerts on the gripper (its weight in free air, ``+F``
    along a direction it pushes into something), so the force applied is the reading minus its
    value in free air, ``tare (>= 3,)``: default the reading at the segment's start;
    :func:`exemplars_from_demos` passes the demo's first reading (the hand at home, empty), since
    a segment may start in contact (one that lifts the hand off the tabletop it pressed on read
    as pulling upwards 5 N). The segment's *final rest* is its longest stretch of samples at
    its end during which the hand stays within ``rest_radius`` m of its final position
    (:func:`final_rest`); if it lasts at least ``min_rest`` s, an axis whose mean applied force
    over the rest's second half (the hand may come to rest before it pushes) exceeds
    ``threshold`` N is pushed on: its mean is returned there, 0 elsewhere. The criterion is
    Manschitz et al.'s (2020, Sec. 2.3) MP control selection; Niekum et al. (2013) replay
    positions only, which cannot hold a tabletop down. The rest is measured at the end, not over
    a fixed share of the segment: a segment that comes down onto the tabletop for two seconds
    and presses for half a second moves during most of its second half (the hold's force was
    missed there, and the replayed hand rested on the tabletop without holding it).

    >>> t = np.arange(100) * 0.01
    >>> pose = np.tile([0.5, 0, 0.1, 0, 1.0, 0, 0], (100, 1))
    >>> w = np.zeros((100, 6)); w[:, 2] = 4.9; w[50:, 2] -= 15.0     # pressing down 15 N
    >>> contact_force(t, pose, w).round(1).tolist()
    [0.0, 0.0, -15.0]
    >>> pose[:70, 2] += np.linspace(0.05, 0.0, 70)                  # after a 5 cm descent
    >>> w[:, 2] = 4.9; w[70:, 2] -= 15.0
    >>> contact_force(t, pose, w).round(1).tolist()
    [0.0, 0.0, -15.0]
    """
    t, pose, wrench = (np.asarray(a, dtype=float) for a in (t, pose, wrench))
    n = len(t)
    if n < 4:
        return np.zeros(3)
    r = final_rest(pose, rest_radius)
    if n - r < 2 or float(t[-1] - t[r]) < min_rest:
        return np.zeros(3)
    h = r + (n - r) // 2
    base = wrench[0, :3] if tare is None else np.asarray(tare, dtype=float)[:3]
    mean = (wrench[h:, :3] - base).mean(axis=0)
    return np.where(np.abs(mean) > threshold, mean, 0.0)


PUSHES = ("exemplar", "category")
"""Who decides which axes a replayed exemplar force-controls (:func:`category_pushes`)."""


def category_pushes(sequences: Sequence[Sequence[Exemplar]], *,
                    threshold: float = FORCE_THRESHOLD) -> list[list[Exemplar]]:
    """``sequences`` with each motion category deciding its exemplars' pushes, as Manschitz
    et al. (2020, Sec. 2.3) decide force control per MP rather than per segment.

    An axis stays force-controlled in a category's exemplars only if the category's mean
    pushed force on it (:attr:`Exemplar.force` averaged over all its exemplars, 0 for those
    that did not push) exceeds ``threshold`` N and no exemplar pushed on it the other way; on
    any other axis every exemplar of the category is position-controlled (force 0, and
    ``force_from`` 0 where no axis is left). An exemplar that did not push stays unpushed (it
    has no onset to start the force from). Why: one exemplar's rest can read a force that is
    not a push. The left hand resting on a screwed leg's top read +4.8 N upwards (presumably
    the thread drawing the leg down) in a category whose other exemplars read from -16 to
    +6 N; replayed as an upward push with nothing to meet, it lifted the leg out of its hole.
    The right hand's hold of the tabletop reads -15 to -19 N in every demo and stays a push.

    >>> def ex(label, fz):
    ...     z = np.zeros(1)
    ...     return Exemplar(0, 0, 0, 1, label, "left", "none", z, np.zeros((1, 7)),
    ...                     np.ones((1, 1)), tf.IDENTITY, z, z, force=np.array([0, 0, fz]),
    ...                     force_from=0.5 if fz else 0.0)
    >>> seqs = [[ex("hold", -15.0), ex("grasp", -16.0)], [ex("hold", -17.0), ex("grasp", 5.0)]]
    >>> [[float(e.force[2]) for e in s] for s in category_pushes(seqs)]
    [[-15.0, 0.0], [-17.0, 0.0]]
    """
    seqs = [list(s) for s in sequences]
    by_label: dict[str, list[np.ndarray]] = {}
    for s in seqs:
        for e in s:
            by_label.setdefault(e.label, []).append(np.asarray(e.force, dtype=float))
    keep = {}
    for label, forces in by_label.items():
        f = np.array(forces)
        mean = f.mean(axis=0)
        keep[label] = (np.abs(mean) > threshold) & ~(np.any(f > 0, axis=0)
                                                     & np.any(f < 0, axis=0))
    out = []
    for s in seqs:
        row = []
        for e in s:
            force = np.where(keep[e.label], e.force, 0.0)
            if np.array_equal(force, e.force):
                row.append(e)
            else:
                row.append(replace(e, force=force,
                                   force_from=e.force_from if np.any(force) else 0.0))
        out.append(row)
    return out


GRIP_STEADY = (0.01, 0.1)
"""``(m, rad)``: a carried object whose grip changes less than this during a segment is held
steadily; only then does replay correct the segment's goal for the grip it has
(:attr:`Exemplar.carried`). A grip that changes on the way (a leg pivoting in the fingers as
it is lifted off the table and turned upright) says nothing of the grip at the segment's end."""


LIFTED = 0.02
"""Metres above where it lay at the demo's start that an object must be held at a segment's
start for the grip there to be the grip it is carried with: closed on a leg lying on the table,
the fingers' grip changes as they lift it (a correction from it put the screw 9 mm beside the
hole)."""


SETTLED = 0.5
"""The least fraction of a segment that a grip which settles on the way must be held steadily
for (:func:`settled_grip`)."""


def settled_grip(obj: np.ndarray, hand: np.ndarray, *, steady: tuple[float, float] = GRIP_STEADY,
                 fraction: float = SETTLED) -> int | None:
    """The sample from which an object's grip stays within ``steady`` ``(m, rad)`` of its grip
    at the end, given the object's and the hand's poses ``(n, 7)`` over a segment; None if that
    is less than ``fraction`` of the segment. A hand that closes on a leg, lifts it and swings
    it upright turns it in its fingers on the way (0.8 rad in a correction of the table leg),
    then carries it steadily to the hole: from that sample on, the leg is carried."""
    grips = tf.relative(np.asarray(obj, dtype=float), np.asarray(hand, dtype=float))
    change = tf.relative(grips[-1], grips)
    off = np.flatnonzero((np.linalg.norm(change[:, :3], axis=1) >= steady[0])
                         | (tf.as_rotation(change).magnitude() >= steady[1]))
    k = int(off[-1]) + 1 if len(off) else 0
    return k if len(grips) - k >= fraction * len(grips) else None


def push_onset(t: np.ndarray, pose: np.ndarray, wrench: np.ndarray, force: np.ndarray, *,
               tare: np.ndarray | None = None, threshold: float = FORCE_THRESHOLD,
               rest_radius: float = 0.001) -> float:
    """Seconds from the segment's start at which the push ``force (3,)`` (of
    :func:`contact_force`, same arguments) begins: the first sample of its final rest (the hand
    within ``rest_radius`` m of where it ends: it has stopped) at which the applied force
    reaches ``threshold`` N, in its direction, on every pushed axis (the segment's end if
    never). Before it the hand was still coming down onto what it pushed (the screw's last
    millimetres into its hole, touching the rim on the way): force control from there left the
    screw on the hole's rim."""
    t, pose, wrench = (np.asarray(a, dtype=float) for a in (t, pose, wrench))
    axes = np.flatnonzero(np.asarray(force) != 0.0)
    r = final_rest(pose, rest_radius)
    base = wrench[0, :3] if tare is None else np.asarray(tare, dtype=float)[:3]
    applied = (wrench[r:, :3] - base)[:, axes] * np.sign(np.asarray(force)[axes])
    hit = np.flatnonzero(np.all(applied >= threshold, axis=1))
    i = r + int(hit[0]) if len(hit) else len(t) - 1
    return float(t[i] - t[0])


def exemplars_from_demos(demos: Sequence[Demonstration],
                         segments: Sequence[Sequence[Segment]], *,
                         arms: Sequence[str] | None = None,
                         objects: Sequence[str] | None = None) -> list[list[Exemplar]]:
    """Per demonstration, its :class:`Exemplar` sequence, one per segment in the order given.

    Parameters
    ----------
    demos : the demonstrations.
    segments : per demo, its segments in execution order; each with ``label`` (motion category),
        ``arm`` (None allowed when the demos have one arm) and ``frame`` (None reads "none").
    arms, objects : the order of the observation features (default: ``demos[0].arms`` and
        ``demos[0].objects``, sorted).
    """
    demos = list(demos)
    if len(demos) != len(segments):
        raise LfdkitError(f"exemplars: {len(demos)} demos but {len(segments)} segment lists")
    if not demos:
        raise LfdkitError("exemplars: no demonstrations")
    arms = list(arms if arms is not None else demos[0].arms)
    objects = list(objects if objects is not None else demos[0].objects)
    from lfdkit.data.taskspace import project
    from lfdkit.segment.frames import attached_frames, carried_object

    out: list[list[Exemplar]] = []
    for i, (demo, segs) in enumerate(zip(demos, segments, strict=True)):
        where = demo.name or f"demo {i}"
        if not segs:
            raise LfdkitError(f"exemplars: {where} has no segments")
        feats = demo_features(demo, arms, objects)
        ts = project(demo, list(demo.objects)) if demo.objects else None
        seq = []
        for k, s in enumerate(segs):
            arm = s.arm if s.arm is not None else (arms[0] if len(arms) == 1 else None)
            if arm is None or f"ee_pose/{arm}" not in demo.channels:
                raise LfdkitError(f"exemplars: {where}, segment {k} ({s.label!r}): arm "
                                  f"{s.arm!r} unknown; arms: {arms}")
            if not 0 <= s.start < s.end <= len(demo):
                raise LfdkitError(f"exemplars: {where}, segment {k} spans [{s.start}, {s.end})"
                                  f" outside the demo's {len(demo)} samples")
            frame = "none" if s.frame is None else str(s.frame)
            a, b = s.start, s.end
            if frame in UNSHIFTED_FRAMES:
                fpose = tf.IDENTITY.copy()
            else:
                fpose = demo.frame(frame).poses(demo.slice(b - 1, b))[0]
            grip = (demo.channels[f"gripper/{arm}"][a:b] if f"gripper/{arm}" in demo.channels
                    else np.ones((b - a, 1)))
            pose = demo.channels[f"ee_pose/{arm}"][a:b]
            force = (contact_force(demo.t[a:b], pose, demo.channels[f"wrench/{arm}"][a:b],
                                   tare=demo.channels[f"wrench/{arm}"][0])
                     if f"wrench/{arm}" in demo.channels else np.zeros(3))
            carried, grip0, grip1 = "", tf.IDENTITY.copy(), None
            if ts is not None and frame not in UNSHIFTED_FRAMES:
                obj = carried_object(demo, s, attached_frames(demo, ts, arm, list(demo.objects),
                                                              Segment(a, b, s.label, arm=arm)))
                if obj is not None and demo.frame(frame).parent != obj:
                    held_obj = demo.channels[f"objects/{obj}"]
                    g0, g1 = (tf.relative(held_obj[j], pose[j - a]) for j in (a, b - 1))
                    change = tf.relative(g0, g1)
                    obj_z = held_obj[:, 2]
                    if np.linalg.norm(change[:3]) < GRIP_STEADY[0] and \
                            tf.as_rotation(change).magnitude() < GRIP_STEADY[1] and \
                            obj_z[a] - obj_z[0] > LIFTED:
                        carried, grip0 = obj, g0
                    else:       # picked up or turned in the fingers first: once it settles
                        held = settled_grip(held_obj[a:b], pose)
                        if held is not None and obj_z[a + held] - obj_z[0] > LIFTED:
                            carried = obj
                            grip0 = tf.relative(held_obj[a + held], pose[held])
            force_from = push_onset(demo.t[a:b], pose, demo.channels[f"wrench/{arm}"][a:b], force,
                                    tare=demo.channels[f"wrench/{arm}"][0]) \
                if np.any(force) else 0.0
            if carried:     # the grip as the hand comes to rest, before contact turns it
                j = final_rest(pose)
                grip1 = tf.relative(demo.channels[f"objects/{carried}"][a + j], pose[j])
            seq.append(Exemplar(
                demo=i, index=k, start=a, end=b, label=str(s.label), arm=arm, frame=frame,
                t=demo.t[a:b] - demo.t[a],
                pose=tf.quat_continuity(demo.channels[f"ee_pose/{arm}"][a:b]),
                gripper=np.array(grip, dtype=float), frame_pose=np.asarray(fpose, dtype=float),
                first_obs=feats[a].copy(), last_obs=feats[b - 1].copy(),
                force=force, force_from=force_from,
                carried=carried, carried_grip=grip0, carried_grip_end=grip1))
        out.append(seq)
    return out
