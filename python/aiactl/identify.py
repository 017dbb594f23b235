"""System identification of the actuator plant from input/output data.

Reproduces and generalises section 2.1 of the paper: a continuous-time
transfer function is fitted to sampled step/PRBS data (2000 samples at
Ts = 0.01 s, first 1200 for estimation, last 800 for validation) and judged
by the MATLAB-style fit percentage.  See ``docs/identification.md``.

Typical use::

    from aiactl import identify as ident
    data = ident.load_csv("step.csv")                # t,u,y columns
    model = ident.fit_tf(data, n_poles=3, n_zeros=2)  # OE fit, global multi-start search
    print(model.fit_est, model.fit_val, model.poles, model.warnings)
    print(model.search.summary(), model.identifiability.pole_std)
    sel = ident.compare_orders(data)                  # order table + pick
    open("plant.toml", "w").write(sel.best.to_toml())
    ident.plot_fit(model, data, "fit.png")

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

from __future__ import annotations

from .ident import *  # noqa: F403
from .ident import __all__ as __all__
