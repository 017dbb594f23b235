"""What the first call of a process costs: no C parser, no SciPy, the same numbers.

- The core is loaded through cffi's out-of-line module built with the package, whose type
  layouts are those of the cdef parsed by cffi itself (sizes and field offsets of every struct).
- A fresh process simulating linear plants imports neither scipy.linalg nor pycparser.
- The package's matrix exponential (the plants' ZOH) agrees with SciPy's to a few units of
  the last place on well-scaled matrices, and is exact where the answer is known.
"""

from __future__ import annotations

import math
import re
import subprocess
import sys
from pathlib import Path

import cffi
import numpy as np
import pytest
import scipy.linalg

from aiactl import TransferFunction, ipa_paper
from aiactl._core import load
from aiactl.plants import _expm


@pytest.mark.parametrize("precision", ["double", "float"])
def test_the_out_of_line_module_has_the_layouts_of_the_cdef(precision):
    core = load(precision)  # type: ignore[arg-type]
    assert not isinstance(core.ffi, cffi.FFI)  # the precompiled module, not a parsed cdef
    cdef = (Path(core.path).parent / f"_cdef_{precision}.h").read_text()
    ref = cffi.FFI()
    ref.cdef(cdef)
    names = sorted(set(re.findall(r"}\s*(aia_\w+)\s*;", cdef)))
    assert len(names) > 10
    for name in names:
        a, b = core.ffi.typeof(name), ref.typeof(name)
        assert core.ffi.sizeof(a) == ref.sizeof(b), name
        if a.kind == "struct":
            assert [(f, core.ffi.offsetof(name, f)) for f, _ in a.fields] == \
                   [(f, ref.offsetof(name, f)) for f, _ in b.fields], name


def test_a_fresh_process_simulates_without_scipy_or_a_c_parser():
    code = ("import sys\n"
            "from aiactl import PI, NonlinearAIA, Step, ipa_paper, simulate, simulate_batch\n"
            "r = simulate(ipa_paper(), PI(kp=27, ki=3.5), 100.0, t_end=0.5)\n"
            "b = simulate_batch(ipa_paper(), NonlinearAIA(kp=27, ki=3.5, k_n=0.02, e_max=50, reading='signal'),\n"
            "                   [Step(final=10.0 * i) for i in range(1, 40)], 0.5, workers=2)\n"
            "assert r.summary['iae'] > 0 and b.summary['iae'].size == 39\n"
            "print(sorted(m for m in sys.modules if m.startswith(('scipy', 'pycparser'))))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]", out.stdout


def test_expm_is_exact_where_the_answer_is_known():
    assert _expm(np.zeros((3, 3))).tolist() == np.eye(3).tolist()
    assert _expm(np.array([[0.3]]))[0, 0] == math.exp(0.3)
    # a nilpotent augmented matrix (integrator): exp = I + M exactly
    M = np.array([[0.0, 1e-3], [0.0, 0.0]])
    assert _expm(M).tolist() == [[1.0, 1e-3], [0.0, 1.0]]
    # a first-order lag: ZOH pole exp(-a h) and gain (1 - exp(-a h)) / a within an ulp or two
    a, h = 3.0, 1e-3
    E = _expm(np.array([[-a * h, h], [0.0, 0.0]]))
    assert E[0, 0] == pytest.approx(math.exp(-a * h), rel=4e-16)
    assert E[0, 1] == pytest.approx(-math.expm1(-a * h) / a, rel=4e-16)


def test_expm_agrees_with_scipy_on_the_augmented_matrices_of_plants():
    rng = np.random.default_rng(11)
    worst = 0.0
    plants = [ipa_paper(), TransferFunction([2.0], [1.0, 3.0]), TransferFunction([1.0, 5.0], [1.0, 4.0, 20.0, 9.0])]
    cases = [(p.as_state_space(), h) for p in plants for h in (1e-4, 1e-3, 2.5e-3, 1e-2, 0.1)]
    for _ in range(300):  # random stable plants, orders 1..6, poles 0.1..300 rad/s, steps 0.1 ms..50 ms
        n = int(rng.integers(1, 7))
        den = np.real(np.poly(-10 ** rng.uniform(-1, 2.5, n)))
        cases.append((TransferFunction([float(den[-1])], den.tolist()).as_state_space(), 10 ** rng.uniform(-4, -1.3)))
    for ss, h in cases:
        A, B = np.array(ss.A, dtype=float), np.array(ss.B, dtype=float)
        n = A.shape[0]
        M = np.zeros((n + 1, n + 1))
        M[:n, :n], M[:n, n] = A * h, B * h
        want, got = scipy.linalg.expm(M), _expm(M)
        err = float(np.max(np.abs(got - want)) / np.max(np.abs(want)))
        worst = max(worst, err)
    assert worst < 1e-12, worst


def test_a_particle_of_the_tuner_is_the_configuration_dataclasses_replace_gives():
    import dataclasses

    from aiactl import AIA, PID, NonlinearAIA
    from aiactl.errors import ConfigError
    from aiactl.tune import SearchSpace

    core = load("double")
    cases = [(PID(kp=10.0, ki=2.0, kd=0.1, u_min=-100.0, u_max=100.0), ["kp=0:200", "ki=0:50", "kd=0:10"]),
             (AIA(eta=0.5), ["eta=1e-4:10:log"]),
             (NonlinearAIA(kp=27.0, ki=3.5, k_n=0.02, e_max=50.0, reading="signal"), ["kp=1:100", "k_n=0.001:0.1"])]
    rng = np.random.default_rng(5)
    for base, specs in cases:
        space = SearchSpace.from_strings(specs)
        for _ in range(20):
            x = space.lower + rng.random(space.n_dims) * (space.upper - space.lower)
            got = space.apply(base, x)
            want = dataclasses.replace(base, **dict(zip(space.names, map(float, x))))
            assert got == want and type(got) is type(want)
            for dt in (1e-3, 1e-2):
                assert bytes(core.ffi.buffer(got.c_config(dt))) == bytes(core.ffi.buffer(want.c_config(dt)))
            again = space.apply(got, x[::-1] if space.n_dims > 1 else x)  # a copy of a copy
            assert again == dataclasses.replace(got, **dict(zip(space.names, map(float, x[::-1] if space.n_dims > 1
                                                                                 else x))))
    # a value the checks refuse: the error of dataclasses.replace
    base = AIA(eta=0.5)
    with pytest.raises(ConfigError) as fast:
        base._replaced({"eta": -1.0})
    with pytest.raises(ConfigError) as slow:
        dataclasses.replace(base, eta=-1.0)
    assert str(fast.value) == str(slow.value)
