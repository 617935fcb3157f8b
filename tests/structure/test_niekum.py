"""The Niekum pipeline end to end on a synthetic two-arm task: segment per arm, build the FSA
(or ASM), save, load and replay into moved object frames."""

from __future__ import annotations

import numpy as np
import pytest

from lfdkit.data.synthetic import bimanual_reach
from lfdkit.errors import LfdkitError
from lfdkit.execute.fsa_replay import replay
from lfdkit.sim.types import Observation
from lfdkit.structure.niekum import learn_niekum
from lfdkit.structure.skill import Skill

DOWN = np.array([0.0, 1.0, 0.0, 0.0])


class TwoArmWorld:
    """Kinematic arms (they go where commanded); success = each gripper closed within 1.5 cm of
    its object (right: cube, left: cup)."""

    dt = 0.01

    def __init__(self, cube, cup):
        self.obj = {"cube": np.r_[cube, 1, 0, 0, 0], "cup": np.r_[cup, 1, 0, 0, 0]}
        self.ee = {"right": np.r_[0.3, -0.3, 0.4, DOWN], "left": np.r_[0.3, 0.3, 0.4, DOWN]}
        self.grip = {"right": 1.0, "left": 1.0}
        self.t = 0.0

    def observe(self):
        return Observation(self.t, {a: p.copy() for a, p in self.ee.items()}, dict(self.grip),
                           {a: np.zeros(6) for a in self.ee}, np.zeros(2),
                           {k: v.copy() for k, v in self.obj.items()})

    def step(self, cmd):
        self.ee[cmd.arm] = np.asarray(cmd.pose, float).copy()
        self.grip[cmd.arm] = float(cmd.gripper)
        self.t += self.dt
        return self.observe()

    def frame_pose(self, name):
        return self.obj[name].copy() if name in self.obj else np.r_[0, 0, 0, 1.0, 0, 0, 0]

    def held(self, arm, obj):
        return self.grip[arm] < 0.5 and np.linalg.norm(self.ee[arm][:3] - self.obj[obj][:3]) \
            < 0.015

    def success(self):
        return self.held("right", "cube") and self.held("left", "cup")


@pytest.fixture(scope="module")
def demos():
    return [bimanual_reach(s) for s in range(4)]


@pytest.mark.parametrize("segmenter", ["truth", "bparhmm"])
def test_fsa_learned_from_unsegmented_demos_reaches_moved_objects(demos, segmenter, tmp_path):
    skill = learn_niekum(demos, "fsa", segmenter=segmenter, params={"n_iter": 150},
                         random_state=0)
    # Each arm's motion categories stay on that arm; the approach heads for its own object.
    frames = skill.meta["segmentation"]["frames"]
    assert all(lab.split(":")[0] in ("left", "right") for lab in frames)
    skill.save(tmp_path / "s")
    loaded = Skill.load(tmp_path / "s")
    for cube, cup in (([0.55, -0.05, 0.02], [0.45, 0.25, 0.05]),
                      ([0.47, -0.15, 0.02], [0.52, 0.16, 0.05])):
        world = TwoArmWorld(cube, cup)
        r = replay(loaded, world, max_seconds=10.0)
        assert r.success, (segmenter, r.reason, r.names)
        assert r.demo is not None and [e.arm for e in r.demo.events] == ["left"]


def test_same_seed_same_skill(demos, tmp_path):
    a = learn_niekum(demos, "fsa", params={"n_iter": 40}, random_state=5)
    b = learn_niekum(demos, "fsa", params={"n_iter": 40}, random_state=5)
    a.save(tmp_path / "a")
    b.save(tmp_path / "b")
    assert (tmp_path / "a" / "skill.json").read_text() == (tmp_path / "b" / "skill.json"
                                                             ).read_text()
    with np.load(tmp_path / "a" / "arrays.npz") as x, np.load(tmp_path / "b" / "arrays.npz") as y:
        assert sorted(x.files) == sorted(y.files)
        assert all(np.array_equal(x[k], y[k]) for k in x.files)


def test_basic_and_asm_kinds_and_bad_method(demos):
    assert learn_niekum(demos, "fsa-basic", segmenter="truth").kind == "fsa"
    assert learn_niekum(demos, "asm", segmenter="truth").kind == "asm"
    with pytest.raises(LfdkitError, match="unknown method"):
        learn_niekum(demos, "hmm")
