"""The body of a result CSV: rows of numbers in shortest round-trip form, fast.

What the bytes must be is what pandas writes (``DataFrame.to_csv(header=False,
index=False, na_rep="", lineterminator="\\n")``), the project's reference
since its first result files: a float64 as numpy's shortest round-trip
string, which is Python's ``repr`` of the same double (``0.1``, ``-0.0``,
``1e-05``, ``1e+16``, ``1.2345678901234568e+17``, ``inf``), an int64 as
``str``, NaN as an empty field, a comma between values, ``\\n`` after each row.

Two ways to the same bytes:

:func:`reference_body`
    ``repr`` of every number, one ``%`` operation per row: the definition,
    used for what the fast way does not cover;
:func:`fast_body`
    orjson's serializer (compiled code; it writes each double as the shortest
    digits that read back as the same double, the closest of them to it,
    which is what ``repr`` writes) turns the rows into JSON arrays; a few
    substitutions turn its notation into ``repr``'s.  Only the notation
    differs (orjson is pinned in ``pyproject.toml``: its notation is part of
    this contract):

    ===============================  ===============  ================
    value                            orjson           repr
    ===============================  ===============  ================
    exponent >= 16                   ``1e16``         ``1e+16``
    exponent -5 (1e-5 <= x < 1e-4)   ``0.00001``      ``1e-05``
    exponent <= -6                   ``1e-7``         ``1e-07``
    NaN, +-inf                       ``null``         (empty), ``inf``
    ===============================  ===============  ================

    Formatting costs about a tenth of ``repr``'s; the substitutions scan the
    text a few times at C speed.  Rows with an infinity go the reference way.

``tests/cosim/test_results.py`` checks that both give pandas' bytes, on tricky values
and on millions of random doubles.
"""

from __future__ import annotations

import itertools
import math
import re

__all__ = ["fast_body", "reference_body"]

# Rows formatted at a time: big enough that the per-chunk cost vanishes, small
# enough that a long run's text is never held twice in memory.
CHUNK_ROWS = 8192


def reference_body(rows, n_columns: int):
    """The body of ``rows`` (tuples of Python floats or ints), in pieces: the definition."""
    line = ",".join(("%r",) * n_columns).__mod__
    for start in range(0, len(rows), CHUNK_ROWS):
        text = "\n".join(map(line, rows[start : start + CHUNK_ROWS])) + "\n"
        # "nan" occurs in no other repr of a float or int ("inf" has no "a").
        yield text.replace("nan", "") if "nan" in text else text


def _exponent_minus_5(match: re.Match) -> bytes:
    """orjson's ``0.0000ddd`` as repr's ``d.dde-05`` (only where it starts a number)."""
    text, start = match.string, match.start()
    if start and text[start - 1] in b"0123456789.":
        return match.group(0)  # the tail of a larger number such as 10.00001
    digits = match.group(1)
    return digits[:1] + (b"." + digits[1:] if len(digits) > 1 else b"") + b"e-05"


# Each pattern starts with a literal, so that the scan is a fast search, and the first
# two replace only that literal (the digits after it are a look-ahead): a replacement
# without a group reference is copied in C, where Python 3.11 expands a template such
# as e-0\1 in a Python call at every match.
_TO_REPR = (
    # A positive exponent is >= 16 (below, orjson writes digits): two digits or more.
    (re.compile(rb"e(?=[1-9][0-9])"), b"e+"),  # e16 -> e+16, e300 -> e+300
    (re.compile(rb"e-(?=[0-9][],])"), b"e-0"),  # e-7 -> e-07
    (re.compile(rb"0\.0000([1-9][0-9]*)"), _exponent_minus_5),
)


def fast_body(rows, n_columns: int):
    """The body of ``rows`` in pieces, as :func:`reference_body` gives it.

    ``rows`` are tuples of ``n_columns`` Python floats or ints of 64 bits at
    most, the values of float64 and int64 columns.  (A column of rows that
    mixes ints and floats is a float64 column in pandas, ``1.0``; the caller
    decides what a column is.)
    """
    import orjson  # here: a command that writes no CSV does not import it (~5 ms)

    for start in range(0, len(rows), CHUNK_ROWS):
        chunk = rows[start : start + CHUNK_ROWS]
        text = orjson.dumps(chunk)
        if b"null" in text:
            # null is NaN or an infinity; the empty field is NaN's only.
            flat = list(itertools.chain.from_iterable(chunk))
            if math.inf in flat or -math.inf in flat:
                yield from reference_body(chunk, n_columns)
                continue
            text = text.replace(b"null", b"")
        for pattern, replacement in _TO_REPR:
            text = pattern.sub(replacement, text)
        # [[a,b],[c,d]] -> a,b\nc,d\n
        yield text[2:-2].replace(b"],[", b"\n").decode("ascii") + "\n"
