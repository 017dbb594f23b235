"""The schema comes from C: fields, enums, flags, defaults and checks of the Python side.

Every test here compares the Python configuration classes with the C structs
as cffi sees them (``ffi.typeof(...).fields``), so a field added on one side
only, a hand-typed enum value or a Python-only range rule fails.
"""

from __future__ import annotations

import dataclasses
import math

import pytest

from aiactl import AIA, PI, PID, NonlinearAIA, controller_from_toml
from aiactl import controllers as C
from aiactl._core import load
from aiactl.errors import ConfigError
from aiactl.embedded.export import ENUM_NAMES
from aiactl.pneumatic_params import C_FIELDS, FIELD_DOCS, PneumaticParams, presets
from aiactl.simulate import FLAGS

CLASSES = (PI, PID, AIA, NonlinearAIA)


@pytest.fixture(scope="module", params=["double", "float"])
def core(request):
    return load(request.param)


def _c_fields(core, struct: str) -> list[str]:
    return [name for name, _ in core.ffi.typeof(struct).fields]


def _py_fields(cls: type) -> set[str]:
    return {f.name for f in dataclasses.fields(cls)}


def test_every_c_controller_field_has_a_python_counterpart(core):
    py = set().union(*(_py_fields(c) for c in CLASSES))
    mapped = {C.C_FIELD.get(n, n) for n in py} - {None}
    missing = [f for f in _c_fields(core, "aia_ctrl_config") if f not in mapped and f not in C.C_ONLY]
    assert not missing, f"C fields of aia_ctrl_config without a Python field: {missing}"


def test_every_python_controller_field_has_a_c_counterpart(core):
    c_fields = set(_c_fields(core, "aia_ctrl_config"))
    for cls in CLASSES:
        for name in _py_fields(cls):
            c_name = C.C_FIELD.get(name, name)
            assert c_name is None or c_name in c_fields, f"{cls.__name__}.{name} has no C field"
    # the table names only real fields on both sides
    py = set().union(*(_py_fields(c) for c in CLASSES))
    assert set(C.C_FIELD) <= py and set(C.C_ONLY) <= c_fields
    assert {c for c in C.C_FIELD.values() if c is not None} <= c_fields


def test_c_field_table_matches_the_struct(core):
    names, etype = core.ffi.new("const char **"), core.ffi.new("const char **")
    table = []
    for i in range(core.lib.AIA_CTRL_N_FIELDS):
        assert core.lib.aia_ctrl_config_field(i, names, etype) == 0
        table.append(core.ffi.string(names[0]).decode())
    assert table == _c_fields(core, "aia_ctrl_config")
    assert core.lib.aia_ctrl_config_field(len(table), names, etype) == core.lib.AIA_ERR_FIELD_INDEX


def test_every_pneumatic_field_has_a_python_counterpart_and_back(core):
    c = _c_fields(core, "aia_pneu_params")
    py = [f.name for f in dataclasses.fields(PneumaticParams)]
    assert py == c == list(C_FIELDS)
    assert set(FIELD_DOCS) == set(c)
    assert core.lib.AIA_PNEU_N_PARAMS == len(c)


def test_enum_and_flag_values_are_the_c_constants():
    lib = load().lib
    assert C._CHOICES["antiwindup"] == {"none": lib.AIA_AW_NONE, "conditional": lib.AIA_AW_CONDITIONAL,
                                        "backcalc": lib.AIA_AW_BACKCALC}
    assert C._CHOICES["clip"] == {"emax": lib.AIA_CLIP_EMAX, "sqrt_emax": lib.AIA_CLIP_SQRT_EMAX}
    assert C._CHOICES["derivative"] == {"measurement": lib.AIA_DERIV_MEASUREMENT, "error": lib.AIA_DERIV_ERROR}
    assert C._CHOICES["reading"] == {"signal": lib.AIA_READING_SIGNAL, "branch": lib.AIA_READING_BRANCH}
    assert C._CHOICES["fault_policy"] == {"hold": lib.AIA_FAULT_HOLD, "safe": lib.AIA_FAULT_SAFE}
    assert ENUM_NAMES["antiwindup"][lib.AIA_AW_BACKCALC] == "AIA_AW_BACKCALC"
    assert set(ENUM_NAMES) == {"deriv", "adapt", "reading", "clip_rule", "antiwindup", "fault_policy"}
    assert FLAGS["sat_high"] == lib.AIA_FLAG_SAT_HIGH and FLAGS["band"] == lib.AIA_FLAG_BAND
    assert len(FLAGS) == len(load().ffi.typeof("aia_flag").relements)
    assert sorted(FLAGS.values()) == [1 << i for i in range(len(FLAGS))]


