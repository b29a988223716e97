"""The C generator of the native edition (fmu_src.packaging.native.translate / .generate).

Oracles: the Python model itself, bit for bit (the generator keeps its order
of operations; built with ``-ffp-contract=off`` the C must give the same
doubles), and the generator's own contract: a construct it does not
translate is an error naming the file and line.
"""

from __future__ import annotations

import ctypes
import math
import random
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
from furuta_model import PendulumParameters, advance, dynamics, parameter_names, substep_count

from fmu_src.packaging.native.generate import BUILTINS, generate
from fmu_src.packaging.native.translate import (
    DOUBLE,
    Source,
    TranslationError,
    Tuple,
    c_double,
    translate,
)

ROOT = Path(__file__).resolve().parents[2]
FRAMEWORK = ROOT / "fmu_src" / "embedded" / "furuta_fmi" / "native"
SEED = 20261217
N_RANDOM = 3000


def _module(tmp_path, name: str, code: str) -> str:
    """A module ``name`` of ``code`` in ``tmp_path``, importable."""
    (tmp_path / f"{name}.py").write_text(textwrap.dedent(code))
    if str(tmp_path) not in sys.path:
        sys.path.insert(0, str(tmp_path))
    return name


@pytest.mark.parametrize(
    "case, body, construct",
    [
        (i, *c)
        for i, c in enumerate(
            [
                ("return x ** x", "the operator Pow other than to an integer constant"),
                ("return sum((x, x))", "sum() (Python 3.12 sums floats compensated"),
                ("for a in x:\n        x = a\n    return x", "iterating over other than tuples"),
                ("while x > 0.0:\n        x = x - 1.0\n    return x", "the statement While"),
                ("return [x, x]", "the expression List"),
                ("return 0.0 < x < 1.0", "a chained comparison"),
                ("return x.real", "an attribute other than a field of the parameters"),
                ("return undefined_name", "the name undefined_name"),
            ]
        )
    ],
)
def test_an_unsupported_construct_names_its_file_and_line(tmp_path, case, body, construct):
    name = _module(tmp_path, f"unsupported_{case}", f'def f(x):\n    """doc"""\n    {body}\n')
    with pytest.raises(TranslationError) as err:
        translate(Source.of_modules(name), [("f", [DOUBLE])], "m_", "P")
    message = str(err.value)
    assert f"{name}.py:3: {construct}" in message and "is not supported" in message


@pytest.mark.parametrize(
    "case, body, construct",
    [
        (i, *c)
        for i, c in enumerate(
            [
                (
                    "return tuple(a * b for a, b in zip(A, B))",
                    "zip() of tuples of different lengths [1, 2]",
                ),
                (
                    "return tuple(a for a in A if a > x)",
                    "a comprehension other than one `for` without `if`",
                ),
                ("return tuple(a for a, b in zip(A))", "unpacking other than 1 names from zip()"),
                ("return INTS[0]", "the constant INTS (a tuple other than of floats)"),
                ("return [a for a in A]", "the expression ListComp"),
                ("return tuple([a for a in A], A)", "tuple() of other than one comprehension"),
            ]
        )
    ],
)
def test_an_unsupported_iteration_names_its_file_and_line(tmp_path, case, body, construct):
    """The tuples of the RBF units: what the translator refuses of iteration and constants."""
    name = _module(
        tmp_path,
        f"iteration_{case}",
        f"A = (1.0, 2.0)\nB = (3.0,)\nINTS = (1, 2)\n\n\ndef f(x):\n    {body}\n",
    )
    with pytest.raises(TranslationError) as err:
        translate(Source.of_modules(name), [("f", [DOUBLE])], "m_", "P")
    message = str(err.value)
    assert f"{name}.py:7: {construct}" in message and "is not supported" in message


#: Every construct the controller's law needs, in one module: comprehensions over zip of
#: tuples, a for loop over zip, module tuple constants, ** 2, exp, tuple concatenation.
ITERATION_MODULE = """\
from math import exp

FRACTIONS = (-1 / 4, -1 / 20, 0.0, 1 / 40, 1 / 3)
WIDTHS = (1 / 2, 1 / 5, 1 / 15, 1 / 5, 1 / 2)


def scaled(k):
    return tuple(k * f for f in FRACTIONS)


def gauss(s, centres, widths):
    return tuple([exp(-0.5 * ((s - c) / w) ** 2) for c, w in zip(centres, widths)])


def dot(a, b):
    total = 0.0
    for u, v in zip(a, b):
        total = total + u * v
    return total


def all_of(s, k, weights):
    psi = gauss(s, scaled(k), WIDTHS)
    return (dot(weights, psi), s) + psi
"""


def test_the_translated_iteration_equals_the_python_bit_for_bit(tmp_path):
    name = _module(tmp_path, "iteration_ok", ITERATION_MODULE)
    module = __import__(name)
    _, code = translate(
        Source.of_modules(name), [("all_of", [DOUBLE, DOUBLE, Tuple(5)])], "m_", "P"
    )
    helpers = "\n".join(c for n, c in BUILTINS.items() if f"{n}(" in code)
    (tmp_path / "it.c").write_text(
        "#include <math.h>\n#include <string.h>\nstruct P;\n"
        + helpers
        + "\n"
        + code.replace("static void m_all_of", "void m_all_of")
    )
    lib = tmp_path / "libit.so"
    subprocess.run(
        [
            "gcc",
            "-std=c99",
            "-O2",
            "-ffp-contract=off",
            "-Wall",
            "-Wextra",
            "-Werror",
            "-Wno-unused-function",
            "-shared",
            "-fPIC",
            str(tmp_path / "it.c"),
            "-o",
            str(lib),
            "-lm",
        ],
        check=True,
    )
    fn = ctypes.CDLL(str(lib)).m_all_of
    fn.argtypes = [ctypes.c_double, ctypes.c_double, ctypes.c_double * 5, ctypes.c_double * 7]
    rng = random.Random(SEED)
    for _ in range(N_RANDOM):
        s, k = rng.uniform(-2.0, 2.0), rng.uniform(0.01, 3.0)
        weights = tuple(rng.uniform(-5.0, 5.0) for _ in range(5))
        out = (ctypes.c_double * 7)()
        fn(s, k, (ctypes.c_double * 5)(*weights), out)
        assert tuple(out) == module.all_of(s, k, weights)


