"""Input/output data records and CSV loading."""

from __future__ import annotations

import contextlib
import csv
import io
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterator

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .. import _files
from ..errors import ConfigError

FloatArray = NDArray[np.float64]

__all__ = ["DT_RTOL", "DataError", "IOData", "default_n_est", "load_csv"]

#: Relative tolerance, with respect to the median step, allowed on each time step.
DT_RTOL = 1e-6


class DataError(ValueError):
    """Raised when input/output data are malformed (bad file, row, column or grid).

    A subclass of :class:`ValueError`.  The message says what is wrong and where: the
    file and 1-based line number for a CSV, the index for an array.

    Examples
    --------
    >>> from aiactl.ident import DataError, IOData
    >>> try:
    ...     IOData([0.0, 0.1, 0.2, 0.4], [0.0, 1.0, 1.0, 1.0], [0.0, 0.5, 0.8, 0.9])
    ... except DataError as exc:
    ...     print(str(exc)[:52])
    non-uniform time step at index 3: t[2] = 0.2 -> t[3]
    """


@contextlib.contextmanager
def _csv_errors(name: str, fh: io.StringIO) -> Iterator[None]:
    """A malformed CSV record (e.g. a field over the csv module's limit) as a DataError naming the line."""
    try:
        yield
    except csv.Error as exc:
        text, pos = fh.getvalue(), fh.tell()  # just after the bad record
        line = text.count("\n", 0, pos) + (0 if pos and text[pos - 1] == "\n" else 1)
        raise DataError(f"{name}:{line}: malformed CSV: {exc}") from None


def default_n_est(n: int) -> int:
    """Number of estimation samples used by default: the first 60 % (1200 of 2000).

    Parameters
    ----------
    n : int
        Number of samples of the record.

    Returns
    -------
    int
        ``floor(3 n / 5)``; the remaining ``n - default_n_est(n)`` samples validate.

    Examples
    --------
    >>> from aiactl.ident import default_n_est
    >>> default_n_est(2000), default_n_est(10)
    (1200, 6)
    """
    return (3 * n) // 5


def _as_vector(name: str, x: ArrayLike) -> FloatArray:
    arr = np.array(x, dtype=float, copy=True)
    if arr.ndim != 1:
        raise DataError(f"{name} must be a 1-D array, got shape {arr.shape}")
    bad = np.flatnonzero(~np.isfinite(arr))
    if bad.size:
        raise DataError(
            f"{name} has a non-finite value (NaN or inf) at index {bad[0]}; "
            "remove or interpolate the sample"
        )
    arr.flags.writeable = False
    return arr


def _first_bad_step(t: FloatArray) -> tuple[int, float] | None:
    """Index ``i`` of the first step t[i]->t[i+1] that is off the median step."""
    d = np.diff(t)
    dt = float(np.median(d))
    if not dt > 0:
        return 0, dt
    bad = np.flatnonzero(np.abs(d - dt) > DT_RTOL * dt)
    if bad.size:
        return int(bad[0]), dt
    return None


