"""Synthetic demonstrations with known ground truth, for examples and tests.

``pick_and_place(seed)``: one arm reaches a cube from a random start (minimum-jerk, pause),
closes the gripper, carries the cube to a random goal, opens the gripper and retreats. The
cube's pose is recorded; ground-truth segments ("reach", "grasp", "carry", "release",
"retreat") are annotated with their frames. Sampled at ``hz``.

``bimanual_reach(seed)``: two arms; the right arm reaches a cube and closes its gripper, an
``arm_switch`` event, then the left arm reaches a cup and closes (ground truth "reach cube",
"grasp cube", "reach cup", "grasp cup").
"""

from __future__ import annotations

import numpy as np

from lfdkit.data.demonstration import Demonstration
from lfdkit.data.segment import Event, Segment

__all__ = ["bimanual_reach", "minimum_jerk", "pick_and_place"]


def minimum_jerk(start: np.ndarray, goal: np.ndarray, n: int) -> np.ndarray:
    """Minimum-jerk path ``(n, d)`` from ``start`` to ``goal``: 10s^3 - 15s^4 + 6s^5."""
    s = np.linspace(0.0, 1.0, n)[:, None]
    return start + (goal - start) * (10 * s**3 - 15 * s**4 + 6 * s**5)


def pick_and_place(seed: int, hz: float = 100.0) -> Demonstration:
    """One synthetic pick-and-place demo (see the module docstring)."""
    rng = np.random.default_rng(seed)
    start = np.array([0.3, 0.0, 0.4]) + rng.uniform(-0.05, 0.05, 3)
    cube = np.array([0.5, rng.uniform(-0.2, 0.2), 0.025])
    goal = np.array([0.5, rng.uniform(0.25, 0.35) * rng.choice([-1, 1]), 0.025])
    above = np.array([0.0, 0.0, 0.1])
    durations = rng.uniform(0.8, 1.2, 5)
    pieces, labels, frames = [], [], []

    def move(a: np.ndarray, b: np.ndarray, dur: float, label: str, frame: str) -> None:
        pieces.append(minimum_jerk(a, b, max(3, int(dur * hz))))
        labels.append(label)
        frames.append(frame)

    move(start, cube + above, durations[0], "reach", "cube")
    move(cube + above, cube, durations[1] * 0.5, "descend", "cube")
    move(cube, cube + above, durations[2] * 0.5, "lift", "cube")
    move(cube + above, goal + above, durations[3], "carry", "target")
    move(goal + above, goal, durations[4] * 0.5, "place", "target")
    pos = np.concatenate(pieces)
    n = len(pos)
    bounds = np.cumsum([0] + [len(p) for p in pieces])
    quat = np.tile([0.0, 1.0, 0.0, 0.0], (n, 1))  # pointing down
    grip = np.ones(n)
    grip[bounds[2]:bounds[4]] = 0.0
    cube_pos = np.tile(cube, (n, 1))
    cube_pos[bounds[2]:] = pos[bounds[2]:]
    cube_pos[bounds[4]:] = goal
    cube_pose = np.concatenate([cube_pos, np.tile([1.0, 0, 0, 0], (n, 1))], axis=1)
    target_pose = np.tile(np.concatenate([goal, [1.0, 0, 0, 0]]), (n, 1))
    pos = pos + rng.normal(0.0, 2e-4, pos.shape)
    segs = [Segment(int(bounds[i]), int(bounds[i + 1]), labels[i], frames[i],
                    ("position",) * 3) for i in range(len(pieces))]
    return Demonstration.from_arrays(
        np.arange(n) / hz,
        {"ee_pose/right": np.concatenate([pos, quat], axis=1), "gripper/right": grip,
         "wrench/right": np.zeros((n, 6)), "objects/cube": cube_pose,
         "objects/target": target_pose},
        task="pick_and_place", seed=seed, source="teacher", annotations=segs)


def bimanual_reach(seed: int, hz: float = 100.0) -> Demonstration:
    """One synthetic two-arm demo with an arm switch (see the module docstring)."""
    rng = np.random.default_rng(seed)
    cube = np.array([0.5, -0.1, 0.02]) + rng.uniform(-0.05, 0.05, 3) * [1, 1, 0]
    cup = np.array([0.5, 0.2, 0.05]) + rng.uniform(-0.05, 0.05, 3) * [1, 1, 0]
    n1, n2 = 80 + int(rng.integers(0, 20)), 90 + int(rng.integers(0, 20))
    hold = 30
    r0, l0 = np.array([0.3, -0.3, 0.4]), np.array([0.3, 0.3, 0.4])
    r = np.concatenate([minimum_jerk(r0, cube, n1), np.tile(cube, (hold + n2 + hold, 1))])
    left = np.concatenate([np.tile(l0, (n1 + hold, 1)), minimum_jerk(l0, cup, n2),
                           np.tile(cup, (hold, 1))])
    n = len(r)
    r = r + rng.normal(0.0, 2e-4, r.shape)
    left = left + rng.normal(0.0, 2e-4, left.shape)
    gr, gl = np.ones(n), np.ones(n)
    gr[n1:] = 0.0
    gl[n1 + hold + n2:] = 0.0
    q = np.tile([0.0, 1.0, 0.0, 0.0], (n, 1))
    t = np.arange(n) / hz
    switch = n1 + hold
    segs = [Segment(0, n1, "reach cube", "cube", arm="right"),
            Segment(n1, switch, "grasp cube", "cube", arm="right"),
            Segment(switch, switch + n2, "reach cup", "cup", arm="left"),
            Segment(switch + n2, n, "grasp cup", "cup", arm="left")]
    ch = {"ee_pose/right": np.c_[r, q], "ee_pose/left": np.c_[left, q],
          "gripper/right": gr, "gripper/left": gl,
          "objects/cube": np.tile(np.r_[cube, 1, 0, 0, 0], (n, 1)),
          "objects/cup": np.tile(np.r_[cup, 1, 0, 0, 0], (n, 1))}
    ev = [Event(0.0, "arm_switch", "right"), Event(float(t[switch]), "arm_switch", "left")]
    return Demonstration.from_arrays(t, ch, events=ev, task="bimanual_reach", seed=seed,
                                     source="teacher", annotations=segs)