@pytest.mark.parametrize("cls,preset", [(PI, "PI"), (PID, "PID"), (AIA, "AIA"), (NonlinearAIA, "NONLINEAR_AIA")])
def test_class_defaults_fill_exactly_the_c_preset(core, cls, preset):
    """``Cls()`` gives the C struct of ``aia_ctrl_config_preset`` (dt aside): every field, bit for bit."""
    want = core.ffi.new("aia_ctrl_config *")
    assert core.lib.aia_ctrl_config_preset(want, getattr(core.lib, f"AIA_CTRL_PRESET_{preset}")) == 0
    got = cls().c_config(float(want.dt), core)
    for name in _c_fields(core, "aia_ctrl_config"):
        a, b = getattr(got, name), getattr(want, name)
        assert a == b or (math.isnan(a) and math.isnan(b)), (name, a, b)


def test_pi_default_is_the_papers_pi_and_the_c_default():
    core = load()
    d = core.ffi.new("aia_ctrl_config *")
    core.lib.aia_ctrl_config_default(d)
    assert (PI().kp, PI().ki) == (d.kp, d.ki) == (27.0, 3.5)
    assert (NonlinearAIA().k_n, NonlinearAIA().e_max) == (0.02, 50.0)  # the reproduction's values


def test_pneumatic_defaults_and_presets_are_the_c_ones(core):
    prm = core.ffi.new("aia_pneu_params *")
    for name, value in (("default", core.lib.AIA_PNEU_PRESET_DEFAULT), ("light", core.lib.AIA_PNEU_PRESET_LIGHT),
                        ("heavy", core.lib.AIA_PNEU_PRESET_HEAVY)):
        core.lib.aia_pneu_params_preset(prm, value)
        p = presets()[name]
        for f in C_FIELDS:
            assert getattr(p, f) == getattr(prm, f) or core.precision == "float", (name, f)
    assert PneumaticParams() == presets()["default"]


# ---------------------------------------------------------------- checks are C's

@pytest.mark.parametrize("kwargs,field", [
    ({"slew_rate": 0.0}, "slew_rate"), ({"aw_tt": -1.0}, "aw_tt"), ({"u_min": 5.0, "u_max": 5.0}, "u_max"),
    ({"i_term_max": -2.0}, "i_term_max"), ({"r_rate": 0.0}, "r_rate"), ({"band": -0.1}, "band"),
    ({"u_dz": math.inf}, "u_dz"), ({"kp": math.inf}, "kp"),
    ({"fault_policy": "safe", "u_safe": 5.0, "u_max": 1.0}, "u_safe"),
])
def test_controller_range_errors_come_from_c_and_name_the_field(kwargs, field):
    with pytest.raises(ConfigError, match=rf"^{field} = .* rejected by the C core: ") as exc:
        PI(**kwargs)
    core = load()
    # the message is the rule aia_ctrl_config_explain states for the same configuration
    cfg = core.ffi.new("aia_ctrl_config *")
    core.lib.aia_ctrl_config_default(cfg)
    for k, v in kwargs.items():
        setattr(cfg, k, C._C_ENUMS[k][v] if k in C._C_ENUMS else v)
    bad, why = core.ffi.new("const char **"), core.ffi.new("const char **")
    assert core.lib.aia_ctrl_config_explain(cfg, bad, why) == core.lib.aia_ctrl_config_validate(cfg) < 0
    assert core.ffi.string(bad[0]).decode() == field
    assert str(exc.value).endswith(f"{field} {core.ffi.string(why[0]).decode()}")


def test_python_names_are_reported_for_renamed_c_fields():
    with pytest.raises(ConfigError, match=r"^d_filter_n = 2\.0 is rejected"):
        PID(kd=0.1, d_filter_tau=0.01, d_filter_n=2.0)
    with pytest.raises(ConfigError, match=r"^kp_max = 10\.0 .*kp_min <= kp <= kp_max"):
        AIA(kp=27.0, kp_max=10.0)
    with pytest.raises(ConfigError, match=r"^e_max = 0\.0 "):
        NonlinearAIA(e_max=0.0)
    # a PI-structure adaptive controller is checked with the PID-only fields it was given too
    with pytest.raises(ConfigError, match=r"^d_filter_tau = -1\.0 "):
        AIA(d_filter_tau=-1.0)


def test_dt_is_checked_by_c_in_c_config():
    with pytest.raises(ConfigError, match=r"^dt = .*rejected by the C core"):
        PI().c_config(0.0)


def test_toml_errors_name_the_source_and_the_field():
    with pytest.raises(ConfigError, match=r"^rig\.toml: \[controller\]: slew_rate = 0\.0 is rejected"):
        controller_from_toml({"type": "pi", "slew_rate": 0.0}, "rig.toml: [controller]")


