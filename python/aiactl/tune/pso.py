"""Global-best particle-swarm optimisation with batch evaluation.

:func:`pso_minimize` minimises ``f_batch`` over a box.  The whole swarm is
evaluated in one call per iteration, so a vectorised or parallel plant
simulation can score all particles at once.  Particles move in the unit
cube ``[0, 1]^d``; :class:`aiactl.tune.space.SearchSpace` maps that cube to
the physical box, linearly or logarithmically per dimension.

The algorithm, constants and rules are described in ``docs/tuning.md``.
"""

from __future__ import annotations

import csv
import dataclasses
import math
import os
import tempfile
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .._atomic import file_mode
from .space import ParamSpec, Scale, SearchSpace

__all__ = ["PSOOptions", "PSOHistory", "PSOResult", "pso_minimize"]

Variant = Literal["constriction", "inertia"]
Boundary = Literal["clip", "reflect"]
StopReason = Literal["max_iterations", "stagnation", "callback"]

#: Default acceleration constants per variant.
_DEFAULT_C = {"constriction": 2.05, "inertia": 2.0}
#: Replacement for non-finite costs while no finite cost has been seen.
_NO_FINITE_FILL = 1e300


@dataclasses.dataclass(frozen=True)
class PSOOptions:
    """Settings of :func:`pso_minimize`.

    Parameters
    ----------
    n_particles : int
        Swarm size (>= 2).  Default 30.
    n_iterations : int
        Maximum number of velocity/position updates (>= 0).  The objective
        is called ``n_iterations + 1`` times (initial swarm included)
        unless the run stops early.  Default 100.
    variant : {"constriction", "inertia"}
        ``"constriction"`` (default): Clerc-Kennedy constriction,
        ``v <- chi (v + c1 r1 (p - x) + c2 r2 (g - x))`` with
        ``chi = 2 / |2 - phi - sqrt(phi^2 - 4 phi)|``, ``phi = c1 + c2 > 4``
        (``chi = 0.7298`` for ``c1 = c2 = 2.05``).
        ``"inertia"``: ``v <- w v + c1 r1 (p - x) + c2 r2 (g - x)`` with
        ``w`` decreasing linearly from ``w_start`` to ``w_end``.
    c1, c2 : float or None
        Cognitive and social coefficients.  ``None`` takes the variant's
        default: 2.05 for ``"constriction"``, 2.0 for ``"inertia"``.
    w_start, w_end : float
        Inertia weight at the first and last iteration (``"inertia"`` only).
        Defaults 0.9 and 0.4.
    velocity_clamp : float or None
        Maximum speed per dimension as a fraction of the search range
        (the range is 1 in the unit cube, or one log-range for a log
        parameter).  Default 0.2.  ``None`` disables clamping.
    boundary : {"clip", "reflect"}
        What happens when a particle leaves the box.  ``"clip"`` (default,
        "absorbing wall"): the coordinate is set to the bound and that
        velocity component to zero.  ``"reflect"``: the coordinate is
        mirrored back into the box and that velocity component reversed.
    patience : int or None
        Stagnation stop: stop after ``patience`` consecutive iterations in
        which the best cost did not improve by more than ``tol`` relative
        to the best cost at the last significant improvement.  ``None``
        (default) disables early stopping.
    tol : float
        Relative improvement threshold for ``patience``.  Default 1e-6.
    worst_cost : float or None
        Cost given to particles whose cost is not finite.  ``None``
        (default) uses ``M + 10 max(|M|, 1)``, where ``M`` is the largest
        finite cost seen so far in the run (``1e300`` if none yet).
    seed : int or None
        Seed of ``numpy.random.default_rng`` if :func:`pso_minimize` gets no
        ``rng``.  ``None`` draws fresh entropy (not reproducible).

    Examples
    --------
    >>> opts = PSOOptions(n_particles=20, n_iterations=50, seed=1)
    >>> round(opts.chi, 4)          # Clerc-Kennedy constriction factor for c1 = c2 = 2.05
    0.7298
    """

    n_particles: int = 30
    n_iterations: int = 100
    variant: Variant = "constriction"
    c1: float | None = None
    c2: float | None = None
    w_start: float = 0.9
    w_end: float = 0.4
    velocity_clamp: float | None = 0.2
    boundary: Boundary = "clip"
    patience: int | None = None
    tol: float = 1e-6
    worst_cost: float | None = None
    seed: int | None = None

    def __post_init__(self) -> None:
        if not _is_int(self.n_particles) or self.n_particles < 2:
            raise ValueError(f"n_particles must be an integer >= 2, got {self.n_particles!r}")
        if not _is_int(self.n_iterations) or self.n_iterations < 0:
            raise ValueError(f"n_iterations must be an integer >= 0, got {self.n_iterations!r}")
        if self.variant not in _DEFAULT_C:
            raise ValueError(
                f"variant must be 'constriction' or 'inertia', got {self.variant!r}"
            )
        for name in ("c1", "c2"):
            v = getattr(self, name)
            if v is not None and not (math.isfinite(v) and v >= 0):
                raise ValueError(f"{name} must be a finite number >= 0 or None, got {v!r}")
        if self.variant == "constriction":
            phi = self.coefficients[0] + self.coefficients[1]
            if not phi > 4.0:
                raise ValueError(
                    f"constriction needs c1 + c2 > 4, got {phi:g}; use c1 = c2 = 2.05 "
                    "(Clerc) or variant='inertia'"
                )
        else:
            for name in ("w_start", "w_end"):
                v = getattr(self, name)
                if not (math.isfinite(v) and 0 <= v < 1.5):
                    raise ValueError(f"{name} must be in [0, 1.5), got {v!r}")
        if self.velocity_clamp is not None and not (0 < self.velocity_clamp <= 1):
            raise ValueError(
                f"velocity_clamp is a fraction of the range in (0, 1] or None, got "
                f"{self.velocity_clamp!r}"
            )
        if self.boundary not in ("clip", "reflect"):
            raise ValueError(f"boundary must be 'clip' or 'reflect', got {self.boundary!r}")
        if self.patience is not None and (not _is_int(self.patience) or self.patience < 1):
            raise ValueError(
                f"patience must be an integer >= 1, or None to disable early stopping; "
                f"got {self.patience!r}"
            )
        if not (math.isfinite(self.tol) and self.tol >= 0):
            raise ValueError(f"tol must be a finite number >= 0, got {self.tol!r}")
        if self.worst_cost is not None and not math.isfinite(self.worst_cost):
            raise ValueError(
                f"worst_cost must be finite (it replaces NaN/inf costs), got {self.worst_cost!r}"
            )
        if self.seed is not None and not _is_int(self.seed):
            raise ValueError(f"seed must be an integer or None, got {self.seed!r}")

    @property
    def coefficients(self) -> tuple[float, float]:
        """The effective ``(c1, c2)``."""
        d = _DEFAULT_C[self.variant]
        return (d if self.c1 is None else float(self.c1), d if self.c2 is None else float(self.c2))

    @property
    def chi(self) -> float:
        """Clerc constriction factor for ``phi = c1 + c2`` (1.0 for ``"inertia"``)."""
        if self.variant != "constriction":
            return 1.0
        phi = sum(self.coefficients)
        return 2.0 / abs(2.0 - phi - math.sqrt(phi * phi - 4.0 * phi))

    def inertia(self, iteration: int) -> float:
        """Inertia weight at an iteration, for the ``"inertia"`` variant.

        Parameters
        ----------
        iteration : int
            1-based iteration; the weight goes linearly from ``w_start`` to ``w_end``.

        Returns
        -------
        float
        """
        if self.n_iterations <= 1:
            return self.w_start
        frac = (iteration - 1) / (self.n_iterations - 1)
        return self.w_start + (self.w_end - self.w_start) * frac


