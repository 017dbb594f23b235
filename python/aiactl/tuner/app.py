"""The tuner's page: Panel widgets and Bokeh plots over :mod:`aiactl.tuner.engine`.

One :class:`Tuner` is one page (one browser tab, or one notebook cell): it owns
its widgets, its figures and the current :class:`~aiactl.tuner.engine.Setup`.
Every change of a widget builds a new set-up (refused with the C core's message
when a value breaks its rule, the widget going back to the last accepted value),
runs it through the C core and redraws.  Nothing here computes a figure itself.
"""

from __future__ import annotations

import dataclasses
import html
import io
import math
import threading
import time
from functools import partial
from pathlib import Path
from typing import Any, Callable

import numpy as np

from ..errors import ConfigError
from ..pneumatic import PneumaticPlant
from ..pneumatic_params import FIELD_DOCS as PNEU_DOCS
from ..references import MultiStep, Step
from ..sensor import Sensor
from . import engine as E

try:
    import panel as pn
    from bokeh.models import ColumnDataSource
    from bokeh.models import Span  # type: ignore[attr-defined]
    from bokeh.plotting import figure
except ImportError as exc:  # pragma: no cover - checked by the verb and aiactl.tuner
    raise ImportError("the tuner needs Panel and Bokeh: pip install 'aiactl[tuner]'") from exc

__all__ = ["Tuner"]

#: Slider ranges of the main gains on the page (the C rule gives the lower end where it has one).
_SLIDERS: dict[str, tuple[float, float, float]] = {
    "kp": (0.0, 200.0, 0.1), "ki": (0.0, 50.0, 0.05), "kd": (0.0, 5.0, 0.001), "eta": (0.0, 0.1, 1e-4),
    "k_n": (0.0, 1.0, 1e-3), "e_max": (0.1, 100.0, 0.1),
}
#: Slider ranges of the physics plant's knobs, in the units shown.
_PNEU_RANGE: dict[str, tuple[float, float, float]] = {
    "mass": (0.05, 10.0, 0.05), "p_supply": (0.2, 1.0, 0.01), "f_coulomb": (0.0, 50.0, 0.5),
    "f_static": (0.0, 60.0, 0.5), "t_pwm": (1.0, 50.0, 0.5), "t_open": (0.0, 10.0, 0.1), "t_close": (0.0, 10.0, 0.1),
}
_W = 340  # width of the control column, px
#: The tools of every figure.
_TOOLS = "pan,box_zoom,wheel_zoom,reset,save"
#: Style of the tables (inside each pane's shadow root).
CSS = """
.aiactl-table { border-collapse: collapse; font-size: 13px; }
.aiactl-table th, .aiactl-table td { border-bottom: 1px solid #ddd; padding: 2px 8px; text-align: right; }
.aiactl-table th { text-align: left; }
.aiactl-alert { background: #f8d7da; color: #58151c; border: 1px solid #f1aeb5; border-radius: 4px; padding: 6px 10px; }
"""
_COLORS = {"y": "#1f77b4", "r": "#444444", "base": "#ff7f0e", "u": "#2ca02c", "kp": "#d62728", "ki": "#9467bd",
           "band": "#1f77b4"}


#: Runs in the page: gives every slider handle (a focusable ``role="slider"`` div that Bokeh leaves
#: without a name) the accessible name of its slider's title, and does so again as the controls
#: are rebuilt (a family switched, a card opened).
LABEL_SLIDERS_JS = """
const deepText = (e) => {
  let t = '';
  const go = (n) => { if (n.nodeType === 3) t += n.textContent; if (n.shadowRoot) go(n.shadowRoot);
                      n.childNodes.forEach(go); };
  go(e);
  return t.trim();
};
const label = () => {
  const walk = (root) => {
    root.querySelectorAll('button').forEach(b => {
      if (!b.getAttribute('aria-label') && !b.textContent.trim()) {
        const t = deepText(b); if (t) b.setAttribute('aria-label', t);
      }
    });
    root.querySelectorAll('.noUi-handle').forEach(h => {
      if (h.getAttribute('aria-label')) return;
      const t = root.querySelector('.bk-slider-title');
      if (t) h.setAttribute('aria-label', t.textContent.split(':')[0].trim());
    });
    root.querySelectorAll('*').forEach(e => { if (e.shadowRoot) walk(e.shadowRoot); });
  };
  walk(document);
};
label();
setInterval(label, 1000);
"""


def label_sliders(doc: Any) -> None:
    """Install :data:`LABEL_SLIDERS_JS` on a Bokeh document (the page of a served tuner)."""
    from bokeh.models import CustomJS
    doc.js_on_event("document_ready", CustomJS(code=LABEL_SLIDERS_JS))


def _with_tip(w: Any, doc: str) -> Any:
    """A slider with its field's documentation as a tooltip beside it (sliders have no description)."""
    return pn.Row(w, pn.widgets.TooltipIcon(value=doc, margin=(28, 0, 0, 0)), width=_W)


def _fmt(v: float) -> str:
    """A number on the page: 6 significant digits (what the browser test reads back)."""
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "–"
    return f"{v:.6g}"


def _val(w: Any, default: float = 0.0) -> float:
    """A numeric widget's value (None, an emptied box, as `default`)."""
    return default if w.value is None else float(w.value)


def _text_value(v: Any) -> str:
    return repr(float(v)) if isinstance(v, float) and math.isfinite(v) else str(v)


