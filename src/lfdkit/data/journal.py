"""A rollback journal that makes in-place edits of a file atomic (written here: h5py has none).

HDF5 updates metadata in place when a group gains a member, so a writer killed mid-append can
leave an unreadable file. :class:`JournaledFile` is the file object h5py writes through (its
``fileobj`` driver): before the first write to any page of the file's original extent, the
page's original bytes go to ``<file>.journal`` and are flushed to disk (``fsync``); writes past
the original end need no copy. :meth:`JournaledFile.commit` syncs the file and deletes the
journal: that deletion is the commit point. :func:`rollback` (run by every opener while it holds
the lock) restores the saved pages and truncates to the original length, so the file is exactly
what it was before the interrupted edit. This is SQLite's rollback-journal scheme.

Journal layout: ``MAGIC (8 bytes) | original size (u64) | records``; a record is
``offset (u64) | length (u32) | crc32 (u32) | bytes``. A torn last record is ignored (its page
was never overwritten, because the record is synced before the page is written).
"""

from __future__ import annotations

import os
import struct
import zlib

__all__ = ["JournaledFile", "journal_path", "rollback"]

MAGIC = b"LFDJRNL1"
PAGE = 4096
_HEAD = struct.Struct("<8sQ")
_REC = struct.Struct("<QII")


def journal_path(path: str | os.PathLike) -> str:
    return os.fspath(path) + ".journal"


def _fsync_dir(path: str) -> None:
    fd = os.open(os.path.dirname(os.path.abspath(path)) or ".", os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def rollback(path: str | os.PathLike) -> bool:
    """Undo an interrupted edit of ``path`` if a journal is present. Returns whether it did.

    The caller must hold the file's exclusive lock. Idempotent: a crash during rollback is
    repaired by the next rollback.
    """
    jpath = journal_path(path)
    if not os.path.exists(jpath):
        return False
    with open(jpath, "rb") as j:
        data = j.read()
    if len(data) < _HEAD.size or data[:8] != MAGIC:
        # The header never reached the disk, so the file was never touched.
        os.remove(jpath)
        _fsync_dir(jpath)
        return True
    _, size = _HEAD.unpack_from(data)
    pos = _HEAD.size
    with open(path, "r+b") as f:
        while pos + _REC.size <= len(data):
            offset, length, crc = _REC.unpack_from(data, pos)
            body = data[pos + _REC.size: pos + _REC.size + length]
            if len(body) < length or zlib.crc32(body) != crc:
                break
            f.seek(offset)
            f.write(body)
            pos += _REC.size + length
        f.truncate(size)
        f.flush()
        os.fsync(f.fileno())
    os.remove(jpath)
    _fsync_dir(jpath)
    return True


class JournaledFile:
    """A read/write binary file whose edits can be rolled back until :meth:`commit`.

    Provides what h5py's ``fileobj`` driver calls: ``read``, ``readinto``, ``write``, ``seek``,
    ``tell``, ``truncate``, ``flush``.
    """

    def __init__(self, path: str | os.PathLike) -> None:
        self.path = os.fspath(path)
        self._f = open(self.path, "r+b")  # noqa: SIM115 - closed in commit/close
        self._size = os.fstat(self._f.fileno()).st_size
        self._saved: set[int] = set()
        self._j = open(journal_path(self.path), "wb")  # noqa: SIM115
        self._j.write(_HEAD.pack(MAGIC, self._size))
        self._sync_journal()
        _fsync_dir(self.path)
        self.closed = False

    def _sync_journal(self) -> None:
        self._j.flush()
        os.fsync(self._j.fileno())

    def _save(self, start: int, stop: int) -> None:
        """Journal the original bytes of every unsaved page overlapping [start, stop)."""
        stop = min(stop, self._size)
        if start >= stop:
            return
        pages = [p for p in range(start // PAGE, (stop - 1) // PAGE + 1) if p not in self._saved]
        if not pages:
            return
        here = self._f.tell()
        for p in pages:
            self._f.seek(p * PAGE)
            body = self._f.read(min(PAGE, self._size - p * PAGE))
            self._j.write(_REC.pack(p * PAGE, len(body), zlib.crc32(body)))
            self._j.write(body)
            self._saved.add(p)
        self._sync_journal()
        self._f.seek(here)

    # -- the file protocol h5py uses
    def read(self, n: int = -1) -> bytes:
        return self._f.read(n)

    def readinto(self, b) -> int:
        return self._f.readinto(b)

    def write(self, b) -> int:
        pos = self._f.tell()
        self._save(pos, pos + len(memoryview(b)))
        return self._f.write(b)

    def seek(self, offset: int, whence: int = 0) -> int:
        return self._f.seek(offset, whence)

    def tell(self) -> int:
        return self._f.tell()

    def truncate(self, size: int | None = None) -> int:
        size = self._f.tell() if size is None else size
        self._save(size, self._size)
        return self._f.truncate(size)

    def flush(self) -> None:
        self._f.flush()

    def seekable(self) -> bool:
        return True

    def readable(self) -> bool:
        return True

    def writable(self) -> bool:
        return True

    def commit(self) -> None:
        """Make the edits durable and drop the journal (the commit point)."""
        self._f.flush()
        os.fsync(self._f.fileno())
        self._f.close()
        self._j.close()
        os.remove(journal_path(self.path))
        _fsync_dir(self.path)
        self.closed = True

    def abort(self) -> None:
        """Close without committing and restore the original file."""
        if self.closed:
            return
        self._f.close()
        self._j.close()
        self.closed = True
        rollback(self.path)