def _is_int(v: object) -> bool:
    return isinstance(v, (int, np.integer)) and not isinstance(v, bool)


def _readonly(a: NDArray[Any]) -> NDArray[Any]:
    a.setflags(write=False)
    return a


@dataclasses.dataclass(frozen=True, eq=False)
class PSOHistory:
    """Per-iteration record of a run.  Row 0 is the initial swarm.

    The arrays are read-only.  Instances compare by identity (``eq=False``);
    compare the arrays with ``numpy.array_equal``.

    Attributes
    ----------
    best_cost : ndarray, shape (n_iterations + 1,)
        Best cost found up to and including each iteration.
    best_x : ndarray, shape (n_iterations + 1, n_dims)
        Physical position of that best cost.
    costs : ndarray, shape (n_iterations + 1, n_particles)
        Cost of every particle at each iteration, after non-finite values
        were replaced (so all finite).
    n_invalid : ndarray of int, shape (n_iterations + 1,)
        How many costs of each iteration were non-finite and replaced.

    Examples
    --------
    >>> import numpy as np
    >>> res = pso_minimize(lambda X: np.sum(X**2, axis=1), [-1, -1], [1, 1],
    ...                    PSOOptions(n_particles=8, n_iterations=5, seed=1))
    >>> res.history.costs.shape          # (iterations + 1, particles)
    (6, 8)
    >>> bool(np.all(np.diff(res.history.best_cost) <= 0))
    True
    """

    best_cost: NDArray[np.float64]
    best_x: NDArray[np.float64]
    costs: NDArray[np.float64]
    n_invalid: NDArray[np.int64]


