"""The ``identified`` setting's deployment: tune on the identified model, run on the physics plant.

The experiment file of the setting (``experiments/paper/table1-identified.toml``) identifies the
physics plant (its ``[plant]`` table, :mod:`aiactl.ident.pipeline`) and runs Table 1 on the model
as the paper did.  :func:`identified_blocks` then does what a user of a real rig needs: each paper
controller tuned on that model by the ``physics-tuned`` setting's robust PSO and deployed on the
physics plant over the held-out scenarios (:mod:`aiactl.tune.deploy`), beside the same chain run
on the paper's own experiment (one open-loop valve step) and the controllers tuned on the plant
itself (``experiments/physics-tuned/``).
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import Any, Callable

from .._toml import read_toml
from ..controllers import ControllerConfig, controller_from_toml
from ..experiment import Experiment, experiments_dir
from ..ident.pipeline import identification_from_toml
from ..plant_io import plant_from_toml
from ..pneumatic import PneumaticPlant
from ..report.doc import Bullets, Code, Heading, Para
from ..tune import PSOOptions, deploy, physics
from ..tune.physics import StudyResult

__all__ = ["identified_blocks", "load_cached", "retune", "QUICK_BUDGET", "TUNED_DIR", "RETUNE", "MODEL_STEP"]

#: The PSO budget of ``--quick`` (tests): a smoke run of the chain, not a tuning.
QUICK_BUDGET = PSOOptions(n_particles=3, n_iterations=1)


#: Folder (beside experiments/paper/) of the controllers tuned on the identified models, one
#: sub-folder per identification experiment.
TUNED_DIR = "identified-tuned"
#: The reference of their single-run files: a linear model runs from rest at 0.
MODEL_STEP = {"type": "step", "initial": 0.0, "final": 100.0, "t_step": 0.0}
#: The command that re-tunes them.
RETUNE = "python tools/closed_loop_ident_study.py --tune"


def _fields(family: str) -> list[str]:
    return [spec.partition("=")[0] for spec in physics.FAMILIES[family][1]]


def _study_dir(exp: Experiment, name: str) -> Path:
    """``name`` beside the experiment file's folder, else the installed copy."""
    here = Path(exp.source).parent.parent / name
    return here if here.is_dir() else experiments_dir(None).parent / name


def _identifications(exp: Experiment) -> list[tuple[str, str, Any]]:
    """(folder, label, Identification) of the file's experiment and, if it is not the paper's, of the paper's step."""
    table = exp.plant_table
    ident = identification_from_toml(table, f"{exp.source}: [plant]", read_plant=plant_from_toml)
    if ident.experiment == "closed-loop":
        label = f"closed-loop ({table.get('method', 'indirect')})"
        slug = f"closed-loop-{table.get('method', 'indirect')}"
    else:
        label = slug = f"open-loop-{table.get('signal', 'step')}"
    out = [(slug, label, ident)]
    if ident.experiment != "open-loop":
        step = identification_from_toml({"type": "identified", "source": table["source"], **deploy.OPEN_LOOP_STEP},
                                        f"{exp.source}: [plant] (the paper's step)", read_plant=plant_from_toml)
        out.append(("open-loop-step", "open-loop step (the paper's)", step))
    return out


def _model_table(plant: Any) -> dict[str, Any]:
    return {"type": "tf", "name": plant.name, "num": [float(v) for v in plant.num],
            "den": [float(v) for v in plant.den], "input_unit": plant.input_unit, "output_unit": plant.output_unit}


def load_cached(directory: Path, model: Any) -> dict[str, ControllerConfig] | None:
    """The committed controllers of `directory` if they were tuned on exactly `model` with the full budget.

    Parameters
    ----------
    directory : Path
        A folder written by :func:`retune` (one ``<family>.toml`` per paper family).
    model : TransferFunction
        The model identified in this run.

    Returns
    -------
    dict or None
        Family -> configuration; None if a file is missing or records another model, budget or
        tuning set (then the run tunes).

    Examples
    --------
    >>> from pathlib import Path
    >>> from aiactl import TransferFunction
    >>> load_cached(Path("no-such-folder"), TransferFunction([1.0], [1.0, 1.0])) is None
    True
    """
    out: dict[str, ControllerConfig] = {}
    want = _model_table(model)
    for n in deploy.PAPER_FAMILIES:
        p = Path(directory) / f"{n}.toml"
        if not p.is_file():
            return None
        doc = read_toml(p)
        plant, tune = doc.get("plant", {}), doc.get("tune", {})
        if (plant.get("num") != want["num"] or plant.get("den") != want["den"]
                or tune.get("particles") != physics.BUDGET.n_particles
                or tune.get("iterations") != physics.BUDGET.n_iterations
                or tune.get("scenarios") != physics.TUNING_SPREAD.to_toml_table()):
            return None
        out[n] = controller_from_toml(doc["controller"], f"{p}: [controller]")
    return out


