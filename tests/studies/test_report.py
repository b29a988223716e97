"""Tests of ``python -m cosim report`` (:mod:`cosim.studies.report`).

Oracles independent of the code under test: the eigenvalues stated in the
issue (computed there with an independent implementation), the paper's
theta1 direction as the plant with l1 -> -l1 (not as negated gains), and, for
the generated report, the sweep CSVs re-read and counted here with pandas.
"""

from __future__ import annotations

import math
import re
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest
from furuta_model import PendulumParameters
from numpy.testing import assert_allclose

from controllers import ControllerGains
from cosim.studies.compare import format_table
from cosim.studies.report import (
    BASIN_FIGURE,
    COMPARE_FIGURE,
    GAIN_SETS,
    LABELS,
    LQR_BASIN_FIGURE,
    MC_FIGURE,
    POINT_ANGLES,
    REPORT_NAME,
    SWEEP_FOLDER,
    ReportConfig,
    build_report,
    format_eigenvalues,
    paper_convention,
    sliding_eigenvalues,
    stability,
)

ROOT = Path(__file__).resolve().parents[2]
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"

# The issue prints the eigenvalues to 3 decimals (5.88 to 2): half a unit of
# the last printed digit.
ISSUE_ATOL_3 = 5e-4
ISSUE_ATOL_2 = 5e-3
# Two central-difference linearisations (step 1e-6) of the same system agree
# to the linearisation's error, ~1e-9 (see cosim.studies.report.FD_STEP).
FD_ATOL = 1e-7

CONSERVATIVE = PendulumParameters().with_values(c1=0.0, c2=0.0)


def _sorted(ev):
    return ev[np.lexsort((ev.imag, ev.real))]


class TestSlidingEigenvalues:
    def test_published_gains_are_marginal(self):
        ev = sliding_eigenvalues(CONSERVATIVE, ControllerGains())
        assert_allclose(_sorted(ev), _sorted(np.array([-1.0, 5.88j, -5.88j])), atol=ISSUE_ATOL_2)
        assert stability(ev) == "marginal"

    def test_demo_gains_are_stable(self):
        ev = sliding_eigenvalues(CONSERVATIVE, ControllerGains(lambda_u=3.0))
        expected = np.array([-1.124, -1.700 + 5.278j, -1.700 - 5.278j])
        assert_allclose(_sorted(ev), _sorted(expected), atol=ISSUE_ATOL_3)
        assert stability(ev) == "stable"

    def test_paper_direction_is_unstable(self):
        ev = sliding_eigenvalues(CONSERVATIVE, paper_convention(ControllerGains()))
        assert_allclose(ev.real.max(), 3.70, atol=ISSUE_ATOL_2)
        assert stability(ev) == "unstable"

    @pytest.mark.parametrize("lambda_u", [1.0, 3.0])
    def test_negated_gains_are_the_plant_with_l1_flipped(self, lambda_u):
        # The paper's direction as its equations (l1 -> -l1), not as a change
        # of the surface; l1 < 0 is a sign convention, so a plain namespace.
        flipped = SimpleNamespace(**{**vars(CONSERVATIVE), "l1": -CONSERVATIVE.l1})
        gains = ControllerGains(lambda_u=lambda_u)
        assert_allclose(
            _sorted(sliding_eigenvalues(flipped, gains)),
            _sorted(sliding_eigenvalues(CONSERVATIVE, paper_convention(gains))),
            atol=FD_ATOL,
        )

    def test_format(self):
        assert format_eigenvalues(np.array([-1.0, 5.8793j, -5.8793j])) == "-1.000, +- 5.879j"
        assert (
            format_eigenvalues(np.array([-1.6996 + 5.2778j, -1.6996 - 5.2778j, 3.7]))
            == "-1.700 +- 5.278j, +3.700"
        )


# -- the generated report ----------------------------------------------------------

TINY = ReportConfig(basin_points=3, mc_samples=2, mc_bounds=(0.0, 0.2), seed=3, t_end=3.0)


@pytest.fixture(scope="module")
def tiny_report(plant_fmu, tmp_path_factory):
    out = tmp_path_factory.mktemp("report")
    path = build_report(TINY, out, plant_fmu, workers=0, progress=False)
    sweeps = {p.stem: pd.read_csv(p) for p in (out / SWEEP_FOLDER).glob("*.csv")}
    return path, path.read_text(), sweeps


def _frac(k, n):
    return f"{k}/{n} ({100.0 * k / n:.0f} %)"


def _section(text: str, number: int) -> str:
    start = text.index(f"## {number}.")
    end = text.find("\n## ", start + 1)
    return text[start:] if end < 0 else text[start:end]


def test_report_and_figures_are_written(tiny_report):
    path, text, sweeps = tiny_report
    assert path.name == REPORT_NAME
    for figure in (BASIN_FIGURE, MC_FIGURE, COMPARE_FIGURE, LQR_BASIN_FIGURE):
        data = (path.parent / figure).read_bytes()
        assert data.startswith(PNG_MAGIC) and len(data) > 10_000
        assert f"]({figure})" in text
    assert sorted(sweeps) == sorted(
        [f"{kind}_{p}" for kind in ("points", "basin", "mc") for p in GAIN_SETS]
        + ["basin_lqr"]
        + ["rig_mc", "rig_counts", "rig_basin"]
    )
    assert f"from {sum(len(f) for f in sweeps.values())} closed-loop co-simulations" in text


