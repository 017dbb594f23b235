"""System identification of the actuator plant from input/output data.

Reproduces and generalises section 2.1 of the paper: a continuous-time
transfer function is fitted to sampled step/PRBS data (2000 samples at
Ts = 0.01 s, first 1200 for estimation, last 800 for validation) and judged
by the MATLAB-style fit percentage.  See ``docs/identification.md``.

Typical use::

    from aiactl import ident
    data = ident.load_csv("step.csv")                # t,u,y columns
    model = ident.fit_tf(data, n_poles=3, n_zeros=2)  # OE fit, global multi-start search
    print(model.fit_est, model.fit_val, model.poles, model.warnings)
    print(model.search.summary(), model.identifiability.pole_std)
    sel = ident.compare_orders(data)                  # order table + pick
    open("plant.toml", "w").write(sel.best.to_toml())
    ident.plot_fit(model, data, "fit.png")

The implementation is split over private modules (``_data``, ``_ctfit``, ...); import
from ``aiactl.ident``.

Public API
----------
Data: :class:`IOData`, :func:`load_csv`, :class:`DataError`.
Signals: :func:`step_signal`, :func:`multistep_signal`, :func:`prbs_signal`,
:func:`make_data`, :func:`simulate_tf`.
Models: :func:`fit_tf` -> :class:`TFModel`; :func:`fit_arx`, :func:`fit_oe`
-> :class:`DiscreteModel`; :func:`d2c`, :func:`simulate_model`.
Closed-loop data: :func:`fit_closed_loop` (plant under a known P/PI controller, indirect or
direct), :func:`closed_loop_tf`.
Validation: :func:`fit_percent`, :func:`compare`, :func:`residual_analysis`,
:func:`compare_orders`, :func:`plot_fit`, :func:`plot_residuals`, :func:`plot_response`.
Search and diagnostics: :class:`SearchReport` (``model.search``), :class:`Identifiability`
(``model.identifiability``), :class:`ResponseBand` (``model.response_band()``),
:func:`pe_order`, :func:`experiment_suggestion`; discrete OE helpers :func:`steiglitz_mcbride`,
:func:`discrete_sim`.
"""

from ._data import DT_RTOL, DataError, IOData, default_n_est, load_csv
from ._ctfit import fit_tf
from ._closedloop import closed_loop_tf, fit_closed_loop
from ._diagnostics import Identifiability, ResponseBand, experiment_suggestion, pe_order
from ._models import DiscreteModel, TFModel, d2c, discrete_sim, fit_arx, fit_percent, simulate_model
from ._oefit import fit_oe, steiglitz_mcbride
from ._search import SearchReport
from ._plot import plot_fit, plot_residuals, plot_response
from ._signals import PRBS_TAPS, make_data, multistep_signal, prbs_signal, simulate_tf, step_signal
from ._validate import (
    DEFAULT_ORDERS,
    OrderRow,
    OrderSelection,
    ResidualAnalysis,
    compare,
    compare_orders,
    residual_analysis,
)

__all__ = [
    "DEFAULT_ORDERS",
    "DT_RTOL",
    "PRBS_TAPS",
    "DataError",
    "DiscreteModel",
    "IOData",
    "Identifiability",
    "OrderRow",
    "OrderSelection",
    "ResidualAnalysis",
    "ResponseBand",
    "SearchReport",
    "TFModel",
    "closed_loop_tf",
    "compare",
    "compare_orders",
    "d2c",
    "discrete_sim",
    "experiment_suggestion",
    "default_n_est",
    "fit_arx",
    "fit_closed_loop",
    "fit_oe",
    "fit_percent",
    "fit_tf",
    "load_csv",
    "make_data",
    "pe_order",
    "multistep_signal",
    "plot_fit",
    "plot_residuals",
    "plot_response",
    "prbs_signal",
    "residual_analysis",
    "simulate_model",
    "simulate_tf",
    "steiglitz_mcbride",
    "step_signal",
]
