"""Tuning objectives computed from batches of step-response summaries.

A *summary* is a mapping from metric name to a NumPy array with one entry
per simulated run (e.g. one per particle).  Keys:

=================  =========================================================
``iae``            integral of ``|e|``
``ise``            integral of ``e^2``
``itae``           integral of ``t |e|``
``itse``           integral of ``t e^2``
``overshoot``      overshoot in % of the step
``settling_time``  seconds; NaN if the response did not settle
``rise_time``      seconds; NaN if the response did not rise
``final_error``    ``|r - y(t_end)|``, in output units
``max_abs_u``      largest ``|u|`` over the run
``diverged``       bool, the simulation blew up or was aborted
=================  =========================================================

:class:`Objective` turns a summary into one finite cost per run, with
constraint penalties; :func:`combine` merges the costs of several
scenarios.  Formulas are in ``docs/tuning.md``.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterable, Mapping, Sequence
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["OBJECTIVE_NAMES", "SUMMARY_KEYS", "Objective", "combine", "stack_summaries"]

ObjectiveName = Literal["iae", "ise", "itae", "itse", "gaing", "composite"]
#: Names accepted by :class:`Objective` (and ``aiactl tune --objective``).
OBJECTIVE_NAMES: tuple[str, ...] = ("iae", "ise", "itae", "itse", "gaing", "composite")
#: Summary keys an objective may read (see :meth:`Objective.required_keys`).
SUMMARY_KEYS: tuple[str, ...] = (
    "iae",
    "ise",
    "itae",
    "itse",
    "overshoot",
    "settling_time",
    "rise_time",
    "final_error",
    "max_abs_u",
    "diverged",
)


@dataclasses.dataclass(frozen=True)
class Objective:
    """A scalar cost per run, built from a summary batch.

    Parameters
    ----------
    name : {"iae", "ise", "itae", "itse", "gaing", "composite"}
        Base criterion.  The integral names use the matching summary key.
        ``"gaing"`` is ``(1 - e^-beta) (Mp + Ess) + e^-beta (ts - tr)``
        with ``Mp = overshoot / 100`` (a fraction) and
        ``Ess = final_error / final_scale``.
        ``"composite"`` is ``w_os OS + w_ts ts + w_final Ess + w_itae ITAE``
        with ``OS`` in %, ``ts`` in s, ``Ess = final_error`` (output
        units) and terms of zero weight skipped.
    beta : float
        Gaing weighting factor, default 1.0.
    final_scale : float
        Divisor of ``final_error`` in the Gaing criterion (set it to the
        step amplitude to get Gaing's per-unit error).  Default 1.0.
    w_os, w_ts, w_final, w_itae : float
        Composite weights (>= 0, not all zero).  Default 1.0 each.
    t_unsettled : float or None
        Settling time charged to a run whose ``settling_time`` is NaN
        (typically the simulation horizon).  ``None`` (default): such a run
        gets ``worst_cost``.  Used by ``"gaing"`` and ``"composite"``
        (when ``w_ts > 0``).  A NaN ``rise_time`` counts as 0 in
        ``"gaing"``, so ``ts - tr`` is then the full settling time.
    max_overshoot : float or None
        Overshoot limit in %.  Penalty ``penalty_weight * (OS - max)_+``
        (percentage points).
    max_abs_u : float or None
        Limit on ``max |u|`` (> 0).  Penalty
        ``penalty_weight * (max|u| - limit)_+ / limit``.
    penalty_weight : float
        Multiplier of the constraint violations, default 100.  Choose it
        on the scale of the base cost.
    worst_cost : float
        Cost of a diverged run, or one whose used metrics are NaN or
        infinite; also a cap on every cost.  Default 1e12.  Must exceed
        every realistic cost (scale the metrics, e.g. errors in bar, if
        necessary).

    Notes
    -----
    :meth:`evaluate` always returns finite costs in ``[0, worst_cost]``
    provided the metrics are non-negative.  Negative overshoot is counted
    as 0.

    Examples
    --------
    >>> import numpy as np
    >>> obj = Objective("itae", max_overshoot=2.0)     # ITAE, + 100 per % above 2 %
    >>> summary = {"itae": np.array([1.0, 1.0]), "overshoot": np.array([0.5, 3.0]),
    ...            "diverged": np.array([False, False])}
    >>> obj.evaluate(summary)
    array([  1., 101.])
    """

    name: ObjectiveName = "itae"
    beta: float = 1.0
    final_scale: float = 1.0
    w_os: float = 1.0
    w_ts: float = 1.0
    w_final: float = 1.0
    w_itae: float = 1.0
    t_unsettled: float | None = None
    max_overshoot: float | None = None
    max_abs_u: float | None = None
    penalty_weight: float = 100.0
    worst_cost: float = 1e12

    def __post_init__(self) -> None:
        if self.name not in OBJECTIVE_NAMES:
            raise ValueError(
                f"unknown objective {self.name!r}; choose one of {', '.join(OBJECTIVE_NAMES)}"
            )
        _check(self.beta, "beta", lo=0.0)
        _check(self.final_scale, "final_scale", lo=0.0, strict=True)
        for w in ("w_os", "w_ts", "w_final", "w_itae"):
            _check(getattr(self, w), w, lo=0.0)
        if self.name == "composite" and not any(
            getattr(self, w) > 0 for w in ("w_os", "w_ts", "w_final", "w_itae")
        ):
            raise ValueError("composite objective needs at least one weight > 0")
        if self.t_unsettled is not None:
            _check(self.t_unsettled, "t_unsettled", lo=0.0)
        if self.max_overshoot is not None:
            _check(self.max_overshoot, "max_overshoot (in %)", lo=0.0)
        if self.max_abs_u is not None:
            _check(self.max_abs_u, "max_abs_u", lo=0.0, strict=True)
        _check(self.penalty_weight, "penalty_weight", lo=0.0)
        _check(self.worst_cost, "worst_cost", lo=0.0, strict=True)

    @property
    def required_keys(self) -> tuple[str, ...]:
        """Summary keys that :meth:`evaluate` reads."""
        keys: list[str] = ["diverged"]
        if self.name in ("iae", "ise", "itae", "itse"):
            keys.append(self.name)
        elif self.name == "gaing":
            keys += ["overshoot", "final_error", "settling_time", "rise_time"]
        else:
            for w, k in (
                ("w_os", "overshoot"),
                ("w_ts", "settling_time"),
                ("w_final", "final_error"),
                ("w_itae", "itae"),
            ):
                if getattr(self, w) > 0:
                    keys.append(k)
        if self.max_overshoot is not None and "overshoot" not in keys:
            keys.append("overshoot")
        if self.max_abs_u is not None:
            keys.append("max_abs_u")
        return tuple(keys)

    def violations(self, summary: Mapping[str, Any]) -> list[str]:
        """The constraints (``max_overshoot``, ``max_abs_u``) one run does not meet.

        The constraints are penalties in the cost; this says whether the tuned run meets them.

        Parameters
        ----------
        summary : mapping of str to float
            The figures of one run (e.g. ``TuneResult.best_summary``).

        Returns
        -------
        list of str
            One sentence per unmet constraint (empty: all met, or none set); an undefined
            figure (NaN) does not meet its constraint.

        Examples
        --------
        >>> from aiactl.tune import Objective
        >>> Objective("itae", max_overshoot=2.0).violations({"overshoot": 52.0, "max_abs_u": 100.0})
        ['overshoot 52 % > max_overshoot 2 %']
        >>> Objective("itae", max_overshoot=2.0).violations({"overshoot": 1.5})
        []
        """
        out = []
        for limit, key, unit in ((self.max_overshoot, "overshoot", " %"), (self.max_abs_u, "max_abs_u", "")):
            if limit is None:
                continue
            v = float(summary.get(key, math.nan))
            if not v <= limit:
                name = "max_overshoot" if key == "overshoot" else "max_abs_u"
                what = "max |u|" if key == "max_abs_u" else key
                out.append(f"{what} {v:.6g}{unit} > {name} {limit:g}{unit}" if math.isfinite(v)
                           else f"{what} is undefined (NaN), so {name} {limit:g}{unit} is not met")
        return out

    def evaluate(self, summary: Mapping[str, ArrayLike]) -> NDArray[np.float64]:
        """Cost of each run in ``summary``.

        Parameters
        ----------
        summary : mapping of str to array_like
            One array per metric, all of the same length (scalars
            broadcast).  Only :attr:`required_keys` are read.

        Returns
        -------
        ndarray of float
            Finite costs, one per run.

        Raises
        ------
        KeyError
            If a required key is missing (the message lists them).
        ValueError
            If the arrays cannot be broadcast together.
        """
        missing = [k for k in self.required_keys if k not in summary]
        if missing:
            raise KeyError(
                f"objective {self.name!r} needs summary key(s) {missing}; the summary has "
                f"{sorted(summary)}. Required: {list(self.required_keys)}"
            )
        try:
            arrays = np.broadcast_arrays(
                *(np.asarray(summary[k], dtype=float) for k in self.required_keys)
            )
        except ValueError:
            shapes = {k: np.shape(summary[k]) for k in self.required_keys}
            raise ValueError(
                f"summary arrays must have one entry per run (same length); got shapes {shapes}"
            ) from None
        m = dict(zip(self.required_keys, arrays))
        invalid = m["diverged"] != 0
        invalid = invalid | np.isnan(m["diverged"])

        with np.errstate(all="ignore"):
            ts = None
            if "settling_time" in m:
                ts = m["settling_time"].copy()
                unsettled = np.isnan(ts)
                if self.t_unsettled is None:
                    invalid = invalid | unsettled
                else:
                    ts[unsettled] = self.t_unsettled

            if self.name in ("iae", "ise", "itae", "itse"):
                base = m[self.name]
            elif self.name == "gaing":
                assert ts is not None
                mp = np.maximum(m["overshoot"], 0.0) / 100.0
                ess = m["final_error"] / self.final_scale
                tr = np.where(np.isnan(m["rise_time"]), 0.0, m["rise_time"])
                eb = math.exp(-self.beta)
                base = (1.0 - eb) * (mp + ess) + eb * (ts - tr)
            else:
                base = np.zeros(arrays[0].shape)
                if self.w_os > 0:
                    base = base + self.w_os * np.maximum(m["overshoot"], 0.0)
                if self.w_ts > 0:
                    assert ts is not None
                    base = base + self.w_ts * ts
                if self.w_final > 0:
                    base = base + self.w_final * m["final_error"]
                if self.w_itae > 0:
                    base = base + self.w_itae * m["itae"]

            penalty = np.zeros(arrays[0].shape)
            if self.max_overshoot is not None:
                penalty = penalty + np.maximum(
                    np.maximum(m["overshoot"], 0.0) - self.max_overshoot, 0.0
                )
            if self.max_abs_u is not None:
                penalty = penalty + np.maximum(m["max_abs_u"] - self.max_abs_u, 0.0) / self.max_abs_u
            cost = base + self.penalty_weight * penalty
            invalid = invalid | ~np.isfinite(cost)
            cost = np.where(invalid, self.worst_cost, np.minimum(cost, self.worst_cost))
        return np.asarray(cost, dtype=float)


def _check(value: float, name: str, *, lo: float, strict: bool = False) -> None:
    ok = isinstance(value, (int, float, np.number)) and not isinstance(value, bool)
    ok = ok and math.isfinite(value) and (value > lo if strict else value >= lo)
    if not ok:
        rel = ">" if strict else ">="
        raise ValueError(f"{name} must be a finite number {rel} {lo:g}, got {value!r}")


def combine(
    costs_per_scenario: Sequence[ArrayLike] | ArrayLike,
    how: Literal["mean", "worst"] = "mean",
    weights: ArrayLike | None = None,
) -> NDArray[np.float64]:
    """Merge the costs of several scenarios into one cost per run.

    Parameters
    ----------
    costs_per_scenario : array_like, shape (n_scenarios, n_runs)
        Row ``s`` holds the costs of scenario ``s`` (e.g. one step size,
        load or supply pressure) for every run.
    how : {"mean", "worst"}
        ``"mean"``: (weighted) mean over scenarios; ``"worst"``: maximum.
    weights : array_like, shape (n_scenarios,), optional
        Non-negative weights for ``"mean"`` (normalised to sum 1).

    Returns
    -------
    ndarray, shape (n_runs,)

    Examples
    --------
    >>> combine([[1.0, 4.0], [3.0, 2.0]], "mean")
    array([2., 3.])
    >>> combine([[1.0, 4.0], [3.0, 2.0]], "worst")
    array([3., 4.])
    """
    C = np.asarray(costs_per_scenario, dtype=float)
    if C.ndim == 1:
        C = C[None, :]  # a single scenario
    if C.ndim != 2 or C.shape[0] == 0:
        raise ValueError(
            f"costs_per_scenario must have shape (n_scenarios, n_runs), got {C.shape}"
        )
    if how == "worst":
        if weights is not None:
            raise ValueError("weights apply to how='mean' only; drop them for how='worst'")
        return C.max(axis=0)
    if how != "mean":
        raise ValueError(f"how must be 'mean' or 'worst', got {how!r}")
    if weights is None:
        return C.mean(axis=0)
    w = np.asarray(weights, dtype=float)
    if w.shape != (C.shape[0],) or np.any(w < 0) or not np.all(np.isfinite(w)) or w.sum() <= 0:
        raise ValueError(
            f"weights must be {C.shape[0]} finite non-negative numbers with a positive sum, "
            f"got {weights!r}"
        )
    return (w / w.sum()) @ C


def stack_summaries(runs: Iterable[Mapping[str, float | bool]]) -> dict[str, NDArray[np.float64]]:
    """Turn a list of per-run summaries (dicts of scalars) into a batch.

    Parameters
    ----------
    runs : iterable of mapping
        All with the same keys.

    Returns
    -------
    dict of str to ndarray
        ``diverged`` is returned as bool, the rest as float.

    Examples
    --------
    >>> stack_summaries([{"iae": 1.0, "diverged": False}, {"iae": 2.0, "diverged": True}])["iae"]
    array([1., 2.])
    """
    runs = list(runs)
    if not runs:
        raise ValueError("stack_summaries needs at least one run")
    keys = list(runs[0])
    for i, r in enumerate(runs):
        if set(r) != set(keys):
            raise ValueError(
                f"run {i} has keys {sorted(r)}, run 0 has {sorted(keys)}; all runs need the same keys"
            )
    return {
        k: np.array([r[k] for r in runs], dtype=bool if k == "diverged" else float) for k in keys
    }
