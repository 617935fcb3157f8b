"""Skill structure: when to run which primitive (sequence graph, FSA, ASM) and the Skill file."""

from lfdkit.structure.sequence_graph import END, SequenceGraph, state_features
from lfdkit.structure.skill import SKILL_SCHEMA, Skill, SkillError

__all__ = ["END", "SKILL_SCHEMA", "SequenceGraph", "Skill", "SkillError", "state_features"]
