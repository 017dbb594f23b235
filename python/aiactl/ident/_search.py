"""Multi-start (global) search for the output-error fits: start generation and the report.

Output error is non-convex in the denominator: a local optimiser started from one point can
stop in a local minimum.  :func:`fit_tf` and :func:`fit_oe` therefore refine *many* starts
(instrumental-variable and least-squares estimates, the previous order's model, and pole sets
spread over the band the data resolve) and return the best refined one.  The
:class:`SearchReport` attached to the model says how many starts were refined and how their
costs spread, so a user can see whether the optimum was found by several starts (a robust
optimum) or by one of them only.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.linalg import LinAlgError
from scipy.optimize import least_squares

ComplexArray = NDArray[np.complex128]
FloatArray = NDArray[np.float64]

__all__ = ["SearchReport", "Start", "distinct_order", "global_search", "refine_lsq", "spread_poles"]

_PRIMES = (2, 3, 5, 7, 11, 13, 17, 19, 23, 29, 31, 37, 41, 43, 47, 53, 59, 61, 67, 71)

#: Relative cost difference below which two refined starts count as the same optimum.
SAME_OPTIMUM_RTOL = 1e-6


def _halton(i: int, base: int) -> float:
    """Element ``i >= 1`` of the van der Corput sequence in ``base``."""
    f, r = 1.0, 0.0
    while i > 0:
        f /= base
        r += f * (i % base)
        i //= base
    return r


def spread_poles(n: int, lo: float, hi: float, count: int) -> list[ComplexArray]:
    """Deterministic pole sets spread over the band ``[lo, hi]`` (rad/s).

    Set ``k`` takes ``n`` magnitudes from the ``k``-th point of an ``n``-dimensional Halton
    sequence, log-uniform over the band.  Every second set (for ``n >= 2``) turns its two
    largest magnitudes into a complex pair at their geometric mean, alternately with damping
    0.5 and 0.15, so lightly damped modes have starts near them too.

    Returns
    -------
    list of ndarray
        ``count`` arrays of ``n`` stable poles, each closed under conjugation.
    """
    if n < 1 or count < 1 or not (0 < lo < hi):
        return []
    if n > len(_PRIMES):
        raise ValueError(f"spread_poles supports at most {len(_PRIMES)} poles, got {n}")
    llo, lhi = math.log(lo), math.log(hi)
    out: list[ComplexArray] = []
    for k in range(1, count + 1):
        mags = sorted(math.exp(llo + (lhi - llo) * _halton(k, _PRIMES[d])) for d in range(n))
        poles = [complex(-m, 0.0) for m in mags]
        if n >= 2 and k % 2 == 0:
            zeta = 0.5 if k % 4 == 0 else 0.15
            w = math.sqrt(mags[-1] * mags[-2])
            wd = w * math.sqrt(1.0 - zeta * zeta)
            poles[-2:] = [complex(-zeta * w, wd), complex(-zeta * w, -wd)]
        out.append(np.asarray(poles, dtype=np.complex128))
    return out


def distinct_order(costs: list[float], keys: list[NDArray[np.float64]], rtol: float = 1e-4) -> list[int]:
    """Indices of ``costs`` in increasing order, dropping entries whose parameter vector
    ``keys[i]`` matches an earlier kept one within ``rtol`` (the same local optimum reached
    from two starts)."""
    order = sorted(range(len(costs)), key=lambda i: (not math.isfinite(costs[i]), costs[i]))
    kept: list[int] = []
    for i in order:
        if not math.isfinite(costs[i]):
            continue
        ki = keys[i]
        if any(ki.shape == keys[j].shape
               and float(np.linalg.norm(ki - keys[j])) <= rtol * max(float(np.linalg.norm(keys[j])), 1e-12)
               for j in kept):
            continue
        kept.append(i)
    return kept


class Start:
    """One start of a global search: parameters, costs (mean squares) and what the caller
    needs to evaluate it (``payload``, e.g. the time-scaled problem)."""

    def __init__(self, label: str, x0: FloatArray, start_cost: float, payload: Any = None) -> None:
        self.label, self.x, self.start_cost, self.payload = label, x0, start_cost, payload
        self.cost = start_cost
        self.nfev = 0
        self.status = 0


def refine_lsq(st: Start, resid: Callable[[FloatArray], FloatArray],
               jac: Callable[[FloatArray], FloatArray] | str, bounds: tuple[FloatArray, FloatArray],
               budget: int, tol: float) -> None:
    """Refine ``st`` in place with ``least_squares`` (trf); keep the result only if it is no
    worse.  The cost stored is the mean square of the residual."""
    if budget <= 0:
        return
    try:
        res = least_squares(resid, st.x, jac=jac, bounds=bounds, method="trf", x_scale="jac",
                            ftol=tol, xtol=tol, gtol=tol, max_nfev=budget)
    except (ValueError, np.linalg.LinAlgError, LinAlgError):
        return
    n_res = max(int(np.size(res.fun)), 1)
    c = 2.0 * float(res.cost) / n_res
    if math.isfinite(c) and not (c > st.cost):
        st.x, st.cost = np.asarray(res.x, dtype=float), c
    st.nfev += int(res.nfev)
    st.status = int(res.status)


def global_search(starts: list[Start], refine: Callable[[Start, int, float], None],
                  key: Callable[[Start], FloatArray], scout_budget: int, polish_budget: int,
                  n_polish: int = 2) -> tuple[int, list[int]]:
    """Refine every start a little (``scout_budget`` evaluations, loose tolerance), then the
    ``n_polish`` best *distinct* ones to convergence; return the index of the best start and
    the indices polished.  The best start's cost is the minimum over all refined starts."""
    for st in starts:
        refine(st, scout_budget, 1e-9)
    order = distinct_order([st.cost for st in starts], [key(st) for st in starts])
    polished = order[:n_polish]
    for i in polished:
        refine(starts[i], polish_budget, 1e-13)
    best = min(range(len(starts)), key=lambda i: (not math.isfinite(starts[i].cost), starts[i].cost))
    return best, polished


