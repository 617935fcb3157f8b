"""Replay of an FSA or ASM skill (Niekum et al. 2013, Sec. IV-C): exemplar choice, DMP with its
goal shifted into the segment's frame, transition classification.

At each node:

1. choose the node's exemplar whose first observation is nearest the current one
   (:meth:`FSA.choose_exemplar`; features of :func:`~lfdkit.structure.exemplar.
   observation_features`);
2. fit a :class:`~lfdkit.primitives.CartesianDMP` to its end-effector poses, start it at the
   arm's current pose and give it the exemplar's duration; its goal keeps the exemplar's 6-DOF
   offset from its frame, now at the frame's *current* pose,
   ``g = F_now * F_end^-1 * x_end`` (:func:`~lfdkit.structure.fsa.shifted_goal`); frames
   "torso" and "world" leave the goal where it was demonstrated; "none" repeats the
   demonstrated displacement from the arm's current pose;
3. plan the trajectory at ``plan_dt`` (0.1 s) and execute it: the pose between the knots is
   interpolated at the world's control period ``world.dt`` (linear in position, slerp in
   orientation); the world axes on which the demonstrated hand pushed at rest (its
   ``Exemplar.force``, Manschitz et al.'s criterion) are force-controlled at the demonstrated
   force instead (a tabletop held down) from the plan's time of the push on
   (``Exemplar.force_from``, time-scaled like the plan; before it, where the demonstration came
   down onto what it pushed, every axis follows the plan's pose; with ``push_travel``, once the
   hand has moved that far along a pushed axis, the contact is gone and the plan's pose holds
   again); with the exemplar's gripper opening profile (time-scaled to the plan's duration;
   closing or opening by default, see ``gripper`` in :func:`replay`); only the exemplar's arm is
   commanded, so the other holds; then the last pose is held until the hand is there
   (``settle_tolerance``, ``settle_angle``, at most ``settle_seconds``). While the hand is
   commanded open it holds nothing, so a frame that moves then moves by itself (a leg dropped by
   the release that starts the primitive, settling on the table): the goal follows it, moved and
   turned as the frame has since the plan, blended in along the plan (``(k + 1) / n`` of it at
   step ``k`` of ``n``: the start stays where the arm is), as a DMP's goal may move during its
   rollout; a closed hand may be moving its frame itself (a wrist screwing the leg it holds),
   and its goal stays as planned. A primitive that carries an object (``Exemplar.carried``) aims
   the object, not the hand, and the object may shift in the fingers on the way (a leg held by
   friction pivots as it is swung over the hole): at every control step its goal is recomputed
   with the grip the hand has then (:func:`~lfdkit.structure.fsa.shifted_goal` with the current
   hand and object poses, the frame as planned, compared with the demonstrated grip where the
   carry ended, ``at_end``), blended in the same way, until the plan's time
   of the push (``Exemplar.force_from``) or its end: from there the object is in contact, and
   what turns it in the fingers is the contact (a thread drawing the leg upright), not a grip to
   correct for. The teacher measures its grip again before each move; planned once with the grip
   at the primitive's start, a replay put the screw 4-5 mm beside the hole's axis, on its rim.
   Meanwhile the hand's rotation error (the commanded against the measured rotation) is
   integrated at ``track_gain`` (at most ``settle_angle``) and the command turned by it: a
   demonstration records the measured poses, so a wrist that lags its target under the load
   (1.7 degrees holding the table leg) would lag a second time behind their replay; without it
   the leg's tilt put its screw 8 mm further off the hole's axis than the demonstration's. A
   carried object whose frame is ``axisymmetric`` (the skill's frames) may end turned about its
   axis, by the angle that turns the hand least from the demonstrated hand;
4. classify the transition on the observation reached (:meth:`FSA.next_node`).

It stops at END (success = ``world.success()``), when ``max_seconds`` have passed
("timeout"), when ``halt(obs, node_name)`` returns True after a control step ("halted": a
teacher or a person takes over), or when a node is entered more than ``max_node_visits`` times
("infinite loop" -- ASM's failure in the paper), or when the physics went unstable ("unstable
simulation": MuJoCo reset the state, :class:`lfdkit.errors.SimulationError`). Reaching END
without success is a "misclassified transition": some classifier chose a successor (END among
them) for which the task was not ready. A world may explain a failure better: if it has
``failure_hint()`` returning a non-empty string ("missed grasp"), that string replaces
"misclassified transition" or "timeout" (the executor's own reason stays in
``info["executor_reason"]``).

The world is the :class:`~lfdkit.execute.executor.World` protocol plus, optionally,
``frame_pose(name) -> (7,)`` (without it, object frames are read from ``obs.objects``).
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from lfdkit.data import transforms as tf
from lfdkit.data.demonstration import Demonstration
from lfdkit.data.frames import Frame
from lfdkit.data.segment import Event, Segment
from lfdkit.errors import LfdkitError, SimulationError
from lfdkit.execute.executor import Command, Rollout
from lfdkit.primitives.cartesian import CartesianDMP
from lfdkit.structure.asm import ASM
from lfdkit.structure.exemplar import Exemplar, observation_features
from lfdkit.structure.fsa import END, FSA, shifted_goal
from lfdkit.structure.skill import Skill, SkillError

__all__ = ["DMP_DEFAULTS", "FSA_REASONS", "FSARollout", "Plan", "plan_exemplar", "policy_of",
           "replay"]

FSA_REASONS = ("misclassified transition", "infinite loop", "timeout", "halted",
               "unstable simulation")
"""Why an FSA/ASM replay failed (a world's ``failure_hint()`` may replace the first and third)."""


@dataclass
class FSARollout(Rollout):
    """A :class:`~lfdkit.execute.executor.Rollout` with the FSA's view of it.

    nodes : ``(node id, seconds since start when entered)``, one per visit (START and END not
        listed).  names : each visit's node name ("right:3", "right:3.a"; ASM: the category).
    labels : each visit's motion category.  exemplars : each visit's chosen exemplar as
        ``(demo, position)`` in the skill's exemplar sequences.  goals : each visit's planned
        (shifted) goal pose ``(7,)``, world frame.
    reason : None on success, else one of :data:`FSA_REASONS` or the world's failure hint.
    info : ``visits`` (name -> count), ``ended`` (END reached), ``executor_reason``, ``hint``.
    demo : the trajectory, with ``annotations["replay"]``: one segment per visit, holding
        the samples its commands produced (the first also the initial sample), so that a
        segment's last sample is the state its visit reached.
    """

    names: list[str] = field(default_factory=list)
    labels: list[str] = field(default_factory=list)
    exemplars: list[tuple[int, int]] = field(default_factory=list)
    goals: list[np.ndarray] = field(default_factory=list)


@dataclass
class Plan:
    """A planned primitive: knots ``t (m,)`` s from its start, ``poses (m, 7)``, its ``goal``
    ``(7,)`` and the exemplar it came from (for the gripper profile)."""

    t: np.ndarray
    poses: np.ndarray
    goal: np.ndarray
    exemplar: Exemplar
    close_below: float | None = None

    @property
    def duration(self) -> float:
        return float(self.t[-1])

    def at(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Poses ``(n, 7)`` and gripper openings ``(n,)`` at ``times (n,)`` (clipped to the
        plan): linear in position, slerp in orientation, the exemplar's opening time-scaled
        (with ``close_below`` set: 0 where it is below that, else 1)."""
        times = np.clip(np.asarray(times, dtype=float), 0.0, self.duration)
        pos = np.stack([np.interp(times, self.t, self.poses[:, c]) for c in range(3)], axis=1)
        if len(self.t) > 1:
            quat = tf.slerp(self.t, self.poses[:, 3:], times)
        else:
            quat = np.tile(self.poses[0, 3:], (len(times), 1))
        ex = self.exemplar
        scale = ex.duration / self.duration if self.duration > 0 else 0.0
        grip = np.interp(times * scale, ex.t, ex.gripper[:, 0])
        if self.close_below is not None:
            grip = np.where(grip < self.close_below, 0.0, 1.0)
        return np.c_[pos, quat], np.clip(grip, 0.0, 1.0)


DMP_DEFAULTS = {"alpha_s": 8.0}
"""CartesianDMP parameters of replay. The phase decays faster than the primitive's default
(``alpha_s`` 3): the transformation system's ``-K (g - x_0) s`` term is compensated by the
learned forcing only for the demonstrated displacement, so a new start or goal leaves about
``|Delta(g - x_0)| s(tau)`` at ``t = tau``: 1.4 cm of a 30 cm reach into a turned frame with
``s(tau) = e^-3``, 0.01 mm with ``e^-8``."""


def plan_exemplar(ex: Exemplar, start: np.ndarray, frame_now: np.ndarray | None, *,
                  plan_dt: float = 0.1, dmp: Mapping[str, Any] | None = None,
                  carried_now: np.ndarray | None = None, axisymmetric: bool = False) -> Plan:
    """Plan exemplar ``ex`` from the arm's pose ``start (7,)`` with its frame now at
    ``frame_now (7,)`` (None: unshifted): a CartesianDMP (``DMP_DEFAULTS`` updated with
    ``dmp``; ``n_basis`` default ``min(50, max(5, n // 2))`` for ``n`` samples) fitted to
    ``ex.pose``, goal :func:`shifted_goal` (``carried_now``, ``axisymmetric``: the carried
    object's pose and symmetry), duration the exemplar's, knots every ``plan_dt`` s and at the
    end. An exemplar of fewer than 3 samples or no duration is a straight line to the goal over
    ``max(duration, plan_dt)``."""
    start = np.asarray(start, dtype=float)
    goal = shifted_goal(ex, frame_now, start, carried_now, axisymmetric=axisymmetric)
    if float(np.dot(goal[3:], start[3:])) < 0.0:  # the short way round
        goal = np.r_[goal[:3], -goal[3:]]
    n, dur = len(ex.t), ex.duration
    if n < 3 or dur <= 0.0:
        t = np.array([0.0, max(dur, plan_dt)])
        q = tf.slerp([0.0, 1.0], np.stack([start[3:], goal[3:]]), [0.0, 1.0])
        return Plan(t, np.c_[np.stack([start[:3], goal[:3]]), q], goal, ex)
    params = {"n_basis": min(50, max(5, n // 2)), **DMP_DEFAULTS, **(dmp or {})}
    prim = CartesianDMP(**params).fit(ex.t, ex.pose)
    knots = np.arange(0.0, dur, plan_dt)
    if dur - knots[-1] > 1e-9:
        knots = np.r_[knots, dur]
    poses = prim.rollout(knots, start=start, goal=goal, tau=dur)
    poses[:, 3:] = tf.normalize_quat(poses[:, 3:])
    return Plan(knots, poses, goal, ex)


def policy_of(skill_or_structure: Any) -> tuple[FSA | ASM, Skill | None]:
    """The structure :func:`replay` runs and the skill it came from (None when given a bare
    structure): a :class:`Skill` of kind "fsa"/"asm", an :class:`FSA`/:class:`ASM` (returned
    as is) or a structure dict."""
    s = skill_or_structure
    if isinstance(s, FSA | ASM):
        return s, None
    if isinstance(s, Skill):
        if s.kind not in ("fsa", "asm"):
            raise SkillError(f"replay runs fsa and asm skills; this one is {s.kind!r}")
        return (FSA if s.kind == "fsa" else ASM).from_dict(s.structure), s
    if isinstance(s, Mapping) and s.get("format") in ("fsa", "asm"):
        return (FSA if s["format"] == "fsa" else ASM).from_dict(s), None
    raise LfdkitError(f"replay needs a Skill, an FSA, an ASM or a structure dict, got "
                      f"{type(s).__name__}")


def _layout(policy: FSA | ASM, arms: Sequence[str] | None, objects: Sequence[str] | None
            ) -> tuple[list[str], list[str]]:
    out = []
    for name, given, stored in (("arms", arms, policy.arms_), ("objects", objects,
                                                               policy.objects_)):
        if given is not None and stored is not None and list(given) != list(stored):
            raise LfdkitError(f"replay: {name} {list(given)} differ from the skill's "
                              f"{list(stored)} (the observation features would not match)")
        value = given if given is not None else stored
        if value is None:
            raise LfdkitError(f"replay: the structure does not say its {name}; pass {name}=")
        out.append(list(value))
    return out[0], out[1]


def replay(skill_or_structure: Any, world: Any, *, command_type: type | None = None,
           arms: Sequence[str] | None = None, objects: Sequence[str] | None = None,
           max_seconds: float | None = None, plan_dt: float = 0.1,
           max_node_visits: int | None = None,
           halt: Callable[[Any, str], bool] | None = None, random_state: Any = None,
           record: bool = True, dmp: Mapping[str, Any] | None = None,
           settle_seconds: float = 1.0, settle_tolerance: float = 0.005,
           settle_angle: float = 0.05,
           gripper: str = "binary", close_below: float = 0.9,
           follow_frame: bool = True, follow_grip: bool = True,
           track_gain: float = 4.0, push_travel: float | None = None) -> FSARollout:
    """Run an FSA or ASM skill in ``world`` (already reset) until END or a limit (module
    docstring) and return the :class:`FSARollout`.

    Parameters
    ----------
    skill_or_structure : a :class:`Skill` of kind "fsa"/"asm", an :class:`FSA`/:class:`ASM`,
        or a structure dict.
    world : ``dt``, ``observe()``, ``step(command)``, ``success()``; optionally
        ``frame_pose(name)`` and ``failure_hint()``.
    command_type : the world's command class, built as ``command_type(pose=(7,), frame="world",
        gripper=float, arm=str)``; default :class:`lfdkit.execute.executor.Command`.
    arms, objects : the observation features' layout; default (and must equal) the skill's.
    max_seconds : default three times the longest demonstration (sum of its exemplars).
    plan_dt : the DMP plan's knot spacing, s.
    max_node_visits : default ``2 * (most visits of a node in one demo) + 1``.
    halt : ``halt(obs, node_name) -> bool``, asked after every control step.
    random_state : unused (replay is deterministic: nearest neighbours, ties to the first);
        accepted so that callers pass one seed everywhere.
    record : keep the trajectory as ``rollout.demo``.
    dmp : CartesianDMP parameters over :data:`DMP_DEFAULTS`.
    settle_seconds, settle_tolerance, settle_angle : after its plan, a primitive keeps commanding
        the plan's last pose until the hand is within ``settle_tolerance`` m and
        ``settle_angle`` rad of it, for at most ``settle_seconds`` (a tracking controller lags,
        a wrist turning a screw against its friction most; a kinematic world needs no step).
    gripper, close_below : "binary" (default): command closing (0) while the exemplar's
        recorded opening is below ``close_below`` times the widest opening recorded for its arm,
        else opening (1); "profile": command the recorded opening itself. The recording is the
        *measured* opening: fingers stopped by the object read as partly open, and a
        position-controlled gripper commanded there would hold the object with no force.
    follow_frame : while the hand is commanded open, the goal of a primitive in an object's
        frame follows that frame as it moves (module docstring, step 3).
    follow_grip : a primitive that carries an object re-aims it with the grip the hand has at
        each step (module docstring, step 3); False: with the grip at its start only.
    track_gain : while it re-aims a carried object, replay also corrects for the hand lagging
        its commanded rotation: the rotation error is integrated at this gain (1/s; at most
        ``settle_angle``) and the command turned by it (module docstring, step 3); 0: off.
    push_travel : a push whose hand has moved more than this (m) along a force-controlled axis
        since the push began has lost its contact, and the rest of the visit is
        position-controlled (its plan's pose). A force axis has no goal of its own: a
        demonstration's hold on the screwed-in leg's top read +4.8 N upwards, and
        replayed on a leg the thread did not hold it lifted the leg 9 cm out of its hole
        (with 0.02 the leg stays in it). Default None, no limit: the published evaluations
        ran without it.
    """
    if gripper not in ("binary", "profile"):
        raise LfdkitError(f"replay: gripper must be 'binary' or 'profile', got {gripper!r}")
    if not track_gain >= 0.0:   # also NaN
        raise LfdkitError(f"replay: track_gain must be >= 0 (1/s), got {track_gain}")
    del random_state
    policy, skill = policy_of(skill_or_structure)
    arms, objects = _layout(policy, arms, objects)
    command_type = command_type or Command
    frames = {f.name: f for f in (skill.frames if skill is not None else [])}
    seqs = policy.sequences_
    widest: dict[str, float] = {}
    for e in (e for sq in seqs for e in sq):
        widest[e.arm] = max(widest.get(e.arm, 0.0), float(e.gripper.max()))
    if max_seconds is None:
        max_seconds = 3.0 * max(sum(e.duration for e in s) for s in seqs)
    if max_node_visits is None:
        max_node_visits = 2 * policy.max_visits() + 1
    dt = float(world.dt)

    def frame_pose(name: str, obs: Any) -> np.ndarray:
        if hasattr(world, "frame_pose"):
            return np.asarray(world.frame_pose(name), dtype=float)
        if name in frames and frames[name].parent is not None:
            return frames[name].pose_from(obs.objects[frames[name].parent])
        if name in obs.objects:
            return np.asarray(obs.objects[name], dtype=float)
        raise LfdkitError(f"replay: the world has no frame_pose() and no object {name!r}")

    obs = world.observe()
    t0 = float(obs.t)
    observations = [obs]
    x = observation_features(obs, arms, objects)
    node = policy.start(x)
    out = FSARollout(None, [], False, None, 0)
    visits: Counter = Counter()
    starts: list[int] = []
    arms_used: list[str] = []
    reason, ended, steps = None, False, 0
    while True:
        if node == END:
            ended = True
            break
        visits[node] += 1
        if visits[node] > max_node_visits:
            reason = "infinite loop"
            break
        now = float(obs.t) - t0
        if now >= max_seconds:
            reason = "timeout"
            break
        ex = policy.choose_exemplar(node, x)
        name = policy.node_name(node)
        out.nodes.append((int(node), now))
        out.names.append(name)
        out.labels.append(ex.label)
        out.exemplars.append((ex.demo, ex.index))
        starts.append(len(observations) - 1)
        arms_used.append(ex.arm)
        symmetric = ex.carried in frames and frames[ex.carried].axisymmetric
        plan = plan_exemplar(ex, np.asarray(obs.ee_pose[ex.arm], dtype=float),
                             frame_pose(ex.frame, obs) if ex.shifted else None,
                             plan_dt=plan_dt, dmp=dmp,
                             carried_now=frame_pose(ex.carried, obs) if ex.carried else None,
                             axisymmetric=symmetric)
        if gripper == "binary":
            plan.close_below = close_below * widest[ex.arm]
        out.goals.append(plan.goal.copy())
        push: dict[str, Any] = {}
        if np.any(ex.force != 0.0):     # hold the axes it pushed on by force (its tare'd mean)
            push = {"control": tuple("force" if f != 0.0 else "position" for f in ex.force),
                    "force": np.array(ex.force, dtype=float)}
        n_steps = max(1, int(round(plan.duration / dt)))
        poses, grips = plan.at(dt * np.arange(1, n_steps + 1))
        n_settle = int(round(settle_seconds / dt))
        scale = plan.duration / ex.duration if ex.duration > 0 else 1.0
        k_push = int(round(ex.force_from * scale / dt)) if push else 0
        follow = follow_frame and ex.shifted
        regrip = follow_grip and bool(ex.carried) and ex.shifted
        k_grip = k_push if push else n_steps    # re-aim until the push (contact) or the end
        push_from: np.ndarray | None = None     # where the hand was when the push began
        comp = np.zeros(3)      # the hand's rotation error, integrated (track_gain)
        pushed = np.flatnonzero(ex.force != 0.0) if push else np.zeros(0, dtype=int)
        shift, turn = np.zeros(3), np.zeros(3)  # the goal's move with its frame since the plan
        if regrip:      # the goal the plan was made with, re-aimed from the frame as planned
            planned = plan.goal
            frame_at_plan = frame_pose(ex.frame, obs)
        elif follow:    # where the goal lies with the frame as it is now
            planned = shifted_goal(ex, frame_pose(ex.frame, obs), None)
        if regrip or follow:
            planned_rot = tf.as_rotation(planned).inv()
        for k in range(n_steps + n_settle):
            j = min(k, n_steps - 1)
            if regrip and k < k_grip:   # the object shifted in the hand: aim it anew
                now = shifted_goal(ex, frame_at_plan, np.asarray(obs.ee_pose[ex.arm], float),
                                   frame_pose(ex.carried, obs), axisymmetric=symmetric,
                                   at_end=True)
                shift = now[:3] - planned[:3]
                turn = (tf.as_rotation(now) * planned_rot).as_rotvec()
            elif follow and not regrip and grips[j] >= 0.5:   # an open hand: its frame moves
                now = shifted_goal(ex, frame_pose(ex.frame, obs), None)
                shift = now[:3] - planned[:3]
                turn = (tf.as_rotation(now) * planned_rot).as_rotvec()
            target = _moved(poses[j], shift, turn, min(1.0, (k + 1) / n_steps))
            if k >= n_steps and _reached(np.asarray(obs.ee_pose[ex.arm], dtype=float),
                                         target, settle_tolerance, settle_angle):
                break  # the plan's end is reached
            pose, grip = target, grips[j]
            if regrip and track_gain > 0.0:
                if k < min(k_grip, n_steps):
                    comp = tf.integrate_rotation_error(comp, target, obs.ee_pose[ex.arm],
                                                       track_gain * dt, settle_angle)
                pose = _moved(target, np.zeros(3), comp, 1.0)
            if float(obs.t) - t0 >= max_seconds:
                reason = "timeout"
                break
            pushing = bool(push) and k + 1 >= k_push
            if pushing:
                hand = np.asarray(obs.ee_pose[ex.arm], dtype=float)[:3]
                if push_from is None:
                    push_from = hand.copy()
                elif push_travel is not None and np.any(
                        np.abs(hand[pushed] - push_from[pushed]) > push_travel):
                    push = {}       # the contact is gone: position control from here
                    pushing = False
            try:
                obs = world.step(command_type(pose=pose, frame="world", gripper=float(grip),
                                              arm=ex.arm, **(push if pushing else {})))
            except SimulationError:
                reason = "unstable simulation"
                break
            steps += 1
            if record:
                observations.append(obs)
            if halt is not None and halt(obs, name):
                reason = "halted"
                break
        if reason is not None:
            break
        x = observation_features(obs, arms, objects)
        node = policy.next_node(node, x)
    success = reason not in ("halted", "unstable simulation") and bool(world.success())
    if success:
        reason = None
    elif ended:
        reason = "misclassified transition"
    out.info = {"visits": {policy.node_name(n): c for n, c in visits.items()},
                "ended": ended, "executor_reason": reason, "hint": None}
    if reason in ("misclassified transition", "timeout") and hasattr(world, "failure_hint"):
        hint = world.failure_hint()
        if hint:
            out.info["hint"] = reason = str(hint)
    out.success, out.reason, out.steps = success, reason, steps
    if record:
        out.demo = _demo(observations, t0, starts, out.labels, arms_used, frames, skill,
                         success, reason)
    return out


def _moved(pose: np.ndarray, shift: np.ndarray, turn: np.ndarray, w: float) -> np.ndarray:
    """``pose (7,)`` moved by ``w`` of ``shift (3,)`` m and turned by ``w`` of the rotation
    vector ``turn (3,)`` (world axes)."""
    out = np.array(pose, dtype=float)
    out[:3] += w * shift
    return tf.turn_pose(out, w * turn) if np.any(turn) else out


def _reached(pose: np.ndarray, target: np.ndarray, tol: float, angle: float) -> bool:
    """Whether ``pose (7,)`` is within ``tol`` m and ``angle`` rad of ``target (7,)``."""
    if float(np.linalg.norm(pose[:3] - target[:3])) >= tol:
        return False
    dot = abs(float(np.dot(pose[3:], target[3:])))
    return 2.0 * float(np.arccos(min(1.0, dot))) < angle


def _demo(observations, t0, starts, labels, arms_used, frames: dict[str, Frame],
          skill: Skill | None, success: bool, reason: str | None) -> Demonstration:
    chans = [o.channels() for o in observations]
    t = np.array([float(o.t) for o in observations]) - t0
    keep = np.r_[True, np.diff(t) > 0]
    index = np.cumsum(keep) - 1  # observation -> sample
    n = int(keep.sum())
    segs, events = [], []
    # visit k holds the samples its commands produced (the first also the initial one), so
    # that its segment ends on the state it reached
    bounds = [0, *(int(index[s]) + 1 for s in starts[1:]), n]
    for k, label in enumerate(labels):
        a, b = bounds[k], bounds[k + 1]
        if b > a:
            segs.append(Segment(a, b, label, arm=arms_used[k]))
        if k and arms_used[k] != arms_used[k - 1]:
            events.append(Event(float(t[keep][a]), "arm_switch", arms_used[k]))
    declared = [f for f in frames.values() if f.kind != "world" and not (
        f.kind == "object" and f.name == f.parent and np.allclose(f.offset, tf.IDENTITY))]
    meta = {"source": "import", "rollout": True, "success": success, "reason": reason}
    if arms_used:
        meta["initial_arm"] = arms_used[0]  # the arm active before the first arm_switch
    if skill is not None:
        meta["task"] = skill.task
    return Demonstration(t[keep], {k: np.stack([c[k] for c in chans])[keep] for k in chans[0]},
                         events=events, annotations={"replay": segs}, frames=declared,
                         meta=meta)
