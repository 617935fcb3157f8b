"""Synthetic demonstrations with known ground truth, for examples and tests.

``pick_and_place(seed)``: one arm reaches a cube from a random start (minimum-jerk, pause),
closes the gripper, carries the cube to a random goal, opens the gripper and retreats. The
cube's pose is recorded; ground-truth segments ("reach", "grasp", "carry", "release",
"retreat") are annotated with their frames. Sampled at ``hz``.
"""

from __future__ import annotations

import numpy as np

from lfdkit.data.demonstration import Demonstration
from lfdkit.data.segment import Segment

__all__ = ["minimum_jerk", "pick_and_place"]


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
