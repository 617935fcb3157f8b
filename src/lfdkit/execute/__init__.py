"""The reactive executor: observe -> decide node -> primitives -> command -> world."""

from lfdkit.execute.executor import REASONS, Rollout, World, execute

__all__ = ["REASONS", "Rollout", "World", "execute"]
