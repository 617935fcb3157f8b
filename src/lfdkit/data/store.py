"""HDF5 demo store, robomimic-like, with atomic appends.

Layout (``lfdkit_schema`` 1)::

    /                        attrs: lfdkit_schema (int), created_by (str)
    /data/demo_<k>/          attrs: task, seed, source; annotations, events, frames, meta as JSON
        t                    (T,) float64
        obs/ee_pose/<arm>    (T, 7)        obs/gripper/<arm>   (T, 1)
        obs/wrench/<arm>     (T, 6)        obs/joints          (T, nj)
        obs/objects/<name>   (T, 7)

Guarantees. Appending writes the new demo without rewriting the others. Every edit runs under
an exclusive lock on ``<file>.lock`` (two processes appending at once are serialised) and
through a rollback journal (:mod:`lfdkit.data.journal`): a writer killed at any point leaves
the file as it was before its edit, and the next opener restores it. Readers take a shared
lock. A file of a newer schema is refused.
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import os
from collections.abc import Iterator
from typing import Any

import h5py
import numpy as np

from lfdkit._version import __version__
from lfdkit.data.demonstration import TRUTH, Demonstration
from lfdkit.data.demoset import DemoSet
from lfdkit.data.errors import DemoError, SchemaError
from lfdkit.data.journal import JournaledFile, journal_path, rollback
from lfdkit.data.segment import Segment

__all__ = ["SCHEMA", "DemoStore", "load", "save"]

SCHEMA = 1
_META_ATTRS = ("task", "seed", "source")


@contextlib.contextmanager
def _locked(path: str, exclusive: bool) -> Iterator[None]:
    lock = path + ".lock"
    fd = os.open(lock, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        if os.path.exists(journal_path(path)):
            rollback(path)
        if not exclusive:
            fcntl.flock(fd, fcntl.LOCK_SH)
        yield
    finally:
        fcntl.flock(fd, fcntl.LOCK_UN)
        os.close(fd)


def _demo_index(name: str) -> int:
    try:
        return int(name.rsplit("_", 1)[1])
    except (IndexError, ValueError):
        return -1


def _json_attr(g: h5py.Group, key: str, default: Any, where: dict[str, str]) -> Any:
    if key not in g.attrs:
        return default
    raw = g.attrs[key]
    try:
        return json.loads(raw if isinstance(raw, str) else raw.decode())
    except (ValueError, AttributeError) as err:
        raise DemoError(f"attribute {key!r} is not valid JSON ({err})", **where) from None


def _decode(v: Any) -> Any:
    if isinstance(v, bytes):
        return v.decode()
    if isinstance(v, np.generic):
        return v.item()
    return v


class DemoStore:
    """Demonstrations in one HDF5 file, appended atomically.

    >>> import tempfile, os, numpy as np
    >>> from lfdkit.data import Demonstration, DemoStore
    >>> path = os.path.join(tempfile.mkdtemp(), "demos.h5")
    >>> pose = np.tile([0, 0, 0, 1.0, 0, 0, 0], (3, 1))
    >>> store = DemoStore(path)
    >>> store.append(Demonstration.from_arrays([0, .1, .2], {"ee_pose/right": pose}))
    'demo_0'
    >>> len(store), store.read(0).arms
    (1, ['right'])
    """

    def __init__(self, path: str | os.PathLike, *, create: bool = True) -> None:
        self.path = os.fspath(path)
        if not os.path.exists(self.path):
            if not create:
                raise DemoError("no such file", file=self.path)
            self._create()
        else:
            with _locked(self.path, exclusive=False):
                self._check_schema()

    # ---------------------------------------------------------------- helpers
    def _create(self) -> None:
        parent = os.path.dirname(os.path.abspath(self.path))
        os.makedirs(parent, exist_ok=True)
        tmp = f"{self.path}.tmp{os.getpid()}"
        with h5py.File(tmp, "w", locking=False) as f:
            f.attrs["lfdkit_schema"] = SCHEMA
            f.attrs["created_by"] = f"lfdkit {__version__}"
            f.create_group("data")
        with open(tmp, "rb+") as fh:
            os.fsync(fh.fileno())
        # Another process may have created it meanwhile: keep theirs.
        with contextlib.suppress(FileExistsError):
            os.link(tmp, self.path)
        os.remove(tmp)

    def _open_read(self) -> h5py.File:
        try:
            return h5py.File(self.path, "r", locking=False)
        except OSError as err:
            raise DemoError(f"not a readable HDF5 file ({err})", file=self.path) from None

    def _check_schema(self, f: h5py.File | None = None) -> None:
        if f is None:
            with self._open_read() as f2:
                return self._check_schema(f2)
        schema = f.attrs.get("lfdkit_schema")
        if schema is None:
            if "data" in f:
                return  # a hand-written or robomimic-style file: read what is there
            raise SchemaError("not an lfdkit demo file (no /data group)", file=self.path)
        if int(schema) > SCHEMA:
            raise SchemaError(
                f"file schema {int(schema)} is newer than this lfdkit ({__version__}) supports "
                f"(schema {SCHEMA}); upgrade lfdkit to read it", file=self.path)
        if "data" not in f:
            raise SchemaError("no /data group", file=self.path)

    @contextlib.contextmanager
    def _edit(self) -> Iterator[h5py.File]:
        """An h5py handle whose writes are journaled; committed when the block exits cleanly."""
        with _locked(self.path, exclusive=True):
            jf = JournaledFile(self.path)
            try:
                with h5py.File(jf, "r+", locking=False) as f:
                    self._check_schema(f)
                    yield f
            except BaseException:
                jf.abort()
                raise
            jf.commit()

    # ------------------------------------------------------------------ reads
    def names(self) -> list[str]:
        """Demo names in order (``demo_0``, ``demo_1``, ...)."""
        with _locked(self.path, exclusive=False), self._open_read() as f:
            return sorted(f["data"].keys(), key=lambda n: (_demo_index(n), n))

    def __len__(self) -> int:
        return len(self.names())

    def __iter__(self) -> Iterator[Demonstration]:
        for name in self.names():
            yield self.read(name)

    def read(self, key: int | str, *, validate: bool = True) -> Demonstration:
        """One demo by position or name, validated (a :class:`DemoError` names the problem)."""
        with _locked(self.path, exclusive=False), self._open_read() as f:
            self._check_schema(f)
            names = sorted(f["data"].keys(), key=lambda n: (_demo_index(n), n))
            if isinstance(key, int | np.integer):
                if not -len(names) <= key < len(names):
                    raise DemoError(f"no demo {key}: the file has {len(names)}", file=self.path)
                key = names[int(key)]
            if key not in f["data"]:
                raise DemoError(f"no demo {key!r}; has {names}", file=self.path)
            demo = self._read_group(f["data"][key], key)
        return demo.validate(file=self.path) if validate else demo

    def _read_group(self, g: h5py.Group, name: str) -> Demonstration:
        where = {"file": self.path, "demo": name}
        if "t" not in g:
            raise DemoError("no 't' dataset", **where)
        channels: dict[str, np.ndarray] = {}
        if "obs" in g:
            def visit(path: str, obj: Any) -> None:
                if isinstance(obj, h5py.Dataset):
                    channels[path] = np.asarray(obj[()], dtype=float)
            g["obs"].visititems(visit)
        meta = dict(_json_attr(g, "meta", {}, where))
        for key in _META_ATTRS:
            if key in g.attrs:
                meta[key] = _decode(g.attrs[key])
        try:
            anns = _json_attr(g, "annotations", {}, where)
            if isinstance(anns, list):
                anns = {TRUTH: anns}
            return Demonstration(
                t=np.asarray(g["t"][()], dtype=float),
                channels=channels,
                events=_json_attr(g, "events", [], where),
                annotations=anns,
                frames=_json_attr(g, "frames", {}, where),
                meta=meta,
                name=name,
            )
        except DemoError as err:
            raise err.located(**where) from None
        except (KeyError, TypeError, ValueError) as err:
            raise DemoError(f"malformed annotations, events or frames ({err})", **where) from None

    def load(self) -> DemoSet:
        """Every demo, as a :class:`DemoSet`."""
        return DemoSet(self)

    # ----------------------------------------------------------------- writes
    def append(self, demo: Demonstration) -> str:
        """Validate ``demo`` and append it atomically; returns its name (``demo_<k>``)."""
        demo.validate(file=self.path)
        with self._edit() as f:
            data = f["data"]
            k = 1 + max((_demo_index(n) for n in data.keys()), default=-1)
            name = f"demo_{k}"
            g = data.create_group(name)
            self._write_group(g, demo)
        demo.name = name
        return name

    def extend(self, demos: Any) -> list[str]:
        """Append each demo, each atomically on its own."""
        return [self.append(d) for d in demos]

    @staticmethod
    def _write_group(g: h5py.Group, demo: Demonstration) -> None:
        for key in _META_ATTRS:
            if demo.meta.get(key) is not None:
                g.attrs[key] = demo.meta[key]
        rest = {k: v for k, v in demo.meta.items() if k not in _META_ATTRS}
        g.attrs["meta"] = json.dumps(rest)
        g.attrs["annotations"] = json.dumps(
            {k: [s.to_dict() for s in v] for k, v in demo.annotations.items()})
        g.attrs["events"] = json.dumps([e.to_dict() for e in demo.events])
        g.attrs["frames"] = json.dumps({k: f.to_dict() for k, f in demo.frames.items()})
        g.create_dataset("t", data=demo.t)
        obs = g.create_group("obs")
        for cname, arr in demo.channels.items():
            obs.create_dataset(cname, data=arr, chunks=True if arr.size > 65536 else None)

    def write_annotations(self, key: int | str, method: str, segments: list[Segment]) -> None:
        """Store ``segments`` as the annotation set ``method`` of one demo, atomically.

        The ground truth (``"truth"``) is never overwritten.
        """
        if method == TRUTH:
            raise DemoError(f"refusing to overwrite the ground truth ({TRUTH!r}) of a demo",
                            file=self.path)
        demo = self.read(key)
        demo.annotations[method] = list(segments)
        demo.validate(file=self.path)
        with self._edit() as f:
            g = f["data"][demo.name]
            g.attrs["annotations"] = json.dumps(
                {k: [s.to_dict() for s in v] for k, v in demo.annotations.items()})


def save(demos: Any, path: str | os.PathLike) -> DemoStore:
    """Append every demo of ``demos`` to the store at ``path`` (created when missing)."""
    store = DemoStore(path)
    store.extend(demos)
    return store


def load(path: str | os.PathLike) -> DemoSet:
    """All demos of the store at ``path``."""
    return DemoStore(path, create=False).load()
