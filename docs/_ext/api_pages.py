"""The API reference pages, generated from the ``__all__`` of each public module.

Run by ``conf.py`` on every build (so a name added to ``__all__`` appears in the
reference without anyone editing a page, and one removed disappears).  Names
are grouped by the module that defines them; every name gets its own page
(``sphinx.ext.autosummary`` stubs, ``docs/_templates/autosummary``).

The same tables are used by ``tests/test_docstrings.py`` (every public name
has a docstring, an example, and numpydoc parameters that match its
signature), so the reference and the checks cover exactly the same names.
"""

from __future__ import annotations

import importlib
import inspect
from pathlib import Path
from typing import Any

#: The public namespaces of aiactl, in the order of the reference, with a title
#: and a short introduction.
NAMESPACES: tuple[tuple[str, str, str], ...] = (
    ("aiactl", "aiactl: controllers, plants, simulation",
     "Everything needed to simulate a closed loop: controller configurations, "
     "plants, references, the sensor model and the simulator."),
    ("aiactl.metrics", "aiactl.metrics: step-response metrics",
     "Overshoot, rise and settling time, steady-state error, integral criteria "
     "and control effort of a step response (definitions: :doc:`/metrics`)."),
    ("aiactl.tune", "aiactl.tune: PSO tuning",
     "Particle-swarm tuning of any numeric controller field, batched through "
     "the C core (user guide: :doc:`/tuning`)."),
    ("aiactl.tune.robust", "aiactl.tune.robust: robust tuning over scenarios",
     "Tuning over a reproducible spread of scenarios (load, supply pressure, friction, "
     "steps over the stroke, encoder and noise) with mean, worst-case or CVaR objectives, "
     "and evaluation on a held-out set (user guide: :doc:`/real-actuator`)."),
    ("aiactl.analysis", "aiactl.analysis: margins and loop shapes",
     "Gain, phase and delay margins, Ms, Mt, bandwidth, Bode and Nyquist data of a loop with the "
     "gains frozen, on python-control (user guide: :doc:`/analysis`)."),
    ("aiactl.rules", "aiactl.rules: tuning rules and relay autotuning",
     "SIMC, AMIGO and Ziegler-Nichols from a fitted FOPDT/SOPDT model or the ultimate point, and "
     "the relay experiment on any plant (user guide: :doc:`/analysis`)."),
    ("aiactl.ident", "aiactl.ident: system identification",
     "Transfer-function identification from sampled input/output data "
     "(user guide: :doc:`/identification`)."),
    ("aiactl.pneumatic", "aiactl.pneumatic: the physics plant",
     "The physics-based pneumatic actuator as a plant of the simulator "
     "(model: :doc:`/pneumatic-model`)."),
    ("aiactl.embedded.export", "aiactl.embedded.export: C headers for firmware",
     "A validated controller initialiser for firmware (user guide: :doc:`/embedded`)."),
    ("aiactl.sweep", "aiactl.sweep: parameter sweeps",
     "Sweeps over controller, plant and reference parameters."),
)

#: Names in ``__all__`` that are plumbing of the command line, not API.
CLI_PLUMBING = frozenset({"add_cli", "run_cli"})

#: Section titles for the defining modules (others get the module's name).
SECTIONS: dict[str, str] = {
    "aiactl.controllers": "Controllers",
    "aiactl.plants": "Plants",
    "aiactl.plant_io": "Plant files",
    "aiactl.sensor": "The sensor model",
    "aiactl.references": "References",
    "aiactl.simulate": "Simulation",
    "aiactl.errors": "Errors",
    "aiactl.tune.tuning": "Tuning a controller",
    "aiactl.tune.objectives": "Objectives",
    "aiactl.tune.pso": "The particle swarm",
    "aiactl.tune.space": "Search spaces",
    "aiactl.ident._data": "Data",
    "aiactl.ident._signals": "Test signals",
    "aiactl.ident._models": "Models",
    "aiactl.ident._validate": "Validation",
    "aiactl.ident._plot": "Plots",
    "aiactl.pneumatic_params": "Parameters",
}


def namespaces() -> list[tuple[str, str, str]]:
    """The namespaces that exist in this build (``aiactl.sweep`` may not yet)."""
    out = []
    for mod, title, intro in NAMESPACES:
        try:
            importlib.import_module(mod)
        except ModuleNotFoundError as exc:
            if exc.name == mod:
                continue
            raise
        out.append((mod, title, intro))
    return out


def public_names(modname: str) -> list[str]:
    """The documented names of a namespace: its ``__all__`` minus CLI plumbing and dunders."""
    mod = importlib.import_module(modname)
    names = getattr(mod, "__all__", None)
    if names is None:  # no __all__: what the module defines itself, without a leading underscore
        names = [n for n, v in vars(mod).items() if not n.startswith("_")
                 and getattr(v, "__module__", modname) == modname and not inspect.ismodule(v)]
    return [n for n in names if n not in CLI_PLUMBING and not n.startswith("__")]


def public_objects() -> list[tuple[str, str, Any]]:
    """(namespace, name, object) for every public name, in reference order."""
    out = []
    for modname, _, _ in namespaces():
        mod = importlib.import_module(modname)
        for name in public_names(modname):
            out.append((modname, name, getattr(mod, name)))
    return out


def defining_module(obj: Any, namespace: str) -> str:
    """Module that defines obj (the namespace itself for data)."""
    if inspect.isclass(obj) or inspect.isfunction(obj):
        return obj.__module__
    return namespace


def _page(modname: str, title: str, intro: str) -> str:
    names = public_names(modname)
    mod = importlib.import_module(modname)
    groups: dict[str, list[str]] = {}
    for n in names:
        groups.setdefault(defining_module(getattr(mod, n), modname), []).append(n)
    lines = [f".. Generated by docs/_ext/api_pages.py from {modname}.__all__; do not edit.", "",
             title, "=" * len(title), "", intro, "",
             f".. automodule:: {modname}", "   :no-members:", "",
             f".. currentmodule:: {modname}", ""]
    for defmod, members in groups.items():
        sec = SECTIONS.get(defmod, "Constants" if defmod == modname else defmod)
        lines += [sec, "-" * len(sec), "", ".. autosummary::", "   :toctree: generated",
                  "   :nosignatures:", ""]
        lines += [f"   {n}" for n in members]
        lines.append("")
    return "\n".join(lines)


INDEX_INTRO = """\
The reference is generated from the docstrings (``help(name)`` shows the same
text).  Every public name has its own page with its parameters (units
included), what it returns and raises, and an example that the test suite
runs (``tests/test_docstrings.py``).  Start from :doc:`/getting-started` if
you are new; the :doc:`/auto_examples/index` show the API at work."""


def _write(path: Path, text: str) -> None:
    if not path.exists() or path.read_text() != text:  # unchanged pages keep their mtime
        path.write_text(text)


def write_pages(outdir: Path) -> list[str]:
    """Write one page per namespace and an index into outdir; returns the page names."""
    outdir.mkdir(parents=True, exist_ok=True)
    pages = []
    for modname, title, intro in namespaces():
        _write(outdir / f"{modname}.rst", _page(modname, title, intro))
        pages.append(modname)
    head = "API reference"
    index = [".. Generated by docs/_ext/api_pages.py; do not edit.", "", head, "=" * len(head), "",
             INDEX_INTRO, "", ".. toctree::", "   :maxdepth: 1", ""] + [f"   {p}" for p in pages] + [""]
    _write(outdir / "index.rst", "\n".join(index))
    return pages
