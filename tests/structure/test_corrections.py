"""Interactive corrections: a skill that lacks the end of the task fails, the teacher takes over,
the joined demo is stored, and the re-learned FSA (FSA-IC) performs the whole task."""

from __future__ import annotations

import numpy as np

from lfdkit.data import Demonstration, DemoStore
from lfdkit.data.segment import Event, Segment
from lfdkit.data.synthetic import bimanual_reach, minimum_jerk
from lfdkit.execute.corrections import correction_rounds
from lfdkit.execute.executor import Command
from lfdkit.execute.fsa_replay import replay
from lfdkit.structure.niekum import learn_niekum

from .test_niekum import TwoArmWorld


def right_part(seed):
    d = bimanual_reach(seed)
    switch = next(s.start for s in d.truth if s.arm == "left")
    return d.slice(0, switch)


def teacher(world):
    """Takes over: moves the left arm to the cup and closes its gripper, recording."""

    def take_over():
        rows, t0 = [world.observe()], world.t
        start = world.ee["left"].copy()
        goal = world.obj["cup"][:3]
        for p in minimum_jerk(start[:3], goal, 90)[1:]:
            rows.append(world.step(Command(pose=np.r_[p, start[3:]], gripper=1.0, arm="left")))
        n_move = len(rows)
        for _ in range(30):
            rows.append(world.step(Command(pose=np.r_[goal, start[3:]], gripper=0.0,
                                           arm="left")))
        chans = [r.channels() for r in rows]
        t = np.array([r.t for r in rows]) - t0
        demo = Demonstration.from_arrays(
            t, {k: np.stack([c[k] for c in chans]) for k in chans[0]}, task="bimanual_reach",
            source="correction", events=[Event(0.0, "arm_switch", "left")],
            annotations=[Segment(0, n_move, "reach cup", "cup", arm="left"),
                         Segment(n_move, len(rows), "grasp cup", "cup", arm="left")])
        return demo, world.success()

    return take_over


def test_correction_is_stored_and_the_relearned_fsa_completes_the_task(tmp_path):
    demos = [right_part(s) for s in range(4)]

    def relearn(ds):
        return learn_niekum(ds, "fsa", segmenter="truth")

    skill = relearn(demos)
    fresh = TwoArmWorld([0.5, -0.1, 0.02], [0.5, 0.2, 0.05])
    assert not replay(skill, fresh, max_seconds=10.0).success   # it never learned the cup
    store = DemoStore(tmp_path / "d.h5")
    store.extend(demos)
    layouts = []
    for cube, cup in (([0.52, -0.08, 0.02], [0.48, 0.22, 0.05]),
                      ([0.47, -0.12, 0.02], [0.53, 0.18, 0.05])):
        w = TwoArmWorld(cube, cup)
        layouts.append((len(layouts), w, teacher(w)))
    new, rounds = correction_rounds(skill, layouts, relearn=relearn, demos=demos, store=store,
                                    max_seconds=10.0)
    assert rounds[0].demo is not None and rounds[0].corrected
    assert len(DemoStore(tmp_path / "d.h5")) == 4 + sum(r.demo is not None for r in rounds)
    joined = DemoStore(tmp_path / "d.h5").read(4)
    assert joined.source == "correction" and joined.meta["initial_arm"] == "right"
    assert [e.arm for e in joined.events if e.kind == "arm_switch"] == ["left"]
    for cube, cup in (([0.55, -0.05, 0.02], [0.45, 0.25, 0.05]),
                      ([0.49, -0.14, 0.02], [0.51, 0.17, 0.05])):
        r = replay(new, TwoArmWorld(cube, cup), max_seconds=10.0)
        assert r.success, (r.reason, r.names)
