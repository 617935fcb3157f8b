"""Skill structure: when to run which primitive (sequence graph, FSA, ASM) and the Skill file."""

from lfdkit.structure.asm import ASM
from lfdkit.structure.exemplar import Exemplar, exemplars_from_demos, observation_features
from lfdkit.structure.fsa import FSA
from lfdkit.structure.sequence_graph import END, SequenceGraph, state_features
from lfdkit.structure.skill import SKILL_SCHEMA, Skill, SkillError

__all__ = ["ASM", "END", "FSA", "SKILL_SCHEMA", "Exemplar", "SequenceGraph", "Skill",
           "SkillError", "exemplars_from_demos", "observation_features", "state_features"]