@dataclass(frozen=True)
class SearchReport:
    """How the output-error optimum was searched for.

    Attributes
    ----------
    labels : tuple of str
        One label per start (``"arx poles"``, ``"srivc from band poles"``, ``"spread 3"``,
        ``"previous order"``, ...).
    start_costs : tuple of float
        Mean squared output error at each start (numerator fitted by least squares).
    refined_costs : tuple of float
        Mean squared output error after the local refinement of each start (NaN for a start
        that broke down).  The returned model's cost is the smallest of these (up to
        rounding).
    best : str
        Label of the start that gave the returned model.
    n_polished : int
        Number of distinct optima refined to full convergence (the others stop after a short
        scouting refinement).
    reference : str
        The simple reference model the fit is checked against (e.g. ``"ARX(3,3,1)"``).
    reference_cost : float
        Its mean squared output error (simulation from rest) on the estimation samples
        (NaN when the reference model is unstable).

    Notes
    -----
    Costs are in the squared unit of the output.  Built by :func:`fit_tf` and
    :func:`fit_oe` and attached as ``model.search``.  A robust optimum is one that
    several starts reach (``n_at_best > 1``).

    Examples
    --------
    Every start of a well-posed first-order fit reaches the same optimum:

    >>> from aiactl import ident
    >>> u = ident.prbs_signal(200, 0.05, order=5, clock_period=2)
    >>> data = ident.make_data(lambda v: ident.simulate_tf([2], [1, 1], v, 0.05), u, 0.05, noise_std=0.01, seed=1)
    >>> model = ident.fit_tf(data, 1, 0, n_spread=0)
    >>> model.search.labels[0], "band poles" in model.search.labels
    ('arx poles', True)
    >>> model.search.n_at_best == model.search.n_starts, model.search.reference
    (True, 'ARX(1,1,1) simulated')
    >>> print("search:", model.search.summary())  # doctest: +ELLIPSIS
    search: ... starts, ... reached the best cost 7.15...e-05 (median ..., worst ...); best from ...
    """

    labels: tuple[str, ...]
    start_costs: tuple[float, ...]
    refined_costs: tuple[float, ...]
    best: str
    n_polished: int
    reference: str
    reference_cost: float

    @property
    def n_starts(self) -> int:
        """Number of starts refined."""
        return len(self.labels)

    @property
    def best_cost(self) -> float:
        """Smallest refined cost."""
        finite = [c for c in self.refined_costs if math.isfinite(c)]
        return min(finite) if finite else math.nan

    @property
    def spread(self) -> tuple[float, float, float]:
        """``(min, median, max)`` of the finite refined costs."""
        finite = np.asarray([c for c in self.refined_costs if math.isfinite(c)])
        if finite.size == 0:
            return (math.nan, math.nan, math.nan)
        return (float(finite.min()), float(np.median(finite)), float(finite.max()))

    @property
    def n_at_best(self) -> int:
        """Number of starts whose refined cost is within 1e-6 (relative) of the best."""
        b = self.best_cost
        return sum(1 for c in self.refined_costs if math.isfinite(c) and c <= b * (1 + SAME_OPTIMUM_RTOL) + 1e-300)

    def summary(self) -> str:
        """One line: starts, how many reached the best cost, the spread."""
        lo, med, hi = self.spread
        return (f"{self.n_starts} starts, {self.n_at_best} reached the best cost {lo:.6g} "
                f"(median {med:.6g}, worst {hi:.6g}); best from {self.best}")

    def to_dict(self) -> dict[str, object]:
        """JSON-ready form."""
        def num(x: float) -> float | None:
            return float(x) if math.isfinite(x) else None
        lo, med, hi = self.spread
        return {"n_starts": self.n_starts, "n_at_best": self.n_at_best, "best": self.best,
                "cost_min": num(lo), "cost_median": num(med), "cost_max": num(hi),
                "n_polished": self.n_polished, "reference": self.reference,
                "reference_cost": num(self.reference_cost),
                "starts": [{"label": lab, "start_cost": num(s), "refined_cost": num(r)}
                           for lab, s, r in zip(self.labels, self.start_costs, self.refined_costs, strict=True)]}