@dataclass(frozen=True, eq=False)
class IOData:
    """A uniformly sampled single-input single-output record.

    Parameters
    ----------
    t, u, y : array_like
        Time stamps (s), input and output samples, 1-D of equal length >= 2.
        ``t`` must be uniformly spaced: every step equal to the median step
        within a relative tolerance of :data:`DT_RTOL` (1e-6).
    time_name, input_name, output_name : str
        Signal names (the CSV column names when loaded from a file).
    source : str
        Where the data came from (file path or a description).

    Attributes
    ----------
    dt : float
        Sample time (s), ``(t[-1] - t[0]) / (N - 1)``; computed, not a parameter.

    Raises
    ------
    DataError
        If an array is not 1-D or holds NaN or inf (the message gives the index),
        the lengths differ, there are fewer than 2 samples, or the time step is not
        uniform (the message names the first bad step).

    Notes
    -----
    The arrays are copied and made read-only.  The input is interpreted as
    held constant between samples (zero-order hold) by every estimator.
    ``len(data)`` is the number of samples.

    Examples
    --------
    >>> import numpy as np
    >>> from aiactl.ident import IOData
    >>> t = np.arange(10) * 0.01
    >>> data = IOData(t, np.ones(10), 1.0 - np.exp(-t), source="example")
    >>> len(data), round(data.dt, 6), data.output_name
    (10, 0.01, 'y')
    >>> est, val = data.split()
    >>> len(est), len(val)
    (6, 4)
    """

    t: FloatArray
    u: FloatArray
    y: FloatArray
    time_name: str = "t"
    input_name: str = "u"
    output_name: str = "y"
    source: str = ""
    dt: float = field(init=False)

    def __post_init__(self) -> None:
        t = _as_vector("t", self.t)
        u = _as_vector("u", self.u)
        y = _as_vector("y", self.y)
        if not (t.size == u.size == y.size):
            raise DataError(
                f"t, u and y must have the same length, got {t.size}, {u.size} and {y.size}"
            )
        if t.size < 2:
            raise DataError(f"need at least 2 samples, got {t.size}")
        bad = _first_bad_step(t)
        if bad is not None:
            i, dt = bad
            t0, t1 = float(t[i]), float(t[i + 1])
            raise DataError(
                f"non-uniform time step at index {i + 1}: t[{i}] = {t0!r} -> "
                f"t[{i + 1}] = {t1!r} (step {t1 - t0!r}) but the median "
                f"step is {dt!r}; every step must match the median within a relative "
                f"tolerance of {DT_RTOL:g} and be positive; resample onto a uniform grid"
            )
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "u", u)
        object.__setattr__(self, "y", y)
        object.__setattr__(self, "dt", float((t[-1] - t[0]) / (t.size - 1)))

    def __len__(self) -> int:
        return int(self.t.size)

    def segment(self, start: int, stop: int | None = None) -> IOData:
        """Samples ``start:stop`` as a new record (time stamps are kept).

        Parameters
        ----------
        start : int
            First sample index (0-based, included).
        stop : int, optional
            Index after the last sample (excluded); default: the end of the record.

        Returns
        -------
        IOData
            The samples ``[start, stop)`` with the same names and source.

        Raises
        ------
        DataError
            If ``0 <= start < stop <= len(self)`` does not hold or the segment has
            fewer than 2 samples (negative indices are not accepted).

        Examples
        --------
        >>> import numpy as np
        >>> from aiactl.ident import IOData
        >>> data = IOData(np.arange(5) * 0.5, np.ones(5), np.arange(5.0))
        >>> seg = data.segment(2)
        >>> seg.t.tolist(), seg.y.tolist()
        ([1.0, 1.5, 2.0], [2.0, 3.0, 4.0])
        """
        n = len(self)
        stop = n if stop is None else stop
        if not (0 <= start < stop <= n) or stop - start < 2:
            raise DataError(
                f"segment [{start}, {stop}) is not a valid range of at least 2 samples "
                f"within the {n} samples of this record"
            )
        return IOData(
            self.t[start:stop],
            self.u[start:stop],
            self.y[start:stop],
            self.time_name,
            self.input_name,
            self.output_name,
            self.source,
        )

    def split(self, n_est: int | None = None) -> tuple[IOData, IOData]:
        """Split into estimation and validation records, like the paper.

        Parameters
        ----------
        n_est : int, optional
            Number of leading samples for estimation.  Default: the first
            60 % (:func:`default_n_est`), i.e. 1200/800 for 2000 samples.

        Returns
        -------
        est, val : IOData
            ``est`` is samples ``[0, n_est)``, ``val`` is ``[n_est, N)``.
            ``val`` continues ``est`` in time, so its first state is not at rest.

        Raises
        ------
        DataError
            If ``n_est`` leaves fewer than 2 samples on either side.

        Examples
        --------
        >>> import numpy as np
        >>> from aiactl.ident import IOData
        >>> data = IOData(np.arange(2000) * 0.01, np.ones(2000), np.zeros(2000))
        >>> est, val = data.split()
        >>> len(est), len(val), float(val.t[0])
        (1200, 800, 12.0)
        """
        n = len(self)
        n_est = default_n_est(n) if n_est is None else int(n_est)
        if not (2 <= n_est <= n - 2):
            raise DataError(
                f"n_est = {n_est} leaves no usable split of {n} samples; "
                f"choose 2 <= n_est <= {n - 2}"
            )
        return self.segment(0, n_est), self.segment(n_est, n)