@pytest.mark.parametrize("field,value,named,why", [
    ("p_supply", 90000.0, "p_supply", "must exceed p_atm"), ("mass", -1.0, "mass", r"accepted range \[1e-06, 1e\+06\]"),
    ("rod", 0.03, "rod", "rod < bore"),
    ("dt_int", 0.005, "mass", "RK4"),  # a stability limit names the field whose term dominates
])
def test_pneumatic_errors_come_from_c(field, value, named, why):
    with pytest.raises(ConfigError, match=rf"^{named}: .*{why}"):
        PneumaticParams(**{field: value})


# ---- the field documentation lives once, in the C X-macro (D("...") of AIA_CTRL_CONFIG_FIELDS_DOC)

def _tool(name: str):
    import importlib.util
    from pathlib import Path
    spec = importlib.util.spec_from_file_location(name, Path(__file__).resolve().parents[1] / "tools" / f"{name}.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_field_docs_come_from_the_c_x_macro():
    from aiactl._schema import ctrl_field_docs, ctrl_fields
    docs = ctrl_field_docs()
    assert list(docs) == list(ctrl_fields())
    # every Python field with a C counterpart shows the C text, and nothing else is documented
    for cls in CLASSES:
        for f in dataclasses.fields(cls):
            c_name = C.C_FIELD.get(f.name, f.name)
            if c_name is None:
                continue
            assert C._FIELD_DOCS[f.name] == docs[c_name], f.name
            assert " ".join(docs[c_name].split()[:3]) in " ".join((cls.__doc__ or "").split())
    # the one Python-only entry: structure (no C field)
    assert {k for k in C._FIELD_DOCS if C.C_FIELD.get(k, k) is None} == {"structure"}
    assert {C.C_FIELD.get(k, k) for k in C._FIELD_DOCS} - {None} == set(docs) - set(C.C_ONLY)


def test_docs_core_md_lists_every_field_with_its_c_doc(tmp_path):
    # the table is written from the X-macro on every docs build (docs/conf.py) into the file that
    # docs/core.md includes: one row per C field, in struct order, with its D("...") doc
    from pathlib import Path
    from aiactl._schema import ctrl_field_docs
    ROOT = Path(__file__).resolve().parents[1]
    field_table = _tool("field_table")
    core_md = (ROOT / "docs" / "core.md").read_text()
    assert "```{include} _generated/controller_fields.md" in core_md
    assert "field_table.write(" in (ROOT / "docs" / "conf.py").read_text()
    assert field_table.GENERATED == ROOT / "docs" / "_generated" / "controller_fields.md"
    rows = field_table.write(tmp_path / "t.md").read_text().splitlines()[2:]
    docs = ctrl_field_docs()
    assert [r.split("|")[1].strip().strip("`") for r in rows] == list(docs)
    assert all(docs[n].replace("|", "\\|") in r for n, r in zip(docs, rows))


def test_a_c_field_without_a_python_declaration_comes_from_the_schema():
    # a common C field that _Base does not declare becomes a field of every class, under its C
    # name, typed from the schema and with the C PI preset's default; a family's fields
    # (derivative, adaptation), the C-only fields and the renamed ones are never generated
    from aiactl import controllers as C
    ann: dict = {"kp": "float"}
    got = C._schema_fields(ann)
    assert got["cap_band"] == C._PI["cap_band"] and ann["cap_band"] == "float"
    assert got["antiwindup"] == "conditional" and ann["antiwindup"] == "str"
    assert not {"kp", "dt", "adapt", "deriv", "clip_rule", "eta", "kd", "reading", "k_n"} & set(got)
    # every common C field is a field of each class
    common = set(C.ctrl_fields()) - set(C.C_ONLY) - C._FAMILY_C_FIELDS
    for cls in (C.PI, C.PID, C.AIA, C.NonlinearAIA):
        assert common <= {C.C_FIELD.get(f.name, f.name) for f in dataclasses.fields(cls)}, cls


def test_pneumatic_parameter_docs_come_from_the_x_macro():
    # the D("unit; meaning") of each AIA_PNEU_PARAMS_FIELDS_DOC entry is FIELD_DOCS, in struct order
    from aiactl._schema import CORE, pneu_field_docs
    docs = pneu_field_docs()
    assert list(docs) == list(C_FIELDS) and FIELD_DOCS == docs
    assert all("; " in d and d.split("; ", 1)[1] for d in docs.values())
    assert docs["p_supply"].startswith("Pa abs; ")
    doc = CORE.ffi.new("const char **")
    assert CORE.lib.aia_pneu_param_doc(len(C_FIELDS), doc) == CORE.lib.AIA_ERR_FIELD_INDEX and doc[0] == CORE.ffi.NULL
    assert CORE.lib.aia_pneu_param_doc(0, CORE.ffi.NULL) == CORE.lib.AIA_ERR_NULL
    # and the docstring of PneumaticParams shows them
    assert "Supply pressure at the inlet valve" in (PneumaticParams.__doc__ or "")
