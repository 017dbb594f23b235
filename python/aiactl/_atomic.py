"""Atomic writing: single files (temporary file, then rename) and whole output folders.

Output folders (every verb's ``--out DIR``)
-------------------------------------------
:class:`OutputFolder` writes a folder as a whole:

* it is assembled in a hidden staging folder beside the target
  (``.DIR.staging-<random>``) and swapped in at the end -- with one atomic
  ``renameat2(RENAME_EXCHANGE)`` where the file system has it (Linux), else
  with two renames after which an interrupted swap is repaired by the next
  run -- so a reader sees the old folder or the new one, never a mixture, and a
  failed, interrupted (Ctrl-C) or killed run leaves the old folder as it was;
* a lock (``.DIR.lock`` beside the target, ``flock``) is held from the start
  of the run to the swap: a second writer to the same folder is refused with
  a message (exit 2) instead of silently winning;
* leftovers of killed runs (staging and old folders) are removed by the next
  run on the same folder, under the lock;
* an existing folder is replaced only if aiactl wrote it (it carries the
  :data:`MARKER` file) or it is empty; a file in its place is refused;
* a symbolic link ``DIR`` is followed: the folder it points to is replaced and
  the link is kept;
* files get mode 0666 and folders 0777, less the umask (0644 / 0755 usually),
  whatever the library that wrote them chose.

Single files
------------
:func:`atomic_write_bytes` writes a temporary file in the target's folder and
renames it over the target; a symbolic link is written through (its target is
replaced, the link kept).
"""

from __future__ import annotations

import contextlib
import ctypes
import errno
import os
import shutil
import tempfile
import time
from pathlib import Path
from types import TracebackType
from typing import Iterator

from .errors import ConfigError

try:  # POSIX; elsewhere the lock is an O_EXCL file
    import fcntl
except ImportError:  # pragma: no cover - not on Linux
    fcntl = None  # type: ignore[assignment]

__all__ = ["MARKER", "OutputFolder", "lock_target", "atomic_write_bytes", "atomic_write_text", "file_mode", "dir_mode"]

#: Marker file of a folder written by aiactl (such a folder may be replaced).
MARKER = ".aiactl-results"


def _umask() -> int:
    try:  # Linux >= 4.7: read without changing it (thread-safe)
        with open("/proc/self/status", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError):
        pass
    m = os.umask(0o022)
    os.umask(m)
    return m


def file_mode() -> int:
    """Mode of a new file: 0666 less the umask."""
    return 0o666 & ~_umask()


def dir_mode() -> int:
    """Mode of a new folder: 0777 less the umask."""
    return 0o777 & ~_umask()


# ------------------------------------------------------------------ single files

def atomic_write_bytes(path: str | Path, data: bytes, *, parents: bool = True) -> Path:
    """Write `data` to `path` through a temporary file in the same folder, then rename.

    Parameters
    ----------
    path : path
        The file.  A symbolic link is written through: its target is replaced
        and the link kept.
    data : bytes
    parents : bool
        Create missing parent folders; if False a missing folder is a ConfigError.

    Returns
    -------
    Path
        `path` as given.

    Raises
    ------
    ConfigError
        If `path` is empty, a folder, or (``parents=False``) its folder is missing.
    """
    if str(path) == "":
        raise ConfigError("empty file name; give a file to write")
    p = Path(path)
    real = Path(os.path.realpath(p)) if p.is_symlink() else p
    if real.is_dir() or str(path).endswith(os.sep):
        raise ConfigError("is a folder; give a file name to write", str(p))
    parent = real.parent
    if not parent.is_dir():
        if parents and not parent.exists():
            parent.mkdir(parents=True, exist_ok=True)
        elif parent.exists():
            raise ConfigError(f"{parent} is not a folder", str(p))
        else:
            raise ConfigError(f"the folder {parent} does not exist; create it first", str(p))
    fd, tmp = tempfile.mkstemp(prefix=f".{real.name}.", suffix=".tmp", dir=parent)
    try:
        os.fchmod(fd, file_mode())  # mkstemp makes the file private (0600)
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
        os.replace(tmp, real)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
    return p


def atomic_write_text(path: str | Path, text: str, *, parents: bool = True) -> Path:
    """UTF-8 text version of :func:`atomic_write_bytes`."""
    return atomic_write_bytes(path, text.encode("utf-8"), parents=parents)


# ------------------------------------------------------------------ the swap

_RENAME_EXCHANGE = 2
_AT_FDCWD = -100


def _exchange(a: Path, b: Path) -> bool:
    """Atomically swap two existing paths (Linux renameat2); False where unsupported."""
    try:
        fn = ctypes.CDLL(None, use_errno=True).renameat2
    except (OSError, AttributeError):
        return False
    fn.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_uint]
    if fn(_AT_FDCWD, os.fsencode(a), _AT_FDCWD, os.fsencode(b), _RENAME_EXCHANGE) == 0:
        return True
    err = ctypes.get_errno()
    if err in (errno.EINVAL, errno.ENOSYS, errno.ENOTSUP, errno.EOPNOTSUPP):
        return False
    raise OSError(err, os.strerror(err), str(b))