def test_a_raise_is_allowed_only_where_a_count_is_returned(tmp_path):
    name = _module(
        tmp_path,
        "raises_in_float",
        """\
        def f(x):
            if x > 1.0:
                raise ValueError("too big")
            return x
        """,
    )
    with pytest.raises(TranslationError, match=r"raises_in_float\.py:3: raise in a function"):
        translate(Source.of_modules(name), [("f", [DOUBLE])], "m_", "P")


def test_literals_read_back_as_the_same_double():
    rng = random.Random(SEED)
    values = [0.1, 1e-9, 2.0, -0.0, 1e300, 5e-324, 0.005, 9.81] + [
        rng.uniform(-1, 1) * 10 ** rng.randint(-300, 300) for _ in range(200)
    ]
    for v in values:
        text = c_double(v).strip("()")
        assert float(text) == v and repr(float(text)) == repr(v)


def test_the_generated_tables_are_the_models():
    files = generate("FurutaPendulum")
    c = files["model.c"]
    for name in parameter_names():
        assert f'"{name}"' in c
    assert "#define MODEL_N_STATES 4" in files["model_config.h"]
    # the translation keeps Python's grouping: (-2.0) * m2l2 * l2 ... left to right
    assert "((((((((-2.0) * m2l2) * p->l2) * s2) * c2) * w1) * w2)" in c


@pytest.fixture(scope="module")
def physics(tmp_path_factory):
    """The generated model.c (with pyrepr.c, which its messages use) compiled with gcc -O2
    -ffp-contract=off into a ctypes library."""
    folder = tmp_path_factory.mktemp("generated")
    for name, text in generate("FurutaPendulum").items():
        (folder / name).write_text(text)
    lib = folder / "libmodel.so"
    subprocess.run(
        [
            "gcc",
            "-std=c99",
            "-O2",
            "-ffp-contract=off",
            "-Wall",
            "-Wextra",
            "-Werror",
            "-shared",
            "-fPIC",
            "-I",
            str(folder),
            "-I",
            str(FRAMEWORK),
            str(folder / "model.c"),
            str(FRAMEWORK / "pyrepr.c"),
            "-o",
            str(lib),
            "-lm",
        ],
        check=True,
    )
    return ctypes.CDLL(str(lib))


class _Params(ctypes.Structure):
    _fields_ = [(name, ctypes.c_double) for name in parameter_names()]


def _random_case(rng):
    p = PendulumParameters(
        m2=rng.uniform(0.05, 2.0),
        l1=rng.uniform(0.01, 0.3),
        l2=rng.uniform(0.05, 0.6),
        I1=rng.uniform(1e-4, 1e-2),
        I2=rng.uniform(1e-4, 1e-2),
        c1=rng.uniform(0.0, 0.02),
        c2=rng.uniform(0.0, 0.02),
        g=rng.uniform(1.0, 20.0),
        # half the cases with a binding limit and friction (their branches)
        tau_max=rng.choice([math.inf, rng.uniform(0.05, 1.0)]),
        fc1=rng.choice([0.0, rng.uniform(0.0, 0.02)]),
        fc2=rng.choice([0.0, rng.uniform(0.0, 0.02)]),
        omega_c=rng.uniform(0.005, 0.1),
    )
    x = tuple(rng.uniform(-4.0, 4.0) for _ in range(4))
    return p, x, rng.uniform(-2.0, 2.0), rng.choice([0.001, 0.005, 0.01, 0.0123, 0.035, 0.1])


def test_the_generated_physics_equals_the_python_bit_for_bit(physics):
    rng = random.Random(SEED)
    D4, D1 = ctypes.c_double * 4, ctypes.c_double * 1
    for _ in range(N_RANDOM):
        p, x, tau, h = _random_case(rng)
        cp = _Params(*(getattr(p, n) for n in parameter_names()))
        out, dx = D4(), D4()
        physics.model_advance(D4(*x), D1(tau), ctypes.byref(cp), ctypes.c_double(h), out)
        physics.model_derivatives(D4(*x), D1(tau), ctypes.byref(cp), dx)
        assert tuple(out) == advance(x, tau, p, h)
        assert tuple(dx) == dynamics(x, tau, p)


def test_the_generated_substep_rule_is_the_pythons(physics):
    physics.model_substep_count.restype = ctypes.c_longlong
    physics.model_substep_count.argtypes = [ctypes.c_double]
    for step in (0.005, 0.01, 0.035, 0.0050000001, 1e-6, 12.3, 0.7 * 3):
        assert physics.model_substep_count(step) == substep_count(step)
    for bad in (0.0, -1.0, float("inf"), float("nan")):
        assert physics.model_substep_count(bad) == -1  # Python raises ValueError


def test_the_entry_points_are_typed_as_the_framework_calls_them():
    source = Source.of_modules("furuta_model.dynamics", "furuta_model.integrator")
    fns, _ = translate(source, [("dynamics", [Tuple(4), DOUBLE, "params"])], "f_", "P")
    assert fns[0].result == Tuple(4)
