"""Reading the files a user gives: regular files only, with a size limit, errors naming the file.

Every file aiactl reads on a user's behalf (TOML configurations, experiment and
plant files, CSV references and data) goes through :func:`read_bytes` or
:func:`read_text`: a device (``/dev/zero``), a FIFO or a folder is refused at
once, and so is a file larger than its limit (:data:`TOML_LIMIT`,
:data:`CSV_LIMIT`), before anything is read into memory.  :func:`confine`
keeps a path written inside a file (``[reference] path = ...``) inside that
file's folder.
"""

from __future__ import annotations

import csv
import os
import stat
from pathlib import Path
from typing import Iterator

from .errors import ConfigError

__all__ = ["TOML_LIMIT", "CSV_LIMIT", "read_bytes", "read_text", "confine", "csv_rows", "line_of"]

#: Largest TOML file read (configurations, experiments, plants, models), bytes.
TOML_LIMIT = 16 * 2**20
#: Largest CSV file read (references, identification data), bytes.
CSV_LIMIT = 256 * 2**20


def _mib(n: int) -> str:
    return f"{n / 2**20:.0f} MiB" if n >= 2**20 else f"{n} bytes"


def read_bytes(path: str | Path, what: str = "file", limit: int = TOML_LIMIT) -> bytes:
    """The bytes of a regular file of at most `limit` bytes.

    Parameters
    ----------
    path : path
        The file; symbolic links are followed.
    what : str
        What the file is, for messages ("plant file", "reference CSV").
    limit : int
        Largest size accepted, bytes.

    Raises
    ------
    ConfigError
        If the file is missing, unreadable, not a regular file (a folder,
        device, FIFO or socket) or larger than `limit`; the message names it.
    """
    p = Path(path)
    try:
        # O_NONBLOCK: opening a FIFO must not wait for a writer
        fd = os.open(p, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0))
    except FileNotFoundError:
        raise ConfigError(f"{what} not found (cannot open it)", str(p)) from None
    except IsADirectoryError:
        raise ConfigError(f"is a folder, not a {what}", str(p)) from None
    except OSError as exc:
        raise ConfigError(f"cannot open the {what}: {exc.strerror or exc}", str(p)) from None
    try:
        st = os.fstat(fd)
        if stat.S_ISDIR(st.st_mode):
            raise ConfigError(f"is a folder, not a {what}", str(p))
        if not stat.S_ISREG(st.st_mode):
            kind = ("a character device" if stat.S_ISCHR(st.st_mode) else "a block device" if stat.S_ISBLK(st.st_mode)
                    else "a FIFO" if stat.S_ISFIFO(st.st_mode) else "a socket" if stat.S_ISSOCK(st.st_mode)
                    else "not a regular file")
            raise ConfigError(f"is {kind}; a {what} must be a regular file", str(p))
        if st.st_size > limit:
            raise ConfigError(f"the {what} is {_mib(st.st_size)}, more than the {_mib(limit)} aiactl reads", str(p))
        chunks: list[bytes] = []
        total = 0
        while True:  # a file growing while it is read is cut at limit + 1 bytes
            b = os.read(fd, min(1 << 20, limit + 1 - total))
            if not b:
                break
            chunks.append(b)
            total += len(b)
            if total > limit:
                raise ConfigError(f"the {what} grew beyond the {_mib(limit)} aiactl reads", str(p))
        return b"".join(chunks)
    except OSError as exc:
        raise ConfigError(f"cannot read the {what}: {exc.strerror or exc}", str(p)) from None
    finally:
        os.close(fd)


def line_of(data: bytes, offset: int) -> int:
    """1-based line number of a byte offset (for error messages)."""
    return data.count(b"\n", 0, offset) + 1


def read_text(path: str | Path, what: str = "file", limit: int = TOML_LIMIT) -> str:
    """A UTF-8 text file (a leading byte-order mark is dropped), read as :func:`read_bytes` does.

    Raises
    ------
    ConfigError
        As :func:`read_bytes`, and for bytes that are not UTF-8 (naming the line).
    """
    data = read_bytes(path, what, limit)
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise ConfigError(f"not UTF-8 text (byte {exc.start}); save the {what} as UTF-8",
                          f"{Path(path)}:{line_of(data, exc.start)}") from None


def confine(path: str | Path, base: str | Path, source: str, what: str = "file") -> Path:
    """`path` (relative to `base`) if it stays inside the folder `base`, else a ConfigError.

    A file may name other files next to it (or below), never outside: a
    configuration from elsewhere cannot make aiactl read ``/etc/...`` or
    ``../../secret`` and show it in a message.  Symbolic links are resolved
    before the check.
    """
    b = Path(base).resolve()
    p = Path(path)
    full = (p if p.is_absolute() else b / p).resolve()
    if full != b and b not in full.parents:
        raise ConfigError(f"the {what} {str(path)!r} is outside the folder of this file ({b}); "
                          "put it in that folder (or below) and give a relative path", source)
    return full


def csv_rows(text: str, source: str) -> Iterator[tuple[int, list[str]]]:
    """(line number, cells) of each CSV record; a malformed record is a ConfigError naming the line."""
    import io
    with io.StringIO(text, newline="") as fh:
        rd = csv.reader(fh)
        while True:
            try:
                row = next(rd)
            except StopIteration:
                return
            except csv.Error as exc:
                raise ConfigError(f"malformed CSV: {exc}", f"{source}:{rd.line_num}") from None
            yield rd.line_num, row