# ------------------------------------------------------------------ the lock

def lock_target(out: str | Path) -> Path:
    """The folder a lock on `out` protects: the path with every symbolic link and ``..`` resolved.

    Two names of one folder (a link, ``a/../b``) take the same lock.

    Parameters
    ----------
    out : path
        The output folder as the user gave it (it need not exist).

    Returns
    -------
    Path
        Absolute, resolved path.

    Examples
    --------
    >>> import os, tempfile, pathlib
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> (d / "real").mkdir(); os.symlink(d / "real", d / "link")
    >>> lock_target(d / "link") == lock_target(d / "x" / ".." / "real")
    True
    """
    return Path(os.path.realpath(os.path.abspath(out)))


def _start_time(pid: int) -> str | None:
    """The start time of a process (clock ticks since boot, /proc/PID/stat field 22); None if it is
    not running or the system has no /proc (then only the pid is compared)."""
    try:
        with open(f"/proc/{pid}/stat", encoding="ascii", errors="replace") as fh:
            stat = fh.read()
    except FileNotFoundError:
        return None
    except OSError:  # pragma: no cover - no /proc
        return ""
    return stat.rsplit(")", 1)[-1].split()[19]


def _alive(pid: int, start: str) -> bool:
    """True while the process `pid` started at `start` runs (a recycled pid does not count)."""
    if pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # pragma: no cover - another user's process
        return True
    now = _start_time(pid)
    if now is None:
        return False
    return not start or not now or now == start


#: file descriptors of the locks this process holds; closed in every forked child (a child must
#: never keep a lock alive after its parent is gone: O_CLOEXEC does not apply to fork)
_HELD: set[int] = set()


def _close_held_in_child() -> None:
    for fd in list(_HELD):
        with contextlib.suppress(OSError):
            os.close(fd)
    _HELD.clear()


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_close_held_in_child)


class _Lock:
    """An exclusive, non-blocking lock file (flock); removed when released.

    The file holds the holder's pid and start time.  A lock whose holder is gone (killed with
    ``kill -9``: the kernel drops the flock with its last descriptor) is free again; a file whose
    recorded holder no longer runs while the flock is still taken (a descriptor kept by an orphan)
    is stale: it is removed and the lock taken afresh.
    """

    def __init__(self, path: Path, what: str) -> None:
        self.path = path
        self.what = what
        self.fd: int | None = None

    def acquire(self) -> None:
        for _ in range(20):
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT | getattr(os, "O_CLOEXEC", 0), file_mode())
            if fcntl is None:  # pragma: no cover
                os.close(fd)
                fd = self._acquire_excl()
            else:
                try:
                    fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                except OSError as exc:
                    pid, start = self._holder(fd)
                    os.close(fd)
                    if exc.errno not in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES):
                        raise
                    if pid is not None and not _alive(pid, start) and self._still(pid, start):
                        # stale: the recorded holder is gone; whoever keeps the descriptor is not it
                        with contextlib.suppress(FileNotFoundError):
                            os.unlink(self.path)
                        continue
                    holder = f" (process {pid})" if pid is not None else ""
                    raise ConfigError(
                        f"another aiactl{holder} is writing this folder (lock {self.path}); wait for it "
                        f"to finish or choose another {self.what}", str(self.path.parent)) from None
                # the holder before us may have removed the file after we opened it: lock the current one
                try:
                    same = os.stat(self.path).st_ino == os.fstat(fd).st_ino
                except FileNotFoundError:
                    same = False
                if not same:
                    os.close(fd)
                    continue
            os.ftruncate(fd, 0)
            pid = os.getpid()
            os.write(fd, f"{pid} {_start_time(pid) or ''}\n".encode())
            self.fd = fd
            _HELD.add(fd)
            return
        raise ConfigError(f"cannot take the lock {self.path}", str(self.path.parent))  # pragma: no cover

    def _acquire_excl(self) -> int:  # pragma: no cover - non-POSIX fallback
        try:
            return os.open(self.path, os.O_RDWR | os.O_CREAT | os.O_EXCL, file_mode())
        except FileExistsError:
            raise ConfigError(f"another aiactl is writing this folder (lock {self.path}; remove it if no "
                              "aiactl is running)", str(self.path.parent)) from None

    def _still(self, pid: int, start: str) -> bool:
        """The file still names the same (gone) holder a moment later: not a new holder that has
        taken the flock and not yet written its pid."""
        time.sleep(0.1)
        try:
            fd = os.open(self.path, os.O_RDONLY | getattr(os, "O_CLOEXEC", 0))
        except FileNotFoundError:
            return False
        try:
            return self._holder(fd) == (pid, start)
        finally:
            os.close(fd)

    @staticmethod
    def _holder(fd: int) -> tuple[int | None, str]:
        """(pid, start time) recorded in the lock file; (None, "") if unreadable."""
        try:
            parts = os.pread(fd, 64, 0).decode().split()
            return int(parts[0]), parts[1] if len(parts) > 1 else ""
        except (OSError, ValueError, IndexError):
            return None, ""

    def release(self) -> None:
        if self.fd is None:
            return
        with contextlib.suppress(OSError):
            os.unlink(self.path)  # while still holding it: see acquire
        _HELD.discard(self.fd)
        os.close(self.fd)
        self.fd = None