@dataclasses.dataclass(frozen=True, eq=False)
class PSOResult:
    """Outcome of :func:`pso_minimize`.

    Attributes
    ----------
    best_x : ndarray, shape (n_dims,)
        Best physical position found.
    best_cost : float
        Its cost.
    n_evaluations : int
        Number of particle evaluations, ``n_particles * (n_iterations + 1)``.
    n_iterations : int
        Number of iterations (swarm updates) actually run.
    stopped_early : bool
        True if the run ended before ``options.n_iterations``.
    stop_reason : {"max_iterations", "stagnation", "callback"}
    history : PSOHistory
    names : tuple of str
        Parameter names used as CSV column headers.
    options : PSOOptions
        The options used.

    Examples
    --------
    >>> import numpy as np
    >>> res = pso_minimize(lambda X: np.sum((X - 0.3)**2, axis=1), [-1, -1], [1, 1],
    ...                    PSOOptions(n_particles=10, n_iterations=30, seed=1), names=["a", "b"])
    >>> res.names, res.n_evaluations
    (('a', 'b'), 310)
    >>> bool(np.allclose(res.best_x, 0.3, atol=0.05))
    True
    """

    best_x: NDArray[np.float64]
    best_cost: float
    n_evaluations: int
    n_iterations: int
    stopped_early: bool
    stop_reason: StopReason
    history: PSOHistory
    names: tuple[str, ...]
    options: PSOOptions

    def history_csv(
        self,
        path: str | os.PathLike[str],
        extra: Mapping[str, Sequence[object]] | None = None,
    ) -> Path:
        """Write the history as CSV, atomically (temporary file, then rename).

        Columns: ``iteration, best_cost, n_invalid``, then the ``extra``
        columns if any, the best position (one column per parameter name)
        and ``cost_0 .. cost_{n-1}`` (every particle's cost).  One row per
        iteration, row 0 = initial swarm.  Floats are written with ``repr``
        so they read back exactly.

        Parameters
        ----------
        path : str or os.PathLike
            Destination; its directory must exist.
        extra : mapping of str to sequence, optional
            Additional per-iteration columns (one value per row), e.g. the
            number of diverged simulations counted by
            :func:`aiactl.tune.tune`.

        Returns
        -------
        pathlib.Path
            The path written.
        """
        path = Path(path)
        h = self.history
        n_rows = h.best_cost.shape[0]
        extra_cols = dict(extra or {})
        for name, col in extra_cols.items():
            if len(col) != n_rows:
                raise ValueError(
                    f"extra column {name!r} has {len(col)} values, the history has {n_rows} rows"
                )
        header = ["iteration", "best_cost", "n_invalid", *extra_cols, *self.names]
        header += [f"cost_{i}" for i in range(h.costs.shape[1])]
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent or ".")
        try:
            os.fchmod(fd, file_mode())  # mkstemp makes it 0600; the other files are 0666 less the umask
            with os.fdopen(fd, "w", newline="", encoding="utf-8") as fh:
                w = csv.writer(fh)
                w.writerow(header)
                for k in range(h.best_cost.shape[0]):
                    w.writerow(
                        [k, repr(float(h.best_cost[k])), int(h.n_invalid[k])]
                        + [_cell(col[k]) for col in extra_cols.values()]
                        + [repr(float(v)) for v in h.best_x[k]]
                        + [repr(float(v)) for v in h.costs[k]]
                    )
            os.replace(tmp, path)
        except BaseException:
            try:
                os.unlink(tmp)
            except FileNotFoundError:
                pass
            raise
        return path


