"""Interactive corrections: a skill that lacks the end of the task fails, the teacher takes over,
the joined demo is stored, and the re-learned FSA (FSA-IC) performs the whole task."""

from __future__ import annotations

import numpy as np
import pytest

from lfdkit.data import DemoStore
from lfdkit.data.synthetic import bimanual_reach
from lfdkit.execute.corrections import correction_rounds
from lfdkit.execute.fsa_replay import replay
from lfdkit.structure.niekum import learn_niekum

from ._two_arm import TwoArmWorld, teacher


def right_part(seed):
    d = bimanual_reach(seed)
    switch = next(s.start for s in d.truth if s.arm == "left")
    return d.slice(0, switch)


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


def _layouts():
    out = []
    for cube, cup in (([0.52, -0.08, 0.02], [0.48, 0.22, 0.05]),
                      ([0.47, -0.12, 0.02], [0.53, 0.18, 0.05])):
        w = TwoArmWorld(cube, cup)
        out.append((len(out), w, teacher(w)))
    return out


def test_relearning_after_corrections_is_deterministic(tmp_path):
    demos = [right_part(s) for s in range(3)]

    def relearn(ds):
        return learn_niekum(ds, "fsa", params={"n_iter": 40}, random_state=7)

    skills = []
    for k in range(2):
        new, _ = correction_rounds(relearn(demos), _layouts(), relearn=relearn, demos=demos,
                                   max_seconds=10.0)
        new.save(tmp_path / str(k))
        skills.append((tmp_path / str(k) / "skill.json").read_text())
    assert skills[0] == skills[1]


CHILD = """
import os, sys
sys.path.insert(0, sys.argv[2])
from _two_arm import TwoArmWorld, teacher
from lfdkit.data import DemoStore, journal
from lfdkit.data.synthetic import bimanual_reach
from lfdkit.execute.corrections import correction_rounds
from lfdkit.structure.niekum import learn_niekum

store = DemoStore(sys.argv[1])
demos = list(store.load())
skill = learn_niekum(demos, "fsa", segmenter="truth")
orig = journal.JournaledFile.write
count = [0]
def write(self, b):
    count[0] += 1
    if count[0] > int(sys.argv[3]):
        os._exit(9)              # killed in the middle of appending the correction
    return orig(self, b)
journal.JournaledFile.write = write
w = TwoArmWorld([0.52, -0.08, 0.02], [0.48, 0.22, 0.05])
correction_rounds(skill, [(0, w, teacher(w))], demos=demos, store=store,
                  relearn=lambda ds: skill, max_seconds=10.0)
print("finished")
"""


@pytest.mark.parametrize("writes", [0, 2, 8])
def test_a_correction_killed_while_being_appended_leaves_the_store_valid(tmp_path, writes):
    import pathlib
    import subprocess
    import sys

    path = tmp_path / "d.h5"
    demos = [right_part(s) for s in range(3)]
    DemoStore(path).extend(demos)
    here = pathlib.Path(__file__).parent
    child = subprocess.run([sys.executable, "-c", CHILD, str(path), str(here), str(writes)],
                           capture_output=True, text=True, timeout=300)
    assert child.returncode == 9, child.stderr
    store = DemoStore(path)
    assert len(store) == 3
    for a, b in zip(demos, store.load(), strict=True):
        assert np.array_equal(a.channels["ee_pose/right"], b.channels["ee_pose/right"])
    store.append(demos[0])              # and the file takes the next correction
    assert len(DemoStore(path)) == 4
