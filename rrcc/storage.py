"""Files that a kill, a full disk or a second writer cannot corrupt.

Every file is written whole to ``NAME.tmp`` beside it, flushed to the disk and put
in place by one ``os.replace``, then the folder is flushed: a reader finds the old
file or the new one, never half of one. An append (a seed's ``episodes.csv``) is
committed by the checkpoint that records its new length; whatever lies beyond
that length was never committed and is cut off on ``--resume``. A process killed
between writing a temporary and replacing leaves that ``NAME.tmp``, which nothing
reads and the next start of that seed removes.

A run folder is locked with ``flock`` by the process that writes it; the workers
it forks share the lock, and the kernel drops it when the last of them exits, so
a second live writer is refused and a dead one never blocks ``--resume``.

A full disk (ENOSPC, EDQUOT) is a ``DiskFull`` naming the file being written; the
temporary is removed and the file it would have replaced is kept.

Fault injection, for the tests (docs/reliability.md): with ``RRCC_FAULT=kill-at:N``
a process SIGKILLs itself at its N-th file operation (each write, flush to disk,
replace and folder flush counts one), with ``RRCC_FAULT=enospc-at:N`` that
operation fails with ENOSPC. Unset, it costs one dictionary look-up per operation.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import os
import shutil
import signal
from collections.abc import Callable, Iterator
from pathlib import Path

FAULT_ENV = "RRCC_FAULT"
LOCK = ".rrcc.lock"
TEMPORARY = ".tmp"
_FULL = (errno.ENOSPC, errno.EDQUOT)


class RunError(Exception):
    """A run that cannot go on: its folder is in use, a worker died, the disk is full,
    the learning diverged. The message says what happened, where, and what was kept."""


class DiskFull(RunError):
    """No space left on the device while writing ``path``; the message ends with what to do
    (``then``: continue the run with --resume, unless the caller knows better)."""

    def __init__(
        self,
        path: Path,
        err: OSError,
        kept: str = "that file was not changed and its temporary was removed",
        then: str = "continue with --resume",
    ):
        self.path, self.error = Path(path), err
        try:
            free = f"{shutil.disk_usage(self.path.parent).free:,} bytes free there"
        except OSError:
            free = "free space unknown"
        super().__init__(
            f"no space left on the device writing {self.path} ({os.strerror(err.errno)}; {free}): "
            f"{kept}; free some space and {then}"
        )


_operations = 0


def fault_point(path: Path) -> None:
    """Count one file operation on ``path``; act on ``RRCC_FAULT`` when it names this one."""
    fault = os.environ.get(FAULT_ENV)
    if not fault:
        return
    global _operations
    _operations += 1
    kind, _, at = fault.partition(":")
    if not at.isdigit() or kind not in ("kill-at", "enospc-at"):
        raise ValueError(f"{FAULT_ENV}: expected kill-at:N or enospc-at:N, found {fault!r}")
    if _operations == int(at):
        if kind == "kill-at":
            os.kill(os.getpid(), signal.SIGKILL)
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(path))


def operations() -> int:
    """File operations counted so far in this process (with ``RRCC_FAULT`` set)."""
    return _operations


def is_full(err: OSError) -> bool:
    return err.errno in _FULL


@contextlib.contextmanager
def writing(path: Path, kept: str | None = None) -> Iterator[None]:
    """Turn a full disk while writing ``path`` into a ``DiskFull`` naming it (and ``kept``,
    what is kept of it)."""
    try:
        yield
    except OSError as err:
        if err.errno in _FULL:
            raise (DiskFull(path, err) if kept is None else DiskFull(path, err, kept)) from None
        raise


def temporary(path: Path) -> Path:
    return path.with_name(path.name + TEMPORARY)


def replace(path: Path, write: Callable[[Path], None]) -> None:
    """Write ``path`` whole: ``write(temporary)``, flush it to disk, replace, flush the folder."""
    tmp = temporary(path)
    try:
        with writing(path):
            fault_point(tmp)
            write(tmp)
            fault_point(tmp)
            _fsync_file(tmp)
            fault_point(path)
            os.replace(tmp, path)
            fault_point(path.parent)
            fsync_folder(path.parent)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def replace_bytes(path: Path, data: bytes) -> None:
    replace(path, lambda tmp: tmp.write_bytes(data))


def append(path: Path, committed: int, data: bytes) -> int:
    """Cut ``path`` to its ``committed`` length (what a checkpoint recorded), append
    ``data``, flush to disk; the new length."""
    with writing(path, "what was appended since the last checkpoint is dropped on --resume"):
        fault_point(path)
        with open(path, "r+b" if path.exists() else "w+b") as fh:
            fh.truncate(committed)
            fh.seek(committed)
            fh.write(data)
            fh.flush()
            fault_point(path)
            os.fsync(fh.fileno())
    return committed + len(data)


def cut(path: Path, committed: int) -> None:
    """Drop what lies beyond ``committed`` bytes of ``path`` (never committed by a checkpoint)."""
    with open(path, "r+b") as fh:
        fh.truncate(committed)


def remove_temporaries(folder: Path) -> list[Path]:
    """Remove the ``*.tmp`` files a killed writer left in ``folder``; the ones removed."""
    found = sorted(folder.glob(f"*{TEMPORARY}"))
    for tmp in found:
        tmp.unlink(missing_ok=True)
    return found


def _fsync_file(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def fsync_folder(folder: Path) -> None:
    """Flush a folder's entries (a rename is durable only then)."""
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:  # a platform without directory handles
        return
    try:
        os.fsync(fd)
    except OSError as err:
        if err.errno in _FULL:
            raise
    finally:
        os.close(fd)


@contextlib.contextmanager
def lock(folder: Path) -> Iterator[None]:
    """Hold ``folder``'s lock while the block runs (and in any process forked meanwhile,
    until it exits); ``RunError`` naming the holder's pid if a live process holds it."""
    path = folder / LOCK
    with writing(path):
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        holder = os.pread(fd, 32, 0).decode(errors="replace").strip() or "unknown"
        os.close(fd)
        raise RunError(
            f"{folder} is in use: another rrcc process (pid {holder}) is writing this run "
            f"(it holds {path}); wait for it to end, or stop it and continue with --resume"
        ) from None
    try:
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        yield
    finally:
        os.close(fd)


def is_locked(folder: Path) -> bool:
    """Whether a live process holds ``folder``'s lock."""
    path = folder / LOCK
    if not path.exists():
        return False
    fd = os.open(path, os.O_RDONLY)
    try:
        fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
    except BlockingIOError:
        return True
    finally:
        os.close(fd)
    return False