def _cell(v: object) -> str:
    if isinstance(v, (bool, np.bool_)):
        return str(int(v))
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        return repr(float(v))
    return str(v)


def _make_space(
    lower: ArrayLike,
    upper: ArrayLike,
    scale: Scale | Sequence[Scale] | None,
    names: Sequence[str] | None,
) -> SearchSpace:
    lo = np.atleast_1d(np.asarray(lower, dtype=float))
    hi = np.atleast_1d(np.asarray(upper, dtype=float))
    if lo.ndim != 1 or lo.shape != hi.shape or lo.size == 0:
        raise ValueError(
            f"lower and upper must be 1-D with the same non-zero length, got shapes "
            f"{lo.shape} and {hi.shape}"
        )
    d = lo.size
    if scale is None or isinstance(scale, str):
        scales = [scale or "lin"] * d
    else:
        scales = list(scale)
        if len(scales) != d:
            raise ValueError(f"scale has {len(scales)} entries but there are {d} dimensions")
    if names is None:
        names = [f"x{j}" for j in range(d)]
    elif len(names) != d:
        raise ValueError(f"names has {len(names)} entries but there are {d} dimensions")
    try:
        return SearchSpace(
            tuple(ParamSpec(n, lo[j], hi[j], scales[j]) for j, n in enumerate(names))
        )
    except ValueError as exc:
        raise ValueError(f"invalid search box: {exc}") from None


def _evaluate(
    f_batch: Callable[[NDArray[np.float64]], ArrayLike],
    X: NDArray[np.float64],
) -> NDArray[np.float64]:
    raw = f_batch(X)
    try:
        c = np.array(raw, dtype=float)  # copy: never keep a reference to user memory
    except (TypeError, ValueError) as exc:
        raise TypeError(
            f"f_batch must return an array of {X.shape[0]} costs (one float per "
            f"particle), got {type(raw).__name__}: {exc}"
        ) from None
    if c.shape != (X.shape[0],):
        raise ValueError(
            f"f_batch must return shape ({X.shape[0]},) (one cost per particle, for "
            f"an input of shape {X.shape}), got shape {c.shape}"
        )
    return c


def _generator(rng: np.random.Generator | int | None, opts: PSOOptions) -> np.random.Generator:
    """The random source of :func:`pso_minimize`: *rng* as is, or seeded by it or ``opts.seed``."""
    if isinstance(rng, np.random.Generator):
        return rng
    if rng is None or _is_int(rng):
        return np.random.default_rng(opts.seed if rng is None else int(rng))
    raise TypeError(
        f"rng must be a numpy.random.Generator, an int seed or None, got {type(rng).__name__}"
    )