# ------------------------------------------------------------------ output folders

class OutputFolder:
    """An output folder written as a whole (see the module docstring).

    Parameters
    ----------
    out : path
        The folder to (re)place.
    what : str
        How the user named it, for messages (``"--out"``).

    Examples
    --------
    >>> import tempfile, pathlib
    >>> d = pathlib.Path(tempfile.mkdtemp()) / "run"
    >>> with OutputFolder(d) as f:
    ...     _ = (f.path / "a.txt").write_text("x")
    >>> sorted(p.name for p in d.iterdir())
    ['.aiactl-results', 'a.txt']
    """

    def __init__(self, out: str | Path, *, what: str = "--out") -> None:
        if str(out) == "":
            raise ConfigError(f"{what} is empty; give a folder to write")
        self.out = Path(out)
        self.what = what
        target = lock_target(self.out)
        if target.parent == target:
            raise ConfigError(f"{what} {str(out)!r} is the root folder; give a folder to write", str(out))
        cwd = Path.cwd().resolve()
        if target.resolve() == cwd or target.resolve() in cwd.parents:
            raise ConfigError(f"{what} {str(out)!r} is the current folder or contains it; "
                              "give a new folder to write", str(out))
        self.target = target
        self._lock = _Lock(target.parent / f".{target.name}.lock", what)
        self._stage: Path | None = None

    @property
    def path(self) -> Path:
        """The staging folder to write into (valid inside the ``with`` block)."""
        if self._stage is None:
            raise RuntimeError("OutputFolder used outside its with-block")
        return self._stage

    def __enter__(self) -> "OutputFolder":
        t = self.target
        try:
            t.parent.mkdir(parents=True, exist_ok=True)
        except FileExistsError:
            raise ConfigError(f"{t.parent} exists and is not a folder", str(self.out)) from None
        except NotADirectoryError:
            raise ConfigError("a part of the path is a file, not a folder", str(self.out)) from None
        self._lock.acquire()
        try:
            self._clean_leftovers()
            self._check_target()
            self._stage = Path(tempfile.mkdtemp(prefix=f".{t.name}.staging-", dir=t.parent))
        except BaseException:
            self._lock.release()
            raise
        return self

    def __exit__(self, et: type[BaseException] | None, ev: BaseException | None,
                 tb: TracebackType | None) -> None:
        try:
            if et is None:
                self._commit()
        finally:
            if self._stage is not None and self._stage.exists():
                shutil.rmtree(self._stage, ignore_errors=True)
            self._stage = None
            self._lock.release()

    def _leftovers(self, kind: str) -> list[Path]:
        return sorted(self.target.parent.glob(f".{self.target.name}.{kind}-*"))

    def _clean_leftovers(self) -> None:
        """Remove what killed runs left (we hold the lock: nobody else is writing this folder)."""
        olds = [p for p in self._leftovers("old") if p.is_dir()]
        if olds and not self.target.exists() and not self.target.is_symlink():
            # a run was killed between its two renames: the old folder is the last complete result
            os.replace(olds.pop(), self.target)
        for p in olds + self._leftovers("staging"):
            shutil.rmtree(p, ignore_errors=True)

    def _check_target(self) -> None:
        t = self.target
        if t.exists() or t.is_symlink():
            if not t.is_dir():
                raise ConfigError("exists and is not a folder", str(self.out))
            if any(t.iterdir()) and not (t / MARKER).exists():
                raise ConfigError(f"is not empty and was not written by aiactl (no {MARKER} marker); "
                                  "choose a new or empty folder", str(self.out))

    def _commit(self) -> None:
        stage = self.path
        fmode, dmode = file_mode(), dir_mode()
        (stage / MARKER).write_text("aiactl output folder: aiactl may replace it as a whole\n", encoding="utf-8")
        for root, dirs, files in os.walk(stage):
            os.chmod(root, dmode)
            for f in files:
                os.chmod(os.path.join(root, f), fmode)
        t = self.target
        if t.exists():
            if _exchange(stage, t):
                return  # stage now holds the old folder: removed in __exit__
            old = Path(tempfile.mkdtemp(prefix=f".{t.name}.old-", dir=t.parent))
            os.rmdir(old)
            os.replace(t, old)
            os.replace(stage, t)
            shutil.rmtree(old, ignore_errors=True)
        else:
            os.replace(stage, t)


@contextlib.contextmanager
def maybe_output_folder(out: str | Path | None, *, what: str = "--out") -> Iterator[OutputFolder | None]:
    """An :class:`OutputFolder` for `out`, or None when `out` is None."""
    if out is None:
        yield None
        return
    with OutputFolder(out, what=what) as f:
        yield f
