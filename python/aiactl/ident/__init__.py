"""Implementation package of :mod:`aiactl.identify` (import from there)."""

from ._data import DT_RTOL, DataError, IOData, default_n_est, load_csv
from ._models import DiscreteModel, TFModel, d2c, fit_arx, fit_oe, fit_percent, fit_tf, simulate_model
from ._plot import plot_fit, plot_residuals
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
    "OrderRow",
    "OrderSelection",
    "ResidualAnalysis",
    "TFModel",
    "compare",
    "compare_orders",
    "d2c",
    "default_n_est",
    "fit_arx",
    "fit_oe",
    "fit_percent",
    "fit_tf",
    "load_csv",
    "make_data",
    "multistep_signal",
    "plot_fit",
    "plot_residuals",
    "prbs_signal",
    "residual_analysis",
    "simulate_model",
    "simulate_tf",
    "step_signal",
]