class _Sanitizer:
    """Replaces NaN or infinite costs by a finite worst cost; counts them.

    The worst cost is ``worst_cost`` if given, else the largest finite cost seen so far plus
    ten times its magnitude (at least 1), else ``_NO_FINITE_FILL``.
    """

    def __init__(self, n: int, worst_cost: float | None) -> None:
        self.n, self.worst_cost = n, worst_cost
        self.max_finite = -math.inf  # largest finite cost seen so far

    def __call__(self, c: NDArray[np.float64]) -> tuple[NDArray[np.float64], int]:
        ok = np.isfinite(c)
        if ok.any():
            self.max_finite = max(self.max_finite, float(c[ok].max()))
        n_bad = int(self.n - ok.sum())
        if n_bad:
            if self.worst_cost is not None:
                fill = float(self.worst_cost)
            elif math.isfinite(self.max_finite):
                fill = self.max_finite + 10.0 * max(abs(self.max_finite), 1.0)
            else:
                fill = _NO_FINITE_FILL
            c = np.where(ok, c, fill)
        return c, n_bad


def _move(U: NDArray[np.float64], V: NDArray[np.float64], P: NDArray[np.float64], g: int, k: int,
          gen: np.random.Generator, opts: PSOOptions) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """One PSO move in the unit box: new positions and velocities (draws ``r1``, then ``r2``)."""
    n, d = U.shape
    c1, c2 = opts.coefficients
    vmax = opts.velocity_clamp
    r1 = gen.random((n, d))
    r2 = gen.random((n, d))
    social = c2 * r2 * (P[g] - U)
    cognitive = c1 * r1 * (P - U)
    if opts.variant == "constriction":
        V = opts.chi * (V + cognitive + social)
    else:
        V = opts.inertia(k) * V + cognitive + social
    if vmax is not None:
        np.clip(V, -vmax, vmax, out=V)
    U = U + V
    out = (U < 0.0) | (U > 1.0)
    if out.any():
        if opts.boundary == "clip":
            np.clip(U, 0.0, 1.0, out=U)
            V[out] = 0.0
        else:
            # Fold onto [0, 1] (a triangle wave handles any distance).
            T = np.mod(U, 2.0)
            U = np.where(T > 1.0, 2.0 - T, T)
            V[out] = -V[out]
    return U, V


