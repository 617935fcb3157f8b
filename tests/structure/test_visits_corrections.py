"""A correction records which exemplar each of the robot's visits replayed."""

from __future__ import annotations

from lfdkit.data import DemoStore
from lfdkit.execute.corrections import correction_rounds
from lfdkit.structure.niekum import learn_niekum

from ._two_arm import TwoArmWorld, teacher
from .test_corrections import right_part


def test_robot_part_names_the_replayed_exemplars(tmp_path):
    demos = [right_part(s) for s in range(3)]
    skill = learn_niekum(demos, "fsa", segmenter="truth")
    store = DemoStore(tmp_path / "d.h5")
    store.extend(demos)
    w = TwoArmWorld([0.52, -0.08, 0.02], [0.48, 0.22, 0.05])
    _, rounds = correction_rounds(skill, [(0, w, teacher(w))], demos=demos, store=store,
                                  relearn=lambda ds: learn_niekum(ds, "fsa", segmenter="truth"),
                                  max_seconds=10.0)
    assert rounds[0].demo is not None
    joined = DemoStore(tmp_path / "d.h5").read(3)
    part = joined.meta["robot_part"]
    robot = [s for s in joined.truth if s.end <= part["samples"]]
    assert len(part["visits"]) == len(robot) == len(rounds[0].rollout.names) > 0
    for (a, b, arm, j, s, e), seg in zip(part["visits"], robot, strict=True):
        assert (a, b, arm) == (seg.start, seg.end, seg.arm)
        src = [t for t in demos[j].truth if t.start == s and t.end == e]
        assert len(src) == 1 and src[0].label == seg.label     # what the robot executed
