"""The fit of the Lund rig's free swing (examples/data/lund-furuta), as docs/identify.md runs it."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from cosim.cli import EXIT_OK, main

pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parents[2]
DATA = ROOT / "examples" / "data" / "lund-furuta" / "free_swing.csv"
#: The command of docs/identify.md: m2 fixed (a free swing fixes only ratios), the
#: start from the rig's nominal geometry (the data's README).
FLAGS = [
    "--fix",
    "m2=0.035",
    "--start",
    "l1=0.245",
    "--start",
    "l2=0.21",
    "--start",
    "I1=0.0033",
    "--start",
    "I2=0.0023",
    "--start",
    "fc1=0.012",
    "--start",
    "fc2=0.002",
]
#: The issue's bounds on the RMS over the 40 s [rad].
RMS_THETA1, RMS_THETA2 = 0.08, 0.06
#: The recording scatters by about 0.03 rad (arm) at rest (its README): the end
#: angles can agree no better than that.
REST_SCATTER = 0.03
#: The JModelica example's simulated angles at t = 40 s after its fit (arm, pendulum)
#: [rad], in the recording's sign.
JMODELICA_END = (-0.313, 3.130)


@pytest.fixture(scope="module")
def lund(tmp_path_factory, native_fmu):
    out = tmp_path_factory.mktemp("lund") / "FIT.json"
    assert main(["identify", "--data", str(DATA), *FLAGS, "--out", str(out)]) == EXIT_OK
    return json.loads(out.read_text()), out


def test_the_fit_is_within_the_issues_rms(lund):
    fit, _ = lund
    assert fit["rms"]["theta1"] <= RMS_THETA1, fit["rms"]
    assert fit["rms"]["theta2"] <= RMS_THETA2, fit["rms"]


def test_the_arm_sign_is_reversed(lund):
    fit, _ = lund
    signs = fit["arm_sign"]
    assert signs["chosen"] == -1
    # The model's own sign cannot follow the arm: its best fit is several times worse.
    assert signs["rms"]["+1"]["theta1"] > 3 * signs["rms"]["-1"]["theta1"], signs
    assert signs["cost"]["+1"] > 5 * signs["cost"]["-1"], signs


def test_the_angles_at_40_s(lund):
    fit, _ = lund
    end = fit["final"]
    assert end["time"] == pytest.approx(40.0)
    # in the recording's signs
    simulated = (end["simulated"]["theta1"], end["simulated"]["theta2"])
    recorded = (end["recorded"]["theta1"], end["recorded"]["theta2"])
    assert recorded == pytest.approx((-0.302, 3.135), abs=5e-4)  # the README's last samples
    for sim, rec, jm in zip(simulated, recorded, JMODELICA_END):
        assert abs(sim - rec) <= REST_SCATTER, (sim, rec)
        assert abs(sim - jm) <= REST_SCATTER, (sim, jm)


def test_the_fit_runs_at_once(lund, tmp_path, plant_fmu):
    _, path = lund
    out = tmp_path / "run.csv"
    assert (
        main(
            [
                "run",
                "--plant-file",
                str(path),
                "--controller",
                "lqr",
                "--t-end",
                "0.2",
                "--theta2-0",
                "0.05",
                "--out",
                str(out),
            ]
        )
        == EXIT_OK
    )
    assert out.is_file()


def test_the_shipped_copy_is_the_published_recording():
    # 801 samples of 20 Hz, the README's first and last rows
    lines = DATA.read_text().splitlines()
    assert lines[0] == "time,theta1,theta2" and len(lines) == 802
    assert lines[1] == "0.0,0.02040535656261296,0.5722375057506802"


def test_the_summary_on_the_docs_page_is_the_fits(lund):
    from cosim.identification import summary

    fit, _ = lund
    page = (ROOT / "docs" / "identify.md").read_text()
    block = next(b for b in page.split("```text\n")[1:] if b.startswith("arm sign"))
    quoted = block.split("```")[0].strip().splitlines()
    lines = summary(fit).splitlines()
    assert quoted == lines[1 : 1 + len(quoted)]


def test_with_m2_fitted_too_only_ratios_as_the_docs_page_says(lund, tmp_path):
    import numpy as np

    from cosim.identification import summary
    from cosim.identification.analysis import SCALE_SET

    fixed, _ = lund
    out = tmp_path / "FIT.json"
    flags = [f for f in FLAGS if f != "m2=0.035" and f != "--fix"] + ["--start", "m2=0.035"]
    assert (
        main(
            [
                "identify",
                "--data",
                str(DATA),
                "--fit",
                "m2,l1,l2,I1,I2,c1,c2,fc1,fc2",
                "--arm-sign",
                "-1",
                *flags,
                "--out",
                str(out),
            ]
        )
        == EXIT_OK
    )
    fit = json.loads(out.read_text())
    ident = fit["identifiability"]
    assert ident["only_ratios"] and ident["held"] == "m2"
    assert set(ident["undetermined"]) == set(SCALE_SET)
    # m2 held where the other fit fixed it: the same optimum
    for name in fixed["fitted"]:
        np.testing.assert_allclose(
            fit["parameters"][name], fixed["parameters"][name], rtol=1e-9, err_msg=name
        )
    # the lines the page quotes (it elides some with "...")
    page = (ROOT / "docs" / "identify.md").read_text()
    block = next(b for b in page.split("```text\n")[1:] if b.startswith("parameter "))
    quoted = [q for q in block.split("```")[0].strip().splitlines() if q != "..."]
    lines = summary(fit).splitlines()
    for line in quoted:
        assert line in lines, line