def pso_minimize(
    f_batch: Callable[[NDArray[np.float64]], ArrayLike],
    lower: ArrayLike,
    upper: ArrayLike,
    options: PSOOptions | None = None,
    *,
    scale: Scale | Sequence[Scale] | None = None,
    names: Sequence[str] | None = None,
    callback: Callable[[int, float], bool | None] | None = None,
    rng: np.random.Generator | int | None = None,
) -> PSOResult:
    """Minimise ``f_batch`` over the box ``[lower, upper]`` by PSO.

    Parameters
    ----------
    f_batch : callable
        ``f_batch(X) -> costs`` with ``X`` of shape ``(n_particles, n_dims)``
        (physical values, a fresh array on every call) and ``costs`` of shape
        ``(n_particles,)``.  Called once for the initial swarm and once per
        iteration.  NaN or infinite costs are allowed: they are replaced by
        a finite worst cost (see ``PSOOptions.worst_cost``) and counted in
        ``history.n_invalid``.
    lower, upper : array_like, shape (n_dims,)
        Bounds, ``lower < upper``.
    options : PSOOptions, optional
        Defaults to ``PSOOptions()``.
    scale : {"lin", "log"} or sequence of them, optional
        Per-dimension scale of the search (``"log"`` needs ``lower > 0``).
        For a :class:`~aiactl.tune.space.SearchSpace` ``s`` pass
        ``s.lower, s.upper, scale=s.scales, names=s.names``.
    names : sequence of str, optional
        Parameter names (CSV headers); default ``x0, x1, ...``.
    callback : callable, optional
        ``callback(iteration, best_cost)`` after the initial swarm
        (``iteration = 0``) and after every iteration.  Returning ``True``
        stops the run (``stop_reason = "callback"``).
    rng : numpy.random.Generator or int or None
        Random source.  A Generator is used as is (and advanced); an int
        seeds ``numpy.random.default_rng``.  ``None`` falls back to
        ``options.seed``.

    Returns
    -------
    PSOResult

    Notes
    -----
    With the same seed (and a deterministic ``f_batch``) two runs are
    bit-for-bit identical, history included.  Random numbers are drawn in a
    fixed order: initial positions ``(n, d)``, then per iteration ``r1`` and
    ``r2`` ``(n, d)`` each.  Initial velocities are zero.

    Examples
    --------
    >>> import numpy as np
    >>> def sphere(X):                      # X: (n_particles, n_dims), one cost per row
    ...     return np.sum((X - 0.5) ** 2, axis=1)
    >>> res = pso_minimize(sphere, [0.0, 0.0], [2.0, 2.0], PSOOptions(n_particles=10, n_iterations=40, seed=1))
    >>> bool(res.best_cost < 1e-4)
    True
    """
    opts = PSOOptions() if options is None else options
    if not isinstance(opts, PSOOptions):
        raise TypeError(f"options must be a PSOOptions, got {type(opts).__name__}")
    if not callable(f_batch):
        raise TypeError("f_batch must be callable: f_batch(X[n_particles, n_dims]) -> costs")
    space = _make_space(lower, upper, scale, names)
    gen = _generator(rng, opts)
    n, d = opts.n_particles, space.n_dims
    sanitize = _Sanitizer(n, opts.worst_cost)

    U = gen.random((n, d))
    V = np.zeros((n, d))
    cost, bad = sanitize(_evaluate(f_batch, space.from_unit(U)))
    P = U.copy()
    p_cost = cost.copy()
    g = int(np.argmin(p_cost))

    hist_best = [float(p_cost[g])]
    hist_x = [space.from_unit(P[g])]
    hist_costs = [cost]
    hist_bad = [bad]

    stop_reason: StopReason = "max_iterations"
    ref = float(p_cost[g])  # best cost at the last significant improvement
    stall = 0
    last = opts.n_iterations
    if callback is not None and callback(0, hist_best[0]) is True and last > 0:
        stop_reason = "callback"
    else:
        for k in range(1, opts.n_iterations + 1):
            U, V = _move(U, V, P, g, k, gen, opts)
            cost, bad = sanitize(_evaluate(f_batch, space.from_unit(U)))
            better = cost < p_cost
            P[better] = U[better]
            p_cost[better] = cost[better]
            g = int(np.argmin(p_cost))
            best = float(p_cost[g])
            hist_best.append(best)
            hist_x.append(space.from_unit(P[g]))
            hist_costs.append(cost)
            hist_bad.append(bad)
            if callback is not None and callback(k, best) is True and k < last:
                stop_reason = "callback"
                break
            if opts.patience is not None:
                if ref - best > opts.tol * abs(ref):
                    ref = best
                    stall = 0
                else:
                    stall += 1
                    if stall >= opts.patience and k < last:
                        stop_reason = "stagnation"
                        break

    n_run = len(hist_best) - 1
    history = PSOHistory(
        best_cost=_readonly(np.array(hist_best)),
        best_x=_readonly(np.array(hist_x)),
        costs=_readonly(np.array(hist_costs)),
        n_invalid=_readonly(np.array(hist_bad, dtype=np.int64)),
    )
    return PSOResult(
        best_x=_readonly(space.from_unit(P[g])),
        best_cost=float(p_cost[g]),
        n_evaluations=n * (n_run + 1),
        n_iterations=n_run,
        stopped_early=n_run < opts.n_iterations,
        stop_reason=stop_reason,
        history=history,
        names=space.names,
        options=opts,
    )