def test_basin_table_counts_the_sweep_rows(tiny_report):
    _, text, sweeps = tiny_report
    section = _section(text, 4)
    for preset, label in GAIN_SETS.items():
        frame = sweeps[f"basin_{preset}"]
        assert len(frame) == TINY.basin_points**2 * len(LABELS)
        cells = [
            _frac(
                int(frame.loc[frame["controller"] == c, "stabilized"].sum()),
                int((frame["controller"] == c).sum()),
            )
            for c in LABELS
        ]
        assert f"| {label} | " + " | ".join(cells) + " |" in section


def test_lqr_basin_counts_its_sweep_rows(tiny_report):
    _, text, sweeps = tiny_report
    frame = sweeps["basin_lqr"]
    assert set(frame["controller"]) == {"lqr"}
    assert len(frame) == TINY.basin_points**2
    # the same initial states as the SMC variants' basin sweeps
    demo = sweeps["basin_demo"]
    demo = demo[demo["controller"] == "smc-sat"]
    assert list(frame["theta2_0"]) == list(demo["theta2_0"])
    assert list(frame["omega2_0"]) == list(demo["omega2_0"])
    k, n = int(frame["stabilized"].sum()), len(frame)
    assert f"stabilised {_frac(k, n)}, diverged " in _section(text, 4)
    assert (
        f"- **LQR baseline** (u = -K x, designed on the same +15 % model, default "
        f"weights): stabilises {_frac(k, n)} of the basin grid" in text
    )


def test_monte_carlo_table_counts_the_sweep_rows(tiny_report):
    _, text, sweeps = tiny_report
    section = _section(text, 5)
    for bound in TINY.mc_bounds:
        cells = []
        for preset in GAIN_SETS:
            frame = sweeps[f"mc_{preset}"]
            for c in LABELS:
                rows = frame[(frame["controller"] == c) & (frame["param_error_max"] == bound)]
                assert len(rows) == TINY.mc_samples
                # every draw within its bound
                errors = rows[[f"model_error.{n}" for n in ("m2", "l1", "l2", "I1", "I2")]]
                assert (errors.abs() <= bound).all().all()
                cells.append(_frac(int(rows["stabilized"].sum()), len(rows)))
        assert f"| {bound:.0%} | " + " | ".join(cells) + " |" in section


def _demo_rows(sweeps):
    frame = sweeps["points_demo"]
    rows = frame[np.isclose(frame["theta2_0"], POINT_ANGLES[0])].set_index("controller")
    return {
        c: {
            k: (None if isinstance(v, float) and math.isnan(v) else v)
            for k, v in rows.loc[c].to_dict().items()
        }
        for c in LABELS
    }


def test_demo_table_is_the_compare_table_of_the_sweep_rows(tiny_report):
    _, text, sweeps = tiny_report
    rows = _demo_rows(sweeps)
    metrics = {
        c: {
            k: rows[c][k]
            for k in (
                "diverged_at",
                "settling_theta1",
                "settling_theta2",
                "iae_theta1",
                "iae_theta2",
                "int_tau2",
                "tv_tau",
                "final_theta1",
                "theta1_ref",
            )
        }
        for c in LABELS
    }
    assert "```\n" + format_table(metrics) + "\n```" in _section(text, 6)


def test_claims_quote_the_sweep_numbers(tiny_report):
    _, text, sweeps = tiny_report
    section = _section(text, 1)
    rows = _demo_rows(sweeps)
    for metric, unit in (("tv_tau", " N m"), ("int_tau2", ""), ("iae_theta2", "")):
        quoted = ", ".join(f"{LABELS[c]} {rows[c][metric]:.3g}{unit}" for c in LABELS)
        assert quoted in section, metric
    # the settling times of both angles, each named by its angle ('-': never)
    for metric, angle in (
        ("settling_theta1", "\\|theta1 - theta1_ref\\| < 1 deg"),
        ("settling_theta2", "\\|theta2\\| < 1 deg"),
    ):
        quoted = ", ".join(
            f"{LABELS[c]} " + ("never" if rows[c][metric] is None else f"{rows[c][metric]:.3g} s")
            for c in LABELS
        )
        assert f"{angle} for good: {quoted}" in section, metric
    paper = sweeps["points_paper"]
    for c in LABELS:
        row = paper[(paper["controller"] == c) & np.isclose(paper["theta2_0"], POINT_ANGLES[1])]
        assert f"{LABELS[c]} at {row['diverged_at'].iloc[0]:.3g} s" in section
    # the paired Monte Carlo comparison: SMC+ANN against SMC (sat), both stabilised
    mc = sweeps["mc_demo"]
    ok = mc[mc["stabilized"] == 1].set_index(["param_error_max", "sample"])
    ann = ok[ok["controller"] == "smc-ann"]["int_tau2"]
    sat = ok[ok["controller"] == "smc-sat"]["int_tau2"]
    both = ann.index.intersection(sat.index)
    k = int((ann.loc[both] < sat.loc[both]).sum())
    assert (
        f"integral of tau^2 than SMC (sat) in {_frac(k, len(both)) if len(both) else '0/0'}"
        in section
    )