def retune(exp: Experiment, directory: str | Path | None = None,
           progress: Callable[[str, int, float], Any] | None = None) -> list[Path]:
    """Tune the paper families on each model of the setting (full budget) and write them for :func:`load_cached`.

    Parameters
    ----------
    exp : aiactl.experiment.Experiment
        The setting's experiment file.
    directory : path, optional
        Where to write (default ``experiments/identified-tuned`` beside the file's folder).
    progress : callable, optional
        ``progress(family, iteration, best_cost)``.

    Returns
    -------
    list of Path
        The files written.

    Examples
    --------
    ``python tools/closed_loop_ident_study.py --tune`` calls it (about 60 s of CPU).
    """
    base = Path(directory) if directory is not None else Path(exp.source).parent.parent / TUNED_DIR
    plant = plant_from_toml(exp.plant_table["source"], f"{exp.source}: [plant] source")
    paths = []
    for slug, _, ident in _identifications(exp):
        scen = deploy.on_model(ident.plant, physics.TUNING_SPREAD.draw(plant))
        tuned = physics.tune_all(deploy.PAPER_FAMILIES, plant=plant, scenarios=scen, progress=progress)
        for n, r in tuned.items():
            paths.append(physics.write_tuned(base / slug, n, r, plant_table=_model_table(ident.plant),
                                             retune=RETUNE, reference=MODEL_STEP))
    return paths


def _which_works(a: deploy.Deployment, b: deploy.Deployment) -> list[str]:
    """Per family: is the controller tuned on `a`'s model better on the plant than the one tuned on `b`'s?"""
    names = [n for n in a.on_plant.names if n in b.on_plant.names]
    merged = StudyResult(tuple(f"{k}:{n}" for k in "ab" for n in names),
                         {f"{k}:{n}": d.on_plant.per_run[n] for k, d in (("a", a), ("b", b)) for n in names},
                         {f"{k}:{n}": d.on_plant.stats[n] for k, d in (("a", a), ("b", b)) for n in names},
                         a.on_plant.scenarios, a.on_plant.t_travel)
    return [f"{physics.LABELS[n]}: tuned on the {a.label} model beats tuned on the {b.label} model, on the plant; "
            f"steady error: {physics.compare(merged, f'a:{n}', f'b:{n}', 'hunt_mean_abs_e')}; hunting: "
            f"{physics.compare(merged, f'a:{n}', f'b:{n}', 'hunt_pp')}; ITAE: "
            f"{physics.compare(merged, f'a:{n}', f'b:{n}', 'itae')}" for n in names]


