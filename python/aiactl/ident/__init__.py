"""Implementation package of :mod:`aiactl.identify` (import from there)."""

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
