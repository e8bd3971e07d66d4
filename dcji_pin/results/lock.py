"""One writer per output folder: a lock file beside it that names the holder's pid.

``dcji-pin plan --out DIR`` and ``dcji-pin sweep --out DIR`` (and :func:`dcji_pin.save_plan`,
:func:`dcji_pin.studies.sweep.run.run_sweep`) hold :func:`folder_lock` on DIR while they
write it: a second writer of the same folder is refused at once with
:class:`~dcji_pin.errors.FolderLocked` naming the holder, instead of mixing two runs' files.

The lock is ``.DIR.lock`` in DIR's parent (DIR itself is replaced when a plan is saved),
held by ``fcntl.flock``: the kernel releases it when its process ends, however it ends, so
a lock file left by a killed run is stale by construction and the next writer takes it
over. The file holds the holder's pid, host and command for the message; it is removed on
release. Where ``fcntl`` is missing the file is created exclusively instead, and one whose
pid no longer runs on this host counts as stale. Within one process the lock is re-entrant
(the CLI holds it around planning and saving, ``save_plan`` takes it again).
"""

from __future__ import annotations

import contextlib
import os
import socket
import sys
from collections.abc import Iterator
from pathlib import Path

from ..errors import FolderLocked

try:
    import fcntl
except ImportError:  # pragma: no cover - not on POSIX
    fcntl = None

__all__ = ["folder_lock", "lock_path"]

_HELD: dict[Path, int] = {}
"""Locks this process holds: path → nesting depth."""


def lock_path(folder: str | os.PathLike) -> Path:
    """The lock file of ``folder``: ``.<name>.lock`` beside it."""
    folder = Path(folder).expanduser().resolve()
    return folder.parent / f".{folder.name}.lock"


def _holder(path: Path) -> tuple[int | None, str]:
    """(pid, 'pid N on HOST: COMMAND') of the lock file's holder, as far as it says."""
    try:
        words = path.read_text(encoding="utf-8", errors="replace").split("\n", 2)
        pid = int(words[0])
    except (OSError, ValueError, IndexError):
        return None, "another process"
    host = words[1] if len(words) > 1 else "?"
    command = words[2].strip() if len(words) > 2 else ""
    return pid, f"pid {pid} on {host}" + (f" ({command[:120]})" if command else "")


def _record() -> bytes:
    command = " ".join([Path(sys.argv[0]).name, *sys.argv[1:]]) if sys.argv else ""
    return f"{os.getpid()}\n{socket.gethostname()}\n{command}\n".encode()


def _acquire_flock(path: Path, folder: Path) -> int:
    while True:
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(fd)
            raise FolderLocked(folder, path, *_holder(path)) from None
        try:
            same = os.fstat(fd).st_ino == os.stat(path).st_ino
        except FileNotFoundError:
            same = False
        if same:  # not a file its last holder removed while we waited for it
            os.ftruncate(fd, 0)
            os.write(fd, _record())
            return fd
        os.close(fd)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _acquire_exclusive(path: Path, folder: Path) -> int:  # pragma: no cover - no fcntl
    for _ in range(3):
        try:
            fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_EXCL, 0o644)
        except FileExistsError:
            pid, who = _holder(path)
            host = path.read_text(errors="replace").split("\n")[1:2]
            if pid is not None and host == [socket.gethostname()] and not _alive(pid):
                with contextlib.suppress(FileNotFoundError):
                    path.unlink()  # a stale lock of a process that no longer runs
                continue
            raise FolderLocked(folder, path, pid, who) from None
        os.write(fd, _record())
        return fd
    raise FolderLocked(folder, path, None, "another process")


@contextlib.contextmanager
def folder_lock(folder: str | os.PathLike) -> Iterator[Path]:
    """Hold the writer lock of ``folder`` for the block; yields the lock file's path.

    The folder's parent is created if missing (and removed again when the block created
    it and left it empty).

    Raises:
        FolderLocked: another process holds it (its pid, host and command in the message).
    """
    folder = Path(folder).expanduser().resolve()
    path = lock_path(folder)
    if path in _HELD:
        _HELD[path] += 1
        try:
            yield path
        finally:
            _HELD[path] -= 1
        return
    made = [p for p in (folder.parent, *folder.parent.parents) if not p.exists()]
    folder.parent.mkdir(parents=True, exist_ok=True)
    fd = (_acquire_flock if fcntl is not None else _acquire_exclusive)(path, folder)
    _HELD[path] = 1
    try:
        yield path
    finally:
        del _HELD[path]
        with contextlib.suppress(FileNotFoundError):
            path.unlink()
        os.close(fd)
        for p in made:  # innermost first
            with contextlib.suppress(OSError):
                p.rmdir()
