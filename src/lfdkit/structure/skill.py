"""A learned skill and its file format: a directory of JSON and NumPy ``.npz`` (no pickle).

Layout (``skill_schema`` 1)::

    SKILL_DIR/skill.json   {"skill_schema": 1, "lfdkit_version", "kind", "task", "arm",
                            "frames": [...], "primitives": {...}, "structure": {...}, "meta"}
    SKILL_DIR/arrays.npz   every array of the above, keyed by its path ("structure/mean");
                           in the JSON an array is {"$array": "<key>"}

Loading never runs code from the file: JSON is parsed, the ``.npz`` is read with
``allow_pickle=False``, and every field is checked; a missing or malformed field raises
:class:`SkillError` naming it.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from lfdkit._version import __version__
from lfdkit.data.frames import Frame
from lfdkit.errors import LfdkitError

__all__ = ["SKILL_SCHEMA", "Skill", "SkillError"]

SKILL_SCHEMA = 1
KINDS = ("sequence_graph", "fsa", "asm")


class SkillError(LfdkitError):
    """A skill directory is missing, of a newer schema, or has a bad field."""


def _split_arrays(obj: Any, path: str, arrays: dict[str, np.ndarray]) -> Any:
    if isinstance(obj, np.ndarray):
        arrays[path] = obj
        return {"$array": path}
    prefix = f"{path}/" if path else ""
    if isinstance(obj, dict):
        return {str(k): _split_arrays(v, f"{prefix}{k}", arrays) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_split_arrays(v, f"{prefix}{i}", arrays) for i, v in enumerate(obj)]
    if isinstance(obj, np.generic):
        return obj.item()
    return obj


def _join_arrays(obj: Any, arrays: Any, where: str) -> Any:
    if isinstance(obj, dict):
        if set(obj) == {"$array"}:
            key = obj["$array"]
            if key not in arrays:
                raise SkillError(f"field {where!r}: array {key!r} missing from arrays.npz")
            return np.asarray(arrays[key])
        return {k: _join_arrays(v, arrays, f"{where}.{k}") for k, v in obj.items()}
    if isinstance(obj, list):
        return [_join_arrays(v, arrays, f"{where}[{i}]") for i, v in enumerate(obj)]
    return obj


@dataclass
class Skill:
    """Primitives, structure, frames and metadata of a learned skill.

    Attributes
    ----------
    kind : "sequence_graph" (Manschitz et al. 2020), "fsa" or "asm" (Niekum et al. 2013).
    task : the task it performs (a name of :mod:`lfdkit.sim.tasks`, or any string).
    arm : the arm it drives.
    frames : the coordinate frames its primitives and features use.
    primitives : entity -> label -> the primitive's dict (``to_dict`` of its class).
    structure : the structure's dict (e.g. :meth:`SequenceGraph.to_dict`).
    meta : demo seeds, segmentation details, anything JSON-serialisable.
    """

    kind: str
    task: str
    arm: str
    frames: list[Frame]
    primitives: dict[str, dict[str, dict[str, Any]]]
    structure: dict[str, Any]
    meta: dict[str, Any] = field(default_factory=dict)
    lfdkit_version: str = __version__

    def frame(self, name: str) -> Frame:
        for f in self.frames:
            if f.name == name:
                return f
        raise SkillError(f"skill has no frame {name!r}; frames: {[f.name for f in self.frames]}")

    # ------------------------------------------------------------------ files
    def to_dict(self) -> dict[str, Any]:
        return {"skill_schema": SKILL_SCHEMA, "lfdkit_version": self.lfdkit_version,
                "kind": self.kind, "task": self.task, "arm": self.arm,
                "frames": [f.to_dict() for f in self.frames], "primitives": self.primitives,
                "structure": self.structure, "meta": self.meta}

    def save(self, path: str | os.PathLike) -> Path:
        """Write ``path/skill.json`` and ``path/arrays.npz`` (each replaced atomically)."""
        path = Path(path)
        path.mkdir(parents=True, exist_ok=True)
        arrays: dict[str, np.ndarray] = {}
        doc = _split_arrays(self.to_dict(), "", arrays)
        tmp = path / f"arrays.npz.tmp{os.getpid()}"
        with open(tmp, "wb") as fh:
            np.savez(fh, **arrays)
        os.replace(tmp, path / "arrays.npz")
        tmpj = path / f"skill.json.tmp{os.getpid()}"
        tmpj.write_text(json.dumps(doc, indent=1))
        os.replace(tmpj, path / "skill.json")
        return path

    @classmethod
    def load(cls, path: str | os.PathLike) -> Skill:
        """Read a skill directory; :class:`SkillError` names what is wrong."""
        path = Path(path)
        jpath = path / "skill.json"
        if not jpath.exists():
            raise SkillError(f"{path}: not a skill directory (no skill.json)")
        try:
            doc = json.loads(jpath.read_text())
        except ValueError as err:
            raise SkillError(f"{jpath}: not valid JSON ({err})") from None
        if not isinstance(doc, dict):
            raise SkillError(f"{jpath}: expected a JSON object")
        schema = doc.get("skill_schema")
        if not isinstance(schema, int):
            raise SkillError(f"{jpath}: field 'skill_schema' missing or not an integer")
        if schema > SKILL_SCHEMA:
            raise SkillError(f"{jpath}: skill schema {schema} is newer than this lfdkit "
                             f"({__version__}, schema {SKILL_SCHEMA}) supports; upgrade lfdkit")
        try:
            with np.load(path / "arrays.npz", allow_pickle=False) as npz:
                arrays = {k: npz[k] for k in npz.files}
        except (OSError, ValueError) as err:
            raise SkillError(f"{path / 'arrays.npz'}: cannot read ({err})") from None
        doc = _join_arrays(doc, arrays, "skill")
        for key, typ in (("kind", str), ("task", str), ("arm", str), ("frames", list),
                         ("primitives", dict), ("structure", dict)):
            if not isinstance(doc.get(key), typ):
                raise SkillError(f"{jpath}: field {key!r} missing or not a {typ.__name__}")
        if doc["kind"] not in KINDS:
            raise SkillError(f"{jpath}: field 'kind' is {doc['kind']!r}, not one of {KINDS}")
        frames = []
        for i, f in enumerate(doc["frames"]):
            try:
                frames.append(Frame.from_dict(f))
            except (KeyError, TypeError, ValueError) as err:
                raise SkillError(f"{jpath}: field 'frames[{i}]' is malformed ({err})") from None
        skill = cls(doc["kind"], doc["task"], doc["arm"], frames, doc["primitives"],
                    doc["structure"], dict(doc.get("meta", {})),
                    str(doc.get("lfdkit_version", "?")))
        skill.check(str(jpath))
        return skill

    def check(self, where: str = "skill") -> None:
        """Build every part once, so that a bad field fails at load time, not mid-replay."""
        from lfdkit.execute.primitives import build_primitive

        names = {f.name for f in self.frames}
        for entity, mps in self.primitives.items():
            for label, d in mps.items():
                try:
                    mp = build_primitive(entity, d)
                except (KeyError, TypeError, ValueError) as err:
                    raise SkillError(f"{where}: field 'primitives.{entity}.{label}' is "
                                     f"malformed ({err})") from None
                if mp.frame_name not in names:
                    raise SkillError(f"{where}: field 'primitives.{entity}.{label}.frame' "
                                     f"names unknown frame {mp.frame_name!r}")
        if self.kind in ("fsa", "asm"):
            from lfdkit.structure.asm import ASM
            from lfdkit.structure.exemplar import StructureError
            from lfdkit.structure.fsa import FSA

            try:
                (FSA if self.kind == "fsa" else ASM).from_dict(self.structure)
            except StructureError as err:
                raise SkillError(f"{where}: field 'structure.{err.field}' is malformed "
                                 f"({err.message})") from None
            except (KeyError, TypeError, ValueError) as err:
                raise SkillError(f"{where}: field 'structure' is malformed ({err})") from None
        if self.kind == "sequence_graph":
            from lfdkit.structure.sequence_graph import SequenceGraph

            try:
                g = SequenceGraph.from_dict(self.structure)
            except (KeyError, TypeError, ValueError) as err:
                raise SkillError(f"{where}: field 'structure' is malformed ({err})") from None
            for i, node in enumerate(g.nodes_):
                for entity, label in node.items():
                    if label not in self.primitives.get(entity, {}):
                        raise SkillError(f"{where}: field 'structure.nodes[{i}].{entity}' "
                                         f"names unknown primitive {label!r}")