class Tuner:
    """An interactive tuner: plant, controller, reference and sensor widgets; live plots and metrics.

    Parameters
    ----------
    setup : Setup, str or Path, optional
        The starting set-up, or a single-run TOML (``aiactl simulate --config``) or plant TOML to
        start from (default: the paper's plant and PI).

    Examples
    --------
    >>> from aiactl.tuner import Tuner
    >>> t = Tuner()
    >>> t.set_field("kp", 40.0)
    >>> round(t.view.metrics["overshoot"], 3) == round(t.view.response.metrics().overshoot, 3)
    True
    """

    def __init__(self, setup: Any = None) -> None:
        if setup is None:
            setup = E.Setup()
        elif not isinstance(setup, E.Setup):
            setup = E.setup_from_file(setup)
        self.setup: E.Setup = setup
        self.baseline: E.RunView | None = None
        self.view: E.RunView = E.run(setup)
        self.n_runs = 1
        self.last_update_s = 0.0
        self.tune_result: Any = None
        self._silent = False
        self._message = ""
        self._doc: Any = None
        self._build()
        self._refresh()

    # ------------------------------------------------------------------ widgets
    def _build(self) -> None:
        self.alert = pn.pane.HTML("", visible=False, sizing_mode="stretch_width", name="message",
                                  stylesheets=[CSS])
        self.info = pn.pane.Markdown("", width=_W)
        self._build_plant()
        self._build_controller()
        self._build_reference()
        self._build_actions()
        self._build_plots()
        self._build_margins()
        self._build_robustness()
        self._build_tuning()
        self._fill_plant_box()
        self._build_ctrl_widgets()
        self._fill_ctrl_box()
        self._show_reference_kind()

        controls = pn.Column(
            pn.pane.Markdown("### Plant", margin=(0, 5)), self.w_plant, self.plant_box,
            pn.pane.Markdown("### Controller", margin=(0, 5)), self.w_family, self.ctrl_box,
            pn.pane.Markdown("### Reference and sensor", margin=(0, 5)), self.w_ref_kind,
            pn.Row(self.w_start, self.w_step), self.w_multi, pn.Row(self.w_t_end, self.w_dt),
            pn.Row(self.w_quantum, self.w_noise),
            pn.pane.Markdown("### Save", margin=(0, 5)), pn.Row(self.b_pin, self.b_unpin), self.d_toml,
            pn.Row(self.w_save_path, self.b_save), self.b_header, self.d_header,
            width=_W + 20,
        )
        self.tabs = tabs = pn.Tabs(
            ("Response", pn.Column(self.f_y, self.f_u, self.f_k, sizing_mode="stretch_width")),
            ("Margins and Bode", pn.Column(self.w_freeze, self.margins_pane, self.f_mag, self.f_ph,
                                           sizing_mode="stretch_width")),
            ("Robustness", pn.Column(pn.Row(self.w_env_n, self.w_env_plant, self.w_env_step, self.b_env),
                                     self.env_pane, self.f_env, sizing_mode="stretch_width")),
            ("Tune (PSO)", pn.Column(pn.Row(self.w_pso_particles, self.w_pso_iter, self.w_pso_obj, self.b_pso,
                                            self.b_pso_load), self.pso_bar, self.pso_pane,
                                     sizing_mode="stretch_width")),
            sizing_mode="stretch_width", dynamic=False,
        )
        tabs.param.watch(lambda e: self._refresh_loop(), "active")
        main = pn.Column(self.alert, self.status, self.metrics_pane, tabs, sizing_mode="stretch_width")
        self.layout = pn.Row(pn.Column(pn.pane.Markdown("## aiactl tuner", margin=(0, 5)), controls, self.info),
                             main, sizing_mode="stretch_width", name="aiactl tuner")

    def _build_plant(self) -> None:
        """The plant selector, the plant file and the pneumatic parameters' sliders."""
        s = self.setup
        kind = "pneumatic" if isinstance(s.plant, PneumaticPlant) else ("ipa-paper" if s.plant_source == "ipa-paper"
                                                                          else "file")
        self.w_plant = pn.widgets.Select(label="Plant", options={"the paper's IPA model": "ipa-paper",
                                                                "physics plant (pneumatic)": "pneumatic",
                                                                "plant file (TF/SS/identified TOML)": "file"},
                                         value=kind, width=_W, description="Which plant the loop runs on")
        self.w_plant_file = pn.widgets.TextInput(label="Plant file", placeholder="path/to/plant.toml",
                                                 value=s.plant_source if kind == "file" else "", width=_W - 80,
                                                 description="A TOML with a [plant] table (type = tf, ss, "
                                                 "identified, pneumatic), as `aiactl simulate --plant` reads")
        self.b_plant_file = pn.widgets.Button(label="Load", width=70, description="Load the plant file",
                                              align="end")
        self.w_pneu: dict[str, Any] = {}
        self.pneu_rows: dict[str, Any] = {}
        base = s.plant.params if isinstance(s.plant, PneumaticPlant) else None
        from ..pneumatic_params import PneumaticParams
        defaults = base or PneumaticParams()
        for k, (label, fac, unit) in E.PNEUMATIC_KNOBS.items():
            lo, hi, step = _PNEU_RANGE[k]
            v = float(getattr(defaults, k)) * fac
            w = pn.widgets.FloatSlider(label=f"{label} ({unit})", start=min(lo, v), end=max(hi, v), step=step,
                                       value=v, width=_W - 40)
            self.pneu_rows[k] = _with_tip(w, PNEU_DOCS.get(k, k))
            w.param.watch(self._on_plant, "value_throttled")
            self.w_pneu[k] = w
        self.w_plant.param.watch(self._on_plant, "value")
        self.b_plant_file.on_click(self._on_plant)
        self.plant_box = pn.Column(width=_W)

    def _build_controller(self) -> None:
        """The controller family selector (its fields: ``_build_ctrl_widgets``)."""
        s = self.setup
        self.w_family = pn.widgets.Select(label="Controller family",
                                          options={v: k for k, v in E.FAMILY_LABELS.items()},
                                          value=E.family_of(s.controller), width=_W,
                                          description="PI, PID, AIA (fixed eta), nonlinear AIA (eta = cosh(k_n e)) "
                                          "or the positioning PID (band, dead-zone compensation, rate limit)")
        self.w_family.param.watch(self._on_family, "value")
        self.ctrl_box = pn.Column(width=_W)
        self.w_ctrl: dict[str, Any] = {}

    def _build_reference(self) -> None:
        """The reference (step or multi-step), the horizon, the control period and the sensor."""
        s = self.setup
        ref = s.reference
        self.w_ref_kind = pn.widgets.RadioButtonGroup(label="Reference", options=["step", "multi-step"],
                                                      value="multi-step" if isinstance(ref, MultiStep) else "step",
                                                      width=_W, description="A step, or steps at given times")
        self.w_step = pn.widgets.FloatInput(label="Step to (y units)", value=float(ref.r_final), width=_W // 2 - 5,
                                            description="Final value of the step")
        self.w_start = pn.widgets.FloatInput(label="Start (y units)", value=float(ref.r_initial), width=_W // 2 - 5,
                                             description="Value before the step (the plant starts at rest there)")
        ms = ", ".join(f"{t:g}:{v:g}" for t, v in zip(ref.times, ref.levels)) if isinstance(ref, MultiStep) \
            else "0:20, 3:60, 6:30"
        self.w_multi = pn.widgets.TextInput(label="Multi-step (time:value, ...)", value=ms, width=_W,
                                            description="Switching times in s and the level from each on")
        self.w_t_end = pn.widgets.FloatInput(label="Horizon t_end (s)", value=s.t_end, start=1e-3, width=_W // 2 - 5,
                                             description="Length of the run, s")
        self.w_dt = pn.widgets.FloatInput(label="Control period dt (s)", value=s.dt, start=1e-6, step=1e-4,
                                          width=_W // 2 - 5, description="Sample period of the controller, s")
        self.w_quantum = pn.widgets.FloatInput(label="Sensor quantum", value=s.sensor.quantum, start=0.0, step=0.01,
                                               width=_W // 2 - 5, description="Quantisation step of the measurement "
                                               "(0.01 mm for the IPA's encoder); 0 = none")
        self.w_noise = pn.widgets.FloatInput(label="Sensor noise std", value=s.sensor.noise_std, start=0.0,
                                             step=0.01, width=_W // 2 - 5,
                                             description="Standard deviation of Gaussian noise on the measurement")
        w_: Any
        for w_ in (self.w_ref_kind, self.w_step, self.w_start, self.w_multi, self.w_t_end, self.w_dt,
                  self.w_quantum, self.w_noise):
            w_.param.watch(self._on_reference, "value")

    def _build_actions(self) -> None:
        """Baseline pin, TOML download and save, firmware header export."""
        self.b_pin = pn.widgets.Button(label="Pin baseline", color="default", width=_W // 2 - 5,
                                       description="Keep the current response to compare against")
        self.b_pin.on_click(self._on_pin)
        self.b_unpin = pn.widgets.Button(label="Clear baseline", width=_W // 2 - 5,
                                         description="Forget the pinned baseline")
        self.b_unpin.on_click(self._on_unpin)
        self.d_toml = pn.widgets.FileDownload(callback=self._toml_file, filename="tuner.toml",
                                              label="Download set-up TOML", color="primary", width=_W,
                                              description="The set-up as a TOML `aiactl simulate --config` reads")
        self.w_save_path = pn.widgets.TextInput(label="Save set-up to (path on the server)", value="tuner.toml",
                                                width=_W - 80, description="Where Save writes the TOML (atomically)")
        self.b_save = pn.widgets.Button(label="Save", width=70, align="end", description="Write the set-up TOML")
        self.b_save.on_click(self._on_save)
        self.b_header = pn.widgets.Button(label="Export firmware header", width=_W,
                                          description="Check the controller for firmware (the refusals of "
                                          "`aiactl export`) and offer the C header")
        self.b_header.on_click(self._on_header)
        self.d_header = pn.widgets.FileDownload(callback=self._header_file, filename="aia_params.h",
                                                label="Download aia_params.h", disabled=True, width=_W,
                                                description="The exported header")

    def _build_plots(self) -> None:
        """The response figures (y and r, u and its limits, the gains) and the metrics table."""
        tools = _TOOLS
        self.src = ColumnDataSource({k: [] for k in ("t", "y", "r", "u", "kp", "ki")})
        self.src_base = ColumnDataSource({k: [] for k in ("t", "y", "u")})
        self.src_env = ColumnDataSource({k: [] for k in ("t", "p5", "p50", "p95")})
        self.f_y = figure(height=250, sizing_mode="stretch_width", title="Output y and reference r",
                          x_axis_label="t (s)", y_axis_label="y", tools=tools)
        self.f_y.line("t", "r", source=self.src, color=_COLORS["r"], line_dash="dotted", legend_label="r")
        self.f_y.line("t", "y", source=self.src_base, color=_COLORS["base"], line_dash="dashed",
                      legend_label="baseline y")
        self.f_y.line("t", "y", source=self.src, color=_COLORS["y"], line_width=2, legend_label="y")
        self.f_y.legend.location = "bottom_right"
        self.f_u = figure(height=190, sizing_mode="stretch_width", title="Control u and its limits",
                          x_axis_label="t (s)", y_axis_label="u", tools=tools, x_range=self.f_y.x_range)
        self.f_u.line("t", "u", source=self.src_base, color=_COLORS["base"], line_dash="dashed")
        self.f_u.line("t", "u", source=self.src, color=_COLORS["u"])
        self.span_lo = Span(location=0, dimension="width", line_color="#d62728", line_dash="dashed", visible=False)
        self.span_hi = Span(location=0, dimension="width", line_color="#d62728", line_dash="dashed", visible=False)
        self.f_u.add_layout(self.span_lo)
        self.f_u.add_layout(self.span_hi)
        self.f_k = figure(height=190, sizing_mode="stretch_width", title="Gains Kp(t), Ki(t)",
                          x_axis_label="t (s)", y_axis_label="gain", tools=tools, x_range=self.f_y.x_range)
        self.f_k.line("t", "kp", source=self.src, color=_COLORS["kp"], legend_label="Kp")
        self.f_k.line("t", "ki", source=self.src, color=_COLORS["ki"], legend_label="Ki")
        self.f_k.legend.location = "top_left"
        self.metrics_pane = pn.pane.HTML("", sizing_mode="stretch_width", name="metrics", stylesheets=[CSS])

    def _build_margins(self) -> None:
        """The freeze time, the margins table and the Bode figures of the loop."""
        s = self.setup
        tools = _TOOLS
        self.w_freeze = pn.widgets.FloatSlider(label="Freeze adaptive gains at t (s)", start=0.0,
                                               end=max(s.t_end, 1e-3), step=max(s.t_end / 200, 1e-3), value=0.0,
                                               width=_W)
        self.w_freeze.param.watch(self._on_freeze, "value_throttled")
        self.margins_pane = pn.pane.HTML("", sizing_mode="stretch_width", name="margins", stylesheets=[CSS])
        self.src_bode = ColumnDataSource({k: [] for k in ("w", "db", "ph")})
        self.f_mag = figure(height=200, sizing_mode="stretch_width", x_axis_type="log", title="Loop L = C G: gain",
                            x_axis_label="omega (rad/s)", y_axis_label="|L| (dB)", tools=tools)
        self.f_mag.line("w", "db", source=self.src_bode)
        self.f_mag.add_layout(Span(location=0, dimension="width", line_dash="dotted", line_color="#888888"))
        self.f_ph = figure(height=200, sizing_mode="stretch_width", x_axis_type="log", title="Loop L = C G: phase",
                           x_axis_label="omega (rad/s)", y_axis_label="phase (deg)", tools=tools,
                           x_range=self.f_mag.x_range)
        self.f_ph.line("w", "ph", source=self.src_bode, color="#9467bd")
        self.f_ph.add_layout(Span(location=-180, dimension="width", line_dash="dotted", line_color="#888888"))

    def _build_robustness(self) -> None:
        """The envelope's settings, its table and its figure."""
        tools = _TOOLS
        self.w_env_n = pn.widgets.IntInput(label="Runs", value=64, start=2, end=4096, width=100,
                                           description="Runs of the envelope")
        self.w_env_plant = pn.widgets.FloatInput(label="Plant spread (±fraction)", value=0.2, start=0.0, end=0.95,
                                                 step=0.05, width=110, description="Uniform relative spread of the "
                                                 "plant: gain and poles (linear), mass, friction, supply (physics)")
        self.w_env_step = pn.widgets.FloatInput(label="Step spread (±fraction)", value=0.3, start=0.0, end=0.95,
                                                step=0.05, width=110, description="Uniform relative spread of the "
                                                "step size")
        self.b_env = pn.widgets.Button(label="Run envelope", color="primary", width=150,
                                       description="N runs through the sweep engine: p5-p95 band and median")
        self.b_env.on_click(self._on_envelope)
        self.env_pane = pn.pane.HTML("", sizing_mode="stretch_width", name="envelope", stylesheets=[CSS])
        self.f_env = figure(height=260, sizing_mode="stretch_width", title="Envelope of the normalised output",
                            x_axis_label="t (s)", y_axis_label="(y - start) / step", tools=tools)
        self.f_env.varea("t", "p5", "p95", source=self.src_env, fill_alpha=0.25, fill_color=_COLORS["band"],
                         legend_label="p5-p95")
        self.f_env.line("t", "p50", source=self.src_env, line_width=2, legend_label="median")
        self.f_env.legend.location = "bottom_right"

    def _build_tuning(self) -> None:
        """The PSO's settings, buttons, progress and result."""
        self.w_pso_particles = pn.widgets.IntInput(label="Particles", value=16, start=2, end=500, width=100,
                                                   description="Swarm size")
        self.w_pso_iter = pn.widgets.IntInput(label="Iterations", value=20, start=0, end=2000, width=100,
                                              description="PSO iterations")
        self.w_pso_obj = pn.widgets.Select(label="Objective", options=["itae", "iae", "ise", "itse"], value="itae",
                                           width=100, description="Cost per run (aiactl tune's objectives)")
        self.b_pso = pn.widgets.Button(label="Start PSO from here", color="primary", width=170,
                                       description="aiactl tune's engine from the current point, in the background")
        self.b_pso.on_click(self._on_pso)
        self.b_pso_load = pn.widgets.Button(label="Load PSO result", width=150, disabled=True,
                                            description="Set the controller to the best configuration found")
        self.b_pso_load.on_click(self._on_pso_load)
        self.pso_bar = pn.indicators.Progress( value=0, max=100, width=_W, bar_color="primary")
        self.pso_pane = pn.pane.HTML("", sizing_mode="stretch_width", name="pso", stylesheets=[CSS])
        self.status = pn.pane.HTML("", sizing_mode="stretch_width", name="status")

    def _on_freeze(self, event: Any = None) -> None:
        self._loop_stale = True
        self._refresh_loop()

    def _fill_plant_box(self) -> None:
        kind = self.w_plant.value
        if kind == "pneumatic":
            self.plant_box.objects = list(self.pneu_rows.values())
        elif kind == "file":
            self.plant_box.objects = [pn.Row(self.w_plant_file, self.b_plant_file)]
        else:
            self.plant_box.objects = [pn.pane.Markdown("G(s) = (0.3149 s² + 3.325 s + 0.6925) / "
                                                       "(s³ + 5.793 s² + 2.241 s + 0.2154)", width=_W)]

    def _build_ctrl_widgets(self) -> None:
        """One widget per field of every family, built once (a family switch only shows and hides them)."""
        self.w_ctrl, self.ctrl_rows = {}, {}
        owner: dict[str, Any] = {}
        for cls in (E.FAMILIES["nonlinear_aia"], E.FAMILIES["aia"], E.FAMILIES["pid"]):
            for f in dataclasses.fields(cls):
                owner.setdefault(f.name, cls())
        main: list[Any] = []
        more: list[Any] = []
        w: Any
        row: Any
        for name, c in owner.items():
            v = getattr(c, name)
            doc = E.field_doc(name)
            opts = E.choices(name)
            if opts:
                w = pn.widgets.Select(label=name, options=list(opts), value=v, width=_W - 20, description=doc)
                row = w
                more.append(row)
            elif name in _SLIDERS:
                lo, hi, step = _SLIDERS[name]
                rlo, _ = E.field_rule(c, name)
                lo = max(lo, rlo) if math.isfinite(rlo) else lo
                w = pn.widgets.FloatSlider(label=name, start=lo, end=hi, step=step, value=min(max(float(v), lo), hi),
                                           width=_W - 40, format="0[.]000000")
                row = _with_tip(w, doc + self._rule_text(c, name))
                main.append(row)
            else:
                w = pn.widgets.TextInput(label=name, value=_text_value(v), width=_W - 20,
                                         description=doc + self._rule_text(c, name))
                row = w
                more.append(row)
            evt = "value_throttled" if isinstance(w, pn.widgets.FloatSlider) else "value"
            w.param.watch(partial(self._on_field, name), evt)
            self.w_ctrl[name], self.ctrl_rows[name] = w, row
        self.ctrl_box.objects = [*main, pn.Card(*more, title="All fields (greyed: not used by this family)", collapsed=True,
                                                width=_W, header_background="#eeeeee")]

    def _fill_ctrl_box(self) -> None:
        """Show the fields the current family uses, with the configuration's values."""
        c = self.setup.controller
        used = set(E.fields_of(c))
        self._silent = True
        try:
            self._fill_ctrl_values(c, used)
        finally:
            self._silent = False

    def _fill_ctrl_values(self, c: Any, used: set[str]) -> None:
        with pn.io.hold():
            for name, w in self.w_ctrl.items():
                off = name not in used
                if w.disabled != off:
                    w.disabled = off
                if off:
                    continue
                v = getattr(c, name)
                if isinstance(w, pn.widgets.FloatSlider):
                    if math.isfinite(v):
                        if v < w.start:
                            w.start = v
                        if v > w.end:
                            w.end = v
                    if w.value != v:
                        w.value = float(v)
                elif isinstance(w, pn.widgets.TextInput):
                    if w.value != _text_value(v):
                        w.value = _text_value(v)
                elif w.value != v:
                    w.value = v

    @staticmethod
    def _rule_text(c: Any, name: str) -> str:
        lo, hi = E.field_rule(c, name)
        if lo == -math.inf and hi == math.inf:
            return ""
        if lo == 0.0:
            return " Valid range (C core): >= 0."
        if 0 < lo < 1e-300:
            return " Valid range (C core): > 0."
        return f" Valid range (C core): [{lo:g}, {hi:g}]."

    def _show_reference_kind(self) -> None:
        step = self.w_ref_kind.value == "step"
        self.w_step.visible = step
        self.w_multi.visible = not step

    # ------------------------------------------------------------------ events
    @property
    def message(self) -> str:
        """The message shown on the page ("" when there is none)."""
        return self._message if self.alert.visible else ""

    def _error(self, msg: str) -> None:
        self._message = msg
        self.alert.object = f"<div id='aiactl-alert' role='alert' class='aiactl-alert'>{html.escape(msg)}</div>"
        self.alert.visible = True

    def _ok(self) -> None:
        if self.alert.visible:
            self.alert.visible = False
            self.alert.object = ""
            self._message = ""

    def _apply(self, setup: E.Setup) -> bool:
        """Run a new set-up; on a ConfigError keep the old one and show the message."""
        self._t_apply = time.perf_counter()
        try:
            view = E.run(setup)
        except ConfigError as exc:
            self._error(str(exc))
            return False
        self.setup, self.view = setup, view
        self.n_runs += 1
        self._ok()
        self._refresh()
        return True

    def _revert(self, w: Any, old: Any) -> None:
        self._silent = True
        try:
            if isinstance(w, pn.widgets.FloatSlider):
                w.value = old
            else:
                w.value = old
        finally:
            self._silent = False

    def _on_field(self, name: str, event: Any) -> None:
        if self._silent:
            return
        w = self.w_ctrl[name]
        old = getattr(self.setup.controller, name)
        value = event.new
        if isinstance(w, pn.widgets.TextInput):
            try:
                value = float(str(value).strip())
            except ValueError:
                self._error(f"{name} must be a number (inf and -inf allowed), got {event.new!r}")
                self._revert(w, _text_value(old))
                return
        try:
            ctrl = self.setup.controller.replace(**{name: value})
        except ConfigError as exc:
            self._error(str(exc))
            self._revert(w, _text_value(old) if isinstance(w, pn.widgets.TextInput) else old)
            return
        if not self._apply(self.setup.replace(controller=ctrl)):
            self._revert(w, _text_value(old) if isinstance(w, pn.widgets.TextInput) else old)
            return
        if name == "structure":
            self._fill_ctrl_box()

    def _on_family(self, event: Any) -> None:
        if self._silent:
            return
        ctrl = E.with_valve_limits(E.family_start(event.new, self.setup.plant), self.setup.plant)
        if self._apply(self.setup.replace(controller=ctrl)):
            self._fill_ctrl_box()

    def _plant_from_widgets(self) -> Any:
        kind = self.w_plant.value
        if kind == "pneumatic":
            knobs = {k: w.value / E.PNEUMATIC_KNOBS[k][1] for k, w in self.w_pneu.items()}
            return E.plant_for("pneumatic", knobs, self.setup.plant), "pneumatic"
        if kind == "file":
            path = (self.w_plant_file.value or '').strip()
            if not path:
                raise ConfigError("give the path of a plant TOML and press Load")
            return E.plant_for(path), path
        return E.plant_for("ipa-paper"), "ipa-paper"

    def _on_plant(self, event: Any = None) -> None:
        if self._silent:
            return
        self._fill_plant_box()
        if self.w_plant.value == "file" and getattr(event, "obj", None) is self.w_plant:
            return  # wait for a path and Load
        try:
            plant, source = self._plant_from_widgets()
        except ConfigError as exc:
            self._error(str(exc))
            return
        s = self.setup
        was_pneu = isinstance(s.plant, PneumaticPlant)
        now_pneu = isinstance(plant, PneumaticPlant)
        ctrl, sensor, ref = s.controller, s.sensor, s.reference
        changes: dict[str, Any] = {}
        if now_pneu != was_pneu:
            ctrl = E.with_valve_limits(E.family_start(self.w_family.value, plant), plant)
            sensor = plant.recommended_sensor if now_pneu else Sensor()
            if now_pneu and isinstance(ref, Step) and not 0 <= ref.r_final <= plant.params.stroke * 1e3:
                ref = Step(final=20.0, initial=0.0)
            elif now_pneu and isinstance(ref, Step) and ref.r_final > 100:
                ref = Step(final=20.0, initial=ref.r_initial)
            changes = {"t_end": min(s.t_end, 3.0) if now_pneu else s.t_end}
        new = s.replace(plant=plant, plant_source=source, controller=ctrl, sensor=sensor, reference=ref, **changes)
        if self._apply(new):
            self._sync_widgets()

    def _sync_widgets(self) -> None:
        """Widgets shown from the set-up (after a change of plant that resets the controller)."""
        s = self.setup
        self._silent = True
        try:
            self.w_family.value = E.family_of(s.controller)
            self.w_quantum.value = s.sensor.quantum
            self.w_noise.value = s.sensor.noise_std
            self.w_t_end.value = s.t_end
            self.w_step.value = float(s.reference.r_final)
            self.w_start.value = float(s.reference.r_initial)
        finally:
            self._silent = False
        self._fill_ctrl_box()

    def _on_reference(self, event: Any) -> None:
        if self._silent:
            return
        self._show_reference_kind()
        try:
            if self.w_ref_kind.value == "step":
                ref: Any = Step(final=_val(self.w_step), initial=_val(self.w_start))
            else:
                ref = E.parse_multistep(self.w_multi.value or '', initial=_val(self.w_start))
            sensor = Sensor(quantum=_val(self.w_quantum), noise_std=_val(self.w_noise),
                            seed=self.setup.sensor.seed, delay=self.setup.sensor.delay)
            new = self.setup.replace(reference=ref, sensor=sensor, t_end=_val(self.w_t_end),
                                     dt=_val(self.w_dt))
        except (ConfigError, TypeError, ValueError) as exc:
            self._error(str(exc))
            return
        if self._apply(new):
            self.w_freeze.end = max(new.t_end, 1e-3)

    def _on_pin(self, event: Any = None) -> None:
        self.baseline = self.view
        self._refresh()

    def _on_unpin(self, event: Any = None) -> None:
        self.baseline = None
        self._refresh()

    def _toml_file(self) -> io.StringIO:
        return io.StringIO(E.setup_toml(self.setup))

    def _on_save(self, event: Any = None) -> None:
        path = Path((self.w_save_path.value or '').strip() or "tuner.toml")
        try:
            self.save(path)
        except (OSError, ConfigError) as exc:
            self._error(f"cannot write {path}: {getattr(exc, 'strerror', None) or exc}")
            return
        self._ok()
        self.info.object = f"Saved `{path}`: re-run it with `aiactl simulate --config {path}`."

    def _on_header(self, event: Any = None) -> None:
        from ..embedded.export import render_header
        try:
            self._header = render_header(self.setup.controller, self.setup.dt)
        except ConfigError as exc:
            self.d_header.disabled = True
            self._error(f"aiactl export refuses this controller: {exc}")
            return
        self._ok()
        self.d_header.disabled = False
        self.info.object = "Header ready: `Download aia_params.h` (validated by the C core, double and float)."

    def _header_file(self) -> io.StringIO:
        return io.StringIO(getattr(self, "_header", ""))

    def _on_envelope(self, event: Any = None) -> None:
        t0 = time.perf_counter()
        try:
            env = E.envelope(self.setup, int(_val(self.w_env_n)), plant_spread=_val(self.w_env_plant),
                             step_spread=_val(self.w_env_step))
        except ConfigError as exc:
            self._error(str(exc))
            return
        dt = time.perf_counter() - t0
        self.envelope_result = env
        t, (p5, p50, p95) = E.decimate(env.t, [env.p5, env.p50, env.p95])
        self.src_env.data = {"t": t, "p5": p5, "p50": p50, "p95": p95}
        rows = "".join(f"<tr data-key='{k}'><th>{lab}</th>" + "".join(f"<td>{_fmt(v)}</td>" for v in env.metrics[k])
                       + "</tr>" for k, lab in (("overshoot", "OS %"), ("settling_time", "Ts s"),
                                                ("final_error", "Ess"), ("iae", "IAE"), ("itae", "ITAE"),
                                                ("hunt_pp", "hunting p-p")))
        self.env_pane.object = (f"<p id='aiactl-envelope' data-runs='{env.n}'>{env.n} runs ({env.n_diverged} diverged) "
                                f"in {dt:.2f} s</p><table class='aiactl-table'><tr><th></th><th>p5</th><th>p50</th>"
                                f"<th>p95</th></tr>{rows}</table>")

    # ------------------------------------------------------------------ PSO in the background
    def _on_pso(self, event: Any = None) -> None:
        th: threading.Thread | None = getattr(self, "_pso_thread", None)
        if th is not None and th.is_alive():
            return
        from ..tune import PSOOptions
        from ..tune.tuning import space_from
        fam = self.w_family.value
        s = self.setup
        try:
            from ..tune.physics import FAMILIES as PHYS
            names = PHYS[fam][1] if fam in PHYS else None
            space = space_from(names, s.controller) if names else None
            opts = PSOOptions(n_particles=int(_val(self.w_pso_particles)), n_iterations=int(_val(self.w_pso_iter)),
                              seed=1)
        except (ConfigError, ValueError) as exc:
            self._error(str(exc))
            return
        doc = pn.state.curdoc
        self.pso_bar.value = 0
        self.b_pso.disabled = True
        self.b_pso_load.disabled = True
        self.pso_pane.object = "<p id='aiactl-pso'>PSO running …</p>"
        total = int(_val(self.w_pso_iter)) + 1

        def later(fn: Callable[[], None]) -> None:
            if doc is not None and doc.session_context is not None:
                doc.add_next_tick_callback(fn)
            else:
                fn()

        tuner = self

        class _Bar:
            def __init__(self, n: int, desc: str) -> None:
                self.i = 0
                self.n = max(n, 1)

            def update(self, n: int = 1, postfix: str = "") -> None:
                self.i += n
                v, i, n_ = min(int(100 * self.i / self.n), 100), self.i, self.n

                def show() -> None:
                    tuner.pso_bar.value = v
                    tuner.pso_pane.object = f"<p id='aiactl-pso'>PSO: {i}/{n_} iterations {postfix}</p>"
                later(show)

            def close(self) -> None:
                pass

        def work() -> None:
            from ..tune import tune
            try:
                res = tune(s.plant, s.controller, space, self.w_pso_obj.value, reference=s.reference, t_end=s.t_end,
                           dt=s.dt, substeps=s.substeps, sensor=s.sensor, options=opts, progress=_Bar,
                           settle_band=s.settle_band)
            except Exception as exc:  # noqa: BLE001 - shown on the page, the server goes on
                msg = f"PSO failed: {exc}"

                def failed() -> None:
                    self._error(msg)
                    self.b_pso.disabled = False
                later(failed)
                return
            self.tune_result = res

            def done() -> None:
                self.pso_bar.value = 100
                self.b_pso.disabled = False
                self.b_pso_load.disabled = False
                fields_ = ", ".join(f"{n} = {_fmt(getattr(res.best, n))}" for n in res.space.names)
                self.pso_pane.object = (f"<p id='aiactl-pso' data-done='1'>PSO done: {res.n_evaluations} "
                                        f"configurations in {res.wall_time:.1f} s; best {self.w_pso_obj.value} "
                                        f"{_fmt(res.best_cost)}: {fields_}</p>")
            later(done)

        self._pso_thread = threading.Thread(target=work, name="aiactl-tuner-pso", daemon=True)
        self._pso_thread.start()

    def _on_pso_load(self, event: Any = None) -> None:
        if self.tune_result is None:
            return
        if self._apply(self.setup.replace(controller=self.tune_result.best)):
            self._fill_ctrl_box()

    # ------------------------------------------------------------------ drawing
    def _refresh(self) -> None:
        t0 = time.perf_counter()
        v = self.view
        r = v.response
        t, (y, rr, u, kp, ki) = E.decimate(r.t, [r.y, r.r, r.u, r.kp, r.ki])
        self.src.data = {"t": t, "y": y, "r": rr, "u": u, "kp": kp, "ki": ki}
        if self.baseline is not None:
            b = self.baseline.response
            tb, (yb, ub) = E.decimate(b.t, [b.y, b.u])
            self.src_base.data = {"t": tb, "y": yb, "u": ub}
        else:
            self.src_base.data = {"t": [], "y": [], "u": []}
        c = self.setup.controller
        for span, lim in ((self.span_lo, c.u_min), (self.span_hi, c.u_max)):
            span.visible = math.isfinite(lim)
            span.location = lim if math.isfinite(lim) else 0.0
        title: Any = self.f_k.title
        title.text = "Gains Kp(t), Ki(t)" + ("" if c.TYPE in ("aia", "nonlinear_aia") else " (fixed)")
        self._refresh_table()
        self._loop_stale = True
        if getattr(self, "tabs", None) is not None and self.tabs.active == 1:  # the margins are on show
            self._refresh_loop()
        self.last_update_s = time.perf_counter() - t0

    def _refresh_table(self) -> None:
        v, b = self.view, self.baseline
        server_ms = 1e3 * (time.perf_counter() - getattr(self, "_t_apply", time.perf_counter()))
        head = "<tr><th>metric</th><th>current</th>" + ("<th>baseline</th><th>change</th>" if b else "") + "</tr>"
        rows = []
        for k, lab, unit in E.METRIC_ROWS:
            cur = v.metrics[k]
            cells = f"<td class='cur'>{_fmt(cur)}</td>"
            if b is not None:
                bv = b.metrics[k]
                cells += f"<td class='base'>{_fmt(bv)}</td><td>{_fmt(cur - bv)}</td>"
            why = v.reasons.get(k, "")
            title = f" title='{why}'" if why else ""
            rows.append(f"<tr data-key='{k}'{title}><th>{lab}{(' (' + unit + ')') if unit else ''}</th>{cells}</tr>")
        s = v.response.summary
        gains = f"final Kp = {_fmt(s['final_kp'])}, Ki = {_fmt(s['final_ki'])}"
        state = " <b>diverged</b>" if v.response.diverged else ""
        self.metrics_pane.object = (
            f"<div id='aiactl-run' data-run='{self.n_runs}' data-server-ms='{server_ms:.2f}'><table id='aiactl-metrics' class='aiactl-table'>{head}"
            f"{''.join(rows)}</table><p>{self.setup.controller.TYPE} on {getattr(self.setup.plant, 'name', 'plant')}"
            f", {self.setup.reference.describe()}, dt = {self.setup.dt:g} s; {gains}{state}</p></div>")

    def _refresh_loop(self) -> None:
        if not getattr(self, "_loop_stale", True):
            return
        self._loop_stale = False
        if not self.setup.linear:
            self.margins_pane.object = ("<p id='aiactl-margins'>Margins and Bode need a linear plant; the "
                                        "physics plant is nonlinear (use an identified model of it).</p>")
            self.src_bode.data = {"w": [], "db": [], "ph": []}
            return
        try:
            lv = E.loop(self.setup, self.view.response, _val(self.w_freeze) if hasattr(self, "w_freeze")
                        else None)
        except (ConfigError, ValueError, np.linalg.LinAlgError) as exc:
            self.margins_pane.object = f"<p id='aiactl-margins'>No margins: {exc}</p>"
            return
        m = lv.margins
        gm_db = 20 * math.log10(m.gm) if m.gm > 0 and math.isfinite(m.gm) else math.inf
        frozen = (f" (gains frozen at t = {lv.t_freeze:g} s: Kp = {_fmt(lv.gains[0])}, Ki = {_fmt(lv.gains[1])})"
                  if lv.t_freeze is not None else "")
        self.margins_pane.object = (
            f"<table id='aiactl-margins' class='aiactl-table'><tr><th>gain margin</th><td data-key='gm'>{_fmt(m.gm)}"
            f" ({_fmt(gm_db)} dB) at {_fmt(m.wcg)} rad/s</td></tr><tr><th>phase margin</th><td data-key='pm'>"
            f"{_fmt(m.pm)}° at {_fmt(m.wcp)} rad/s</td></tr><tr><th>delay margin</th><td data-key='dm'>"
            f"{_fmt(m.delay_margin)} s</td></tr><tr><th>Ms, Mt</th><td>{_fmt(m.ms)}, {_fmt(m.mt)}</td></tr>"
            f"<tr><th>bandwidth</th><td>{_fmt(m.bandwidth)} rad/s</td></tr></table>"
            f"<p>sampled loop at dt = {self.setup.dt:g} s (python-control){frozen}</p>")
        self.src_bode.data = {"w": lv.omega, "db": lv.mag_db, "ph": lv.phase_deg}

    # ------------------------------------------------------------------ API
    def set_field(self, name: str, value: Any) -> None:
        """Set a controller field as its widget would (the C check refuses a bad value).

        Parameters
        ----------
        name : str
            A field of the current family.
        value : float or str
            The new value.

        Raises
        ------
        ConfigError
            If the C core rejects the value (the page shows the same message).
        """
        ctrl = self.setup.controller.replace(**{name: value})
        if not self._apply(self.setup.replace(controller=ctrl)):
            raise ConfigError(self._message)
        w = self.w_ctrl.get(name)
        if w is not None:
            self._silent = True
            try:
                w.value = _text_value(value) if isinstance(w, pn.widgets.TextInput) else value
            finally:
                self._silent = False

    def save(self, path: str | Path) -> Path:
        """Write the set-up as a TOML that ``aiactl simulate --config`` reads (atomically).

        Parameters
        ----------
        path : str or Path
            The file.

        Returns
        -------
        Path
        """
        from .._toml import atomic_write_text
        return atomic_write_text(path, E.setup_toml(self.setup))

    def panel(self) -> Any:
        """The page as a Panel layout (display it in a notebook, or ``.servable()`` it).

        Returns
        -------
        panel.layout.Row
        """
        return self.layout

    def _repr_mimebundle_(self, include: Any = None, exclude: Any = None) -> Any:
        return self.layout._repr_mimebundle_(include, exclude)


