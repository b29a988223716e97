"""The FMI 3.0 part of the cross-check bundle: ``fmus/3.0/cs/...`` and ``fmus/3.0/me/...``.

The same rules and the same self-check as the FMI 2.0 bundle
(``test_crosscheck.py``).  Oracles: the rules' folder layout written out by
hand; the FMI 2.0 bundle's measured deviations (Co-Simulation runs the same
RK4); fmpy's ``validate_vendor_repo``; and the solver: Model Exchange,
integrated by CVode at the bundle's RelTol, must be far closer to the
reference than the RK4's truncation error.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from fmu_src.packaging import crosscheck as xc

pytestmark = pytest.mark.slow  # each bundle build runs the FMU twice and solve_ivp once

FMU3 = Path(__file__).resolve().parents[2] / "build" / "fmi3" / "FurutaPendulum.fmu"
OUTPUTS = ("theta1", "theta2", "omega1", "omega2")
# fmpy interpolates between two equal input samples: a few ulp of 0.01 N.m (test_crosscheck.py)
TORQUE_ULP_TOLERANCE = 4 * np.spacing(0.01)
FILES = sorted(
    [
        "FurutaPendulum.fmu",
        "FurutaPendulum_in.csv",
        "FurutaPendulum_ref.csv",
        "FurutaPendulum_ref.opt",
        "README.md",
    ]
)
# The 200 Hz RK4 of Co-Simulation: measured 1.3e-5 to 6.8e-5 of the ranges, as
# in the FMI 2.0 bundle; the lower bound shows it is the RK4 that ran.
CS_RELATIVE = (1e-6, xc.MAX_RELATIVE_DEVIATION)
# CVode at RelTol 1e-10 in Model Exchange: measured 3.9e-8 to 1.6e-7 of the
# ranges -> below 1e-6, 40 times below the RK4's smallest.
ME_MAX_RELATIVE = 1e-6


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    if not FMU3.is_file():
        pytest.skip(f"{FMU3} not built: run 'make fmu'")
    out = tmp_path_factory.mktemp("cross-check-3")
    return out, {t: xc.build_bundle(FMU3, out, t) for t in xc.FMI_TYPES}


def test_layout_of_the_rules(built):
    from fmpy import platform

    out, verdicts = built
    for fmi_type, verdict in verdicts.items():
        expected = (
            out / "fmus" / "3.0" / fmi_type / platform / "PythonFMU3" / "0.3.4" / "FurutaPendulum"
        )
        assert verdict.model_dir == expected
        assert sorted(p.name for p in expected.iterdir()) == FILES
        assert (expected / "FurutaPendulum.fmu").read_bytes() == FMU3.read_bytes()
    assert sorted(p.name for p in out.iterdir()) == ["fmus"]
    assert "|FMI Type|Model Exchange|" in (verdicts["me"].model_dir / "README.md").read_text()
    assert "|FMI Type|Co-Simulation|" in (verdicts["cs"].model_dir / "README.md").read_text()


def test_both_bundles_pass_with_the_deviation_of_their_interface(built):
    _, verdicts = built
    for verdict in verdicts.values():
        assert verdict.passed, verdict.summary()
        assert [r.outlier_fraction for r in verdict.runs] == [0.0, 0.0]
        assert set(verdict.runs[0].relative_deviation) == {*OUTPUTS, "tau_applied"}
        # the held input itself, as fmpy applies it: up to an ulp of the torque
        assert verdict.runs[0].max_deviation["tau_applied"] <= TORQUE_ULP_TOLERANCE
    cs = verdicts["cs"].runs[0].relative_deviation
    me = verdicts["me"].runs[0].relative_deviation
    for name in OUTPUTS:
        assert CS_RELATIVE[0] < cs[name] <= CS_RELATIVE[1], (name, cs[name])
        assert me[name] < ME_MAX_RELATIVE, (name, me[name])


def test_check_of_an_existing_bundle_and_fmpys_vendor_validation(built):
    out, verdicts = built
    for verdict in verdicts.values():
        assert xc.main(["--check", str(verdict.model_dir)]) == xc.EXIT_PASS
    vendor = subprocess.run(
        [sys.executable, "-m", "fmpy.cross_check.validate_vendor_repo", str(out)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert vendor.returncode == 0 and "0 problems found" in vendor.stdout, vendor.stdout
    assert "Validated 2 FMUs" in vendor.stdout


def test_model_exchange_of_an_fmu_without_it_is_refused(plant_fmu, tmp_path, capsys):
    assert (
        xc.main(["--fmu", str(plant_fmu), "--type", "me", "--out", str(tmp_path)]) == xc.EXIT_FAIL
    )
    assert "has no Model Exchange interface" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []
