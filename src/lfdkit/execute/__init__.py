"""The reactive executor: observe -> decide node -> primitives -> command -> world."""

from lfdkit.execute.executor import REASONS, Rollout, World, execute
from lfdkit.execute.fsa_replay import FSA_REASONS, FSARollout, replay

__all__ = ["FSA_REASONS", "REASONS", "FSARollout", "Rollout", "World", "execute", "replay"]
