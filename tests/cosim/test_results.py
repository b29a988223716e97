"""Result CSVs: the fast writer gives the bytes of pandas' ``to_csv``, the reference.

The oracle is pandas itself (the writer of every result file before
:mod:`cosim.csv_format`): the quoted header, then ``DataFrame.to_csv(header=False,
index=False, na_rep="", lineterminator="\\n")``.  Values are chosen where a
formatter goes wrong: signed zero, subnormals, the ends of the range, the
switches between positional and exponent notation (1e-4, 1e-5, 1e16),
17-digit values, NaN and the infinities, integers beyond 2**53; then
millions of random doubles (random bit patterns and random magnitudes, fixed
seeds).
"""

from __future__ import annotations

import io
import math

import numpy as np
import pandas as pd
import pytest

from cosim import csv_format
from cosim.results import write_csv, write_rows

TRICKY = [
    0.0,
    -0.0,
    1e-300,
    -1e-300,
    5e-324,
    -5e-324,
    2.2250738585072014e-308,
    2.225073858507201e-308,
    1.7976931348623157e308,
    -1.7976931348623157e308,
    0.1,
    0.2,
    0.30000000000000004,
    1 / 3,
    2 / 3,
    0.6000000000000001,
    1e-4,
    0.00010000000000000002,
    9.999999999999999e-05,
    1e-5,
    -1e-5,
    1.2345e-5,
    -1.2345678901234567e-5,
    1.0000000000000002e-05,
    9.99999e-06,
    1e-6,
    1e-7,
    -1.5e-7,
    1.5e-10,
    10.00001,
    100.00001,
    -10.00001,
    0.5,
    1.0,
    -1.0,
    2.0,
    100.0,
    1e15,
    1e15 + 0.5,
    9999999999999998.0,
    1e16,
    -1e16,
    1e17,
    1.2345678901234568e17,
    9007199254740993.0,
    2.0**60,
    1e21,
    1e22,
    1e23,
    1e100,
    1e300,
    math.nan,
    math.inf,
    -math.inf,
]
INTS = [0, 1, -1, 2**53 + 1, 2**62, 2**63 - 1, -(2**63), 10**18, -(10**15)]


def pandas_bytes(frame: pd.DataFrame) -> bytes:
    """The reference: what the writer of the project's result files wrote before."""
    buffer = io.StringIO()
    buffer.write(",".join(f'"{c}"' for c in frame.columns) + "\n")
    frame.to_csv(buffer, header=False, index=False, na_rep="", lineterminator="\n")
    return buffer.getvalue().encode()


def frame_of(values, n_columns: int = 3) -> pd.DataFrame:
    """``values`` in every column position (shifted per column), float64."""
    v = list(values)
    cols = {f"c{j}": v[j:] + v[:j] for j in range(n_columns)}
    return pd.DataFrame(cols)


def test_tricky_values_as_pandas_writes_them(tmp_path):
    frame = frame_of(TRICKY)
    assert (frame.dtypes == "float64").all()
    write_csv(frame, tmp_path / "a.csv")
    write_rows(
        list(frame.itertuples(index=False, name=None)), list(frame.columns), tmp_path / "b.csv"
    )
    expected = pandas_bytes(frame)
    assert (tmp_path / "a.csv").read_bytes() == expected
    assert (tmp_path / "b.csv").read_bytes() == expected


@pytest.mark.parametrize("with_inf", [False, True])
def test_nan_and_infinities_across_chunk_boundaries(tmp_path, with_inf):
    """NaN is an empty field and inf is ``inf``, also in a later chunk of rows."""
    n = 2 * csv_format.CHUNK_ROWS + 5
    rows = [(k * 0.01, math.sin(k) * 1e-5, float(k)) for k in range(n)]
    rows[csv_format.CHUNK_ROWS + 3] = (math.nan, -0.0, math.inf if with_inf else 1e-7)
    rows[-1] = (1.0, math.nan, math.nan)
    write_rows(rows, ["a", "b", "c"], tmp_path / "r.csv")
    frame = pd.DataFrame(rows, columns=["a", "b", "c"])
    assert (tmp_path / "r.csv").read_bytes() == pandas_bytes(frame)