def test_eigenvalue_table_is_computed(tiny_report):
    _, text, _ = tiny_report
    section = _section(text, 3)
    published = format_eigenvalues(sliding_eigenvalues(CONSERVATIVE, ControllerGains()))
    demo = format_eigenvalues(sliding_eigenvalues(CONSERVATIVE, ControllerGains(lambda_u=3.0)))
    assert f"| {published} (marginal) |" in section
    assert f"| {demo} (stable) |" in section


def test_errata_point_to_tests_that_exist(tiny_report):
    _, text, _ = tiny_report
    section = _section(text, 2)
    refs = re.findall(r"`(tests/[\w/]+\.py)((?:::\w+)+)`", section)
    assert len(refs) >= 8
    for path, names in refs:
        source = (ROOT / path).read_text()
        for name in names.strip(":").split("::"):
            assert re.search(rf"^\s*(def|class) {name}\b", source, re.M), f"{path}::{name}"


def test_report_cli_bad_configuration_is_exit_2(tmp_path):
    for args, needle in (
        (["--basin", "1"], "--basin must be >= 2"),
        (["--mc-bounds", "0,1.5"], "in [0, 1)"),
        (["--mc-bounds", "0,x"], "not a list of numbers"),
        (["--t-end", "0.015"], "not a whole number of steps"),
    ):
        r = subprocess.run(
            [
                sys.executable,
                "-m",
                "cosim",
                "report",
                "--out-dir",
                str(tmp_path / "r"),
                "--workers",
                "0",
                *args,
            ],
            cwd=tmp_path,
            capture_output=True,
            text=True,
            timeout=120,
        )
        assert r.returncode == 2, r.stderr
        assert len(r.stderr.strip().splitlines()) == 1 and needle in r.stderr, r.stderr
        assert list(tmp_path.iterdir()) == []


def test_paired_success_counts_discordant_samples():
    from cosim.studies.report import paired_success, sign_test_significant

    # samples 0..3 at E = 0.1: ann stabilises 0, 1, 2; sat stabilises 1, 3
    frame = pd.DataFrame(
        {
            "controller": ["smc-ann"] * 4 + ["smc-sat"] * 4,
            "param_error_max": [0.1] * 8,
            "sample": [0, 1, 2, 3] * 2,
            "stabilized": [1, 1, 1, 0, 0, 1, 0, 1],
        }
    )
    assert paired_success(frame, "smc-ann", "smc-sat") == (2, 1)
    assert not sign_test_significant(2, 1)
    assert sign_test_significant(16, 2)  # |14| > 2 sqrt(18) = 8.5
    assert not sign_test_significant(10, 4)  # |6| < 2 sqrt(14) = 7.5


def test_rig_section_counts_its_sweep_rows(tiny_report):
    """Section 9's numbers are the rig sweeps' rows, counted here from the CSVs."""
    _, text, sweeps = tiny_report
    section = _section(text, 9)
    mc = sweeps["rig_mc"]
    assert set(mc["plant.tau_max"]) == {np.inf, 0.3} and set(mc["encoder_counts"]) == {0, 2048}
    for (tau_max, counts, controller), rows in mc.groupby(
        ["plant.tau_max", "encoder_counts", "controller"]
    ):
        limit = "no torque limit" if np.isinf(tau_max) else f"tau_max = {tau_max:g} N.m"
        sensor = "exact angles" if counts == 0 else f"{counts} counts"
        label = {"smc-sat": "SMC (sat)", "smc-ann": "SMC+ANN"}[controller]
        assert (
            f"| {limit}, {sensor} | {label} | {rows['stabilized'].sum()}/{len(rows)} |" in section
        )
    counts = sweeps["rig_counts"]
    sgn = counts[counts["controller"] == "smc-sgn"].set_index("encoder_counts")["tv_tau"]
    assert len(sgn) == 4
    for level, tv in sgn.items():
        assert f"| {'exact' if level == 0 else level} | {tv:.4g}" in section
    basin, free = sweeps["rig_basin"], sweeps["basin_lqr"]
    # every other point of the report's grid, with the friction on
    assert sorted(set(basin["theta2_0"])) == sorted(set(free["theta2_0"]))[::2]
    assert set(basin["plant.fc1"]) == {0.005} and set(free["plant.fc1"]) == {0.0}
    lqr = basin[basin["controller"] == "lqr"]
    points = free["theta2_0"].isin(basin["theta2_0"]) & free["omega2_0"].isin(basin["omega2_0"])
    before = free[points]
    assert len(before) == len(lqr)
    assert (
        f"| LQR | {before['stabilized'].sum()}/{len(before)} | "
        f"{lqr['stabilized'].sum()}/{len(lqr)} |"
    ) in section
