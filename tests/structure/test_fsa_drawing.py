"""The FSA drawing (Niekum et al. 2013, Fig. 3), before and after splitting."""

import pytest

from lfdkit.data.frames import Frame
from lfdkit.structure import Skill
from lfdkit.structure.fsa import FSA
from lfdkit.viz.graph import draw_fsa

from ._helpers import ARMS, OBJECTS, sequences


@pytest.mark.parametrize("before", [True, False])
def test_draw_fsa_before_and_after_splitting(before, tmp_path):
    spec = [["A", ("X", "cup"), "Y", "Y"], ["A", ("X", "cup"), "Y"],
            ["B", ("X", "plate"), "Z"], ["B", ("X", "plate"), "Z"]]
    fsa = FSA.build(sequences(spec), arms=ARMS, objects=OBJECTS)
    assert fsa.splits_
    skill = Skill("fsa", "toy", "right", [Frame.world()], {}, fsa.to_dict())
    out = tmp_path / "fsa.png"
    draw_fsa(skill, out, before=before)
    assert out.stat().st_size > 1000
    with pytest.raises(ValueError, match="draws FSA skills"):
        draw_fsa(Skill("asm", "toy", "right", [], {}, {}), tmp_path / "x.png")