def test_int64_and_mixed_columns(tmp_path):
    frame = pd.DataFrame({"i": INTS, "x": TRICKY[: len(INTS)], "j": INTS[::-1]})
    assert list(frame.dtypes.astype(str)) == ["int64", "float64", "int64"]
    write_csv(frame, tmp_path / "m.csv")
    assert (tmp_path / "m.csv").read_bytes() == pandas_bytes(frame)


@pytest.mark.parametrize("odd", [3, True, np.float64(0.1), np.float32(0.1), None, "x"])
def test_rows_with_a_value_that_is_not_a_float_go_through_pandas(tmp_path, odd):
    """An int among floats is ``3.0`` in pandas' float64 column, not ``3``."""
    rows = [(0.5, 1e-5), (odd, 2.0), (0.25, math.nan)]
    write_rows(rows, ["a", "b"], tmp_path / "o.csv")
    assert (tmp_path / "o.csv").read_bytes() == pandas_bytes(pd.DataFrame(rows, columns=["a", "b"]))


@pytest.mark.parametrize(
    "column",
    [
        [True, False, True],
        ["a", "b,c", 'd"e'],
        np.array([0.1, 0.2, 0.3], dtype=np.float32),
        pd.array([1, None, 3], dtype="Int64"),
    ],
)
def test_other_column_types_are_written_by_pandas(tmp_path, column):
    frame = pd.DataFrame({"x": [0.1, -0.0, 1e-5], "y": column})
    write_csv(frame, tmp_path / "t.csv")
    assert (tmp_path / "t.csv").read_bytes() == pandas_bytes(frame)


def test_empty_tables_are_the_header_only(tmp_path):
    frame = pd.DataFrame({"a": pd.Series([], dtype="float64"), "b": pd.Series([], dtype="float64")})
    write_csv(frame, tmp_path / "e.csv")
    write_rows([], ["a", "b"], tmp_path / "r.csv")
    assert (tmp_path / "e.csv").read_bytes() == pandas_bytes(frame) == b'"a","b"\n'
    assert (tmp_path / "r.csv").read_bytes() == b'"a","b"\n'


def _random_doubles(seed: int, n: int) -> np.ndarray:
    """Random bit patterns (every exponent, subnormals, NaN payloads) and random
    magnitudes 1e-12 .. 1e20 (where this project's values lie)."""
    rng = np.random.default_rng(seed)
    bits = rng.integers(0, 2**64, size=n, dtype=np.uint64).view(np.float64)
    scaled = rng.normal(size=n) * 10.0 ** rng.integers(-12, 20, size=n)
    return np.concatenate([bits, scaled])


@pytest.mark.parametrize("seed", [1, 2])
def test_fast_formatting_equals_repr_on_random_doubles(seed):
    """2 x 2e6 doubles per seed: the fast way gives repr's bytes for every one."""
    values = _random_doubles(seed, 1_000_000).reshape(-1, 4)
    rows = list(map(tuple, values.tolist()))
    fast = "".join(csv_format.fast_body(rows, 4))
    assert fast == "".join(csv_format.reference_body(rows, 4))


def test_reference_formatting_equals_pandas_on_random_doubles():
    """repr, the definition of the fast way, is what pandas writes (numpy's shortest)."""
    frame = pd.DataFrame(_random_doubles(3, 100_000).reshape(-1, 5))
    rows = list(frame.itertuples(index=False, name=None))
    body = "".join(csv_format.reference_body(rows, 5)).encode()
    assert pandas_bytes(frame) == pandas_bytes(frame.iloc[:0]) + body


def test_closed_loop_result_file_equals_pandas(tmp_path):
    """A real run's CSV (outputs, torques, RBF terms down to 1e-6) as pandas writes it."""
    from cosim.api import simulate
    from cosim.config import make_scenario

    result = simulate(make_scenario("demo", t_end=3.0), backend="python")
    write_rows(result.rows, result.names, tmp_path / "run.csv")
    assert (tmp_path / "run.csv").read_bytes() == pandas_bytes(result.frame)