def identified_blocks(exp: Experiment, *, quick: bool = False,
                      stage: Callable[[str], None] | None = None) -> tuple[list[Any], str, dict[str, Any]]:
    """Report blocks, terminal text and JSON of the identified setting's deployment.

    Parameters
    ----------
    exp : aiactl.experiment.Experiment
        The setting's experiment file (its ``[plant]`` is ``type = "identified"`` on the pneumatic plant).
    quick : bool
        A smoke run: 3 particles x 1 iteration on 4 tuning scenarios, 6 held-out scenarios of 4 s.
    stage : callable, optional
        Called with the name of each long step before it starts.

    Returns
    -------
    tuple
        ``(blocks, text, json)``; a plant that is not identified from the pneumatic plant gives one
        paragraph saying so.

    Examples
    --------
    >>> from aiactl.experiment import experiments_dir, load_experiment
    >>> exp = load_experiment(experiments_dir() / "table1-identified.toml")
    >>> blocks, text, js = identified_blocks(exp, quick=True)      # doctest: +SKIP
    >>> js["experiment"]                                            # doctest: +SKIP
    'closed-loop'
    """
    stage = stage or (lambda s: None)
    table = exp.plant_table
    src = table.get("source") if table.get("type") == "identified" else None
    plant = plant_from_toml(src, f"{exp.source}: [plant] source") if isinstance(src, dict) else None
    if not isinstance(plant, PneumaticPlant):
        note = ("The deployment (tune on the identified model, run on the physics plant) needs a model "
                "identified from the pneumatic plant; this file's [plant] is not one.")
        return [Heading(2, "Identified setting: deployment"), Para(note)], note, {"note": note}
    options = QUICK_BUDGET if quick else physics.BUDGET
    tuning = replace(physics.TUNING_SPREAD, n=4) if quick else physics.TUNING_SPREAD
    heldout = replace(physics.HELDOUT_SPREAD, n=6) if quick else physics.HELDOUT_SPREAD
    kw: dict[str, Any] = dict(options=options, tuning=tuning, heldout=heldout,
                              tune_t_end=2.0 if quick else physics.TUNE_T_END, t_end=4.0 if quick else physics.EVAL_T_END)
    deps, cached = [], []
    for slug, label, ident in _identifications(exp):
        configs = load_cached(_study_dir(exp, TUNED_DIR) / slug, ident.plant)
        cached.append(configs is not None)
        stage(f"identified: {'evaluating the committed controllers tuned' if configs else 'tuning'} on the {label} "
              "model, on the physics plant")
        # committed controllers were tuned on the full tuning set: the held-out set is checked against that one
        deps.append(deploy.deploy(ident, plant, label=label, configs=configs,
                                  **{**kw, "tuning": physics.TUNING_SPREAD} if configs else kw))
    ident = deps[0].identification
    on_plant = {n: c for n, c in physics.load_tuned(_study_dir(exp, "physics-tuned")).items()
                if n in deploy.PAPER_FAMILIES}
    reference = physics.study(on_plant, deps[0].on_plant.scenarios, t_end=kw["t_end"])
    main = deps[0]
    full = f"{physics.BUDGET.n_particles} particles x {physics.BUDGET.n_iterations} iterations, seed 1"
    tuned_how = (f"{full}; the committed controllers of experiments/{TUNED_DIR}/, tuned on exactly this model "
                 f"(checked), re-tune: {RETUNE}" if all(cached) else
                 f"{options.n_particles} particles x {options.n_iterations} iterations, seed 1, in this run")
    setup = (f"Setting identified: the model of its Table 1 was identified from the physics plant by the "
             f"{ident.experiment} experiment ({ident.description}; record: {ident.record}), "
             f"G(s) = {ident.plant} (poles {', '.join(f'{complex(p).real:.4g}' for p in ident.plant.poles())}), "
             f"fit {ident.model.fit_est:.2f} % estimation / {ident.model.fit_val:.2f} % validation. Each paper "
             f"controller was tuned on that model by the physics-tuned setting's robust PSO ({tuned_how}, "
             f"the same search spaces, cost and safeguards) "
             f"on the {physics.TUNING_SPREAD.n if all(cached) else tuning.n} tuning scenarios (seed {tuning.seed}) "
             "moved to the model (the same steps and "
             f"encoder, from rest; a linear model has no mass, supply or friction to spread), then run on the physics "
             f"plant with valve limits and the encoder on {heldout.n} held-out scenarios (seed {heldout.seed}), "
             f"{kw['t_end']:g} s runs, figures over the last 3 s; medians / 95th percentiles.")
    js: dict[str, Any] = {"experiment": ident.experiment, "setup": setup, "deployments": {}}
    blocks: list[Any] = [Heading(2, "Identified setting: tune on the identified model, deploy on the physics plant"),
                         Para(setup)]
    text = [f"== identified: deployment ({ident.experiment} experiment) ==", setup]
    for d in deps:
        tab = physics.format_table(d.on_plant)
        tuned = "; ".join(f"{physics.LABELS[n]}: " + ", ".join(f"{k} {getattr(c, k):.4g}" for k in _fields(n))
                          for n, c in d.configs.items())
        blocks += [Para(f"Tuned on the {d.label} model ({d.identification.description}), on the physics plant:"),
                   Code(tab), Para(f"Tuned fields: {tuned}.")]
        text += ["", f"tuned on the {d.label} model, on the physics plant:", tab]
        js["deployments"][d.label] = {
            "identification": d.identification.description, "record": d.identification.record,
            "model": str(d.identification.plant), "fit_est": d.identification.model.fit_est,
            "tuned": {n: c.to_toml_table() for n, c in d.configs.items()},
            "on_model": {n: d.on_model.stats[n] for n in d.on_model.names},
            "on_plant": {n: d.on_plant.stats[n] for n in d.on_plant.names}}
    surv = deploy.survival_table(deps, reference)
    verdicts = deploy.claims(main.on_plant)
    works = _which_works(deps[0], deps[1]) if len(deps) > 1 else []
    blocks += [Para("How much of the model-based performance survives: each controller on the model it was tuned "
                    "on and on the physics plant (the same held-out steps), beside the same family tuned on the "
                    "physics plant itself (experiments/physics-tuned/):"), Code(surv),
               Para(f"The paper's claims in this setting (controllers tuned on the {main.label} model, on the "
                    "physics plant):"), Bullets(tuple(verdicts))]
    if works:
        blocks += [Para("Which identification experiment works:"), Bullets(tuple(works))]
    text += ["", "model -> plant:", surv, "", *("- " + v for v in verdicts), *(["", "which experiment works:"] +
                                                                              ["- " + w for w in works] if works else [])]
    js.update({"survival": surv, "verdicts": verdicts, "which_works": works,
               "tuned_on_plant": {n: reference.stats[n] for n in reference.names}})
    return blocks, "\n".join(text), js