def _parse_cell(path: str, line: int, col: str, text: str) -> float:
    s = text.strip()
    if not s:
        raise DataError(f"{path}:{line}: empty cell in column {col!r}; every row needs a number")
    try:
        value = float(s)
    except ValueError:
        raise DataError(
            f"{path}:{line}: column {col!r} holds {text!r}, which is not a number"
        ) from None
    if not math.isfinite(value):
        raise DataError(
            f"{path}:{line}: column {col!r} holds the non-finite value {text!r}; "
            "NaN/inf samples are not allowed, remove or interpolate them"
        )
    return value


def load_csv(
    path: str | Path,
    time_col: str = "t",
    input_col: str = "u",
    output_col: str = "y",
) -> IOData:
    """Load a uniformly sampled SISO record from a CSV file.

    Parameters
    ----------
    path : str or Path
        CSV file with a header row.  Blank lines and lines starting with
        ``#`` are skipped.  Extra columns are ignored.
    time_col, input_col, output_col : str
        Header names of the time (s), input and output columns.

    Returns
    -------
    IOData

    Raises
    ------
    DataError
        If the file has no header or data, a requested column is missing
        (the message lists the columns found), a cell is empty, not a number,
        NaN or inf (the message names the file, the 1-based line number and
        the offending text), or the time step is not uniform within a
        relative tolerance of 1e-6 of the median step (the message names the
        line).

    Examples
    --------
    The doctests run in a temporary folder, so the file is written there:

    >>> from pathlib import Path
    >>> from aiactl.ident import load_csv
    >>> _ = Path("step.csv").write_text("# a step test\\ntime,valve,pos\\n"
    ...                                 "0.00,0,0.0\\n0.01,1,0.2\\n0.02,1,0.5\\n0.03,1,0.7\\n")
    >>> data = load_csv("step.csv", time_col="time", input_col="valve", output_col="pos")
    >>> len(data), round(data.dt, 6), data.output_name, data.y.tolist()
    (4, 0.01, 'pos', [0.0, 0.2, 0.5, 0.7])
    """
    p = Path(path)
    name = str(p)
    try:  # a regular file of at most CSV_LIMIT bytes (not /dev/zero, a FIFO or a folder)
        text = _files.read_text(p, "data CSV", _files.CSV_LIMIT)
    except ConfigError as exc:
        raise DataError(str(exc)) from None
    fh = io.StringIO(text, newline="")
    wanted = (time_col, input_col, output_col)
    rows: list[tuple[float, float, float]] = []
    lines: list[int] = []
    with fh, _csv_errors(name, fh):
        reader = csv.reader(fh)
        header: list[str] | None = None
        idx: list[int] = []
        for row in reader:
            line = reader.line_num
            if not row or all(not c.strip() for c in row) or row[0].lstrip().startswith("#"):
                continue
            if header is None:
                header = [c.strip() for c in row]
                missing = [c for c in wanted if c not in header]
                if missing:
                    raise DataError(
                        f"{name}:{line}: column(s) {', '.join(map(repr, missing))} not found "
                        f"in the header; columns found: {', '.join(map(repr, header))}; "
                        "pass time_col/input_col/output_col to pick other columns"
                    )
                idx = [header.index(c) for c in wanted]
                continue
            if len(row) <= max(idx):
                raise DataError(
                    f"{name}:{line}: row has {len(row)} cells but the header has "
                    f"{len(header)}; text: {','.join(row)!r}"
                )
            rows.append(tuple(_parse_cell(name, line, c, row[i]) for c, i in zip(wanted, idx, strict=True)))  # type: ignore[arg-type]
            lines.append(line)
    if header is None:
        raise DataError(f"{name}: file is empty; expected a header row such as 't,u,y'")
    if len(rows) < 2:
        raise DataError(f"{name}: need at least 2 data rows, found {len(rows)}")
    arr = np.asarray(rows, dtype=float)
    bad = _first_bad_step(arr[:, 0])
    if bad is not None:
        i, dt = bad
        t0, t1 = float(arr[i, 0]), float(arr[i + 1, 0])
        raise DataError(
            f"{name}:{lines[i + 1]}: non-uniform time step: {time_col} goes from "
            f"{t0!r} (line {lines[i]}) to {t1!r}, a step of "
            f"{t1 - t0!r}, but the median step is {dt!r}; steps must "
            f"be positive and agree within a relative tolerance of {DT_RTOL:g}; "
            "resample the data onto a uniform grid"
        )
    return IOData(arr[:, 0], arr[:, 1], arr[:, 2], time_col, input_col, output_col, name)
