"""A fit recovers the parameters of synthetic recordings of the plant, and says what a free
swing cannot tell apart (issue's Proof, "Recovery on synthetic recordings")."""

from __future__ import annotations

import numpy as np
import pytest
from identify_recordings import TRUE, write_recording

import cosim
from cosim.identification import IdentifiabilityWarning
from cosim.identification.analysis import SCALE_SET

pytestmark = pytest.mark.slow

FIT = ("l1", "l2", "I1", "I2", "c1", "c2", "fc1", "fc2")
#: Start 10-40 % off the truth (a factor 2 for the frictions): the fit must travel.
START = {
    "l1": TRUE.l1 * 1.15,
    "l2": TRUE.l2 * 0.9,
    "I1": TRUE.I1 * 1.3,
    "I2": TRUE.I2 * 0.8,
    "c1": TRUE.c1 * 2,
    "c2": TRUE.c2 * 0.5,
    "fc1": TRUE.fc1 * 0.5,
    "fc2": TRUE.fc2 * 2,
}
#: The issue's bounds: geometry and inertias within 2 %, the four frictions within 20 %.
GEOMETRY_TOLERANCE, FRICTION_TOLERANCE = 0.02, 0.20
#: A standard error "covers" the truth within 3 of it (a 99.7 % interval for a
#: Gaussian estimate; the quantisation makes the noise only nearly Gaussian).
COVERAGE = 3.0


@pytest.fixture(scope="module")
def torque_fit(tmp_path_factory, native_fmu):
    path = tmp_path_factory.mktemp("rec") / "excited.csv"
    write_recording(path, torque=True, seed=1)
    return cosim.identify(path, FIT, {"m2": TRUE.m2, "g": TRUE.g}, start=START, arm_sign="+1")


def test_torque_recording_recovers_geometry_and_inertias(torque_fit):
    for name in ("l1", "l2", "I1", "I2"):
        np.testing.assert_allclose(
            torque_fit["parameters"][name],
            getattr(TRUE, name),
            rtol=GEOMETRY_TOLERANCE,
            err_msg=name,
        )


def test_torque_recording_recovers_friction(torque_fit):
    for name in ("c1", "c2", "fc1", "fc2"):
        np.testing.assert_allclose(
            torque_fit["parameters"][name],
            getattr(TRUE, name),
            rtol=FRICTION_TOLERANCE,
            err_msg=name,
        )


def test_standard_errors_cover_the_true_values(torque_fit):
    assert torque_fit["identifiability"]["undetermined"] == []
    for name in FIT:
        se = torque_fit["standard_errors"][name]
        assert se is not None and se > 0.0, name
        error = abs(torque_fit["parameters"][name] - getattr(TRUE, name))
        assert error <= COVERAGE * se, f"{name}: |error| {error:.3g} > {COVERAGE} x {se:.3g}"


def test_the_fit_reaches_the_noise(torque_fit):
    # The recording's noise: 0.002 rad plus the quantisation step / sqrt(12), 0.0009 rad.
    expected = np.hypot(0.002, 2 * np.pi / 2048 / np.sqrt(12))
    for angle in ("theta1", "theta2"):
        np.testing.assert_allclose(torque_fit["rms"][angle], expected, rtol=0.2, err_msg=angle)


def test_free_swing_determines_only_the_ratios(tmp_path, native_fmu):
    path = tmp_path / "free.csv"
    write_recording(path, torque=False, seed=2)
    fit_names = ("m2", *FIT)
    start = {**START, "m2": TRUE.m2 * 1.2}
    with pytest.warns(IdentifiabilityWarning, match="only the ratios of m2, I1, I2, c1, c2"):
        fit = cosim.identify(path, fit_names, {"g": TRUE.g}, start=start, arm_sign="+1")
    ident = fit["identifiability"]
    # Found by the Jacobian: one singular value at the finite differences' error...
    sv = ident["singular_values"]
    assert sv[-1] < 1e-6 * sv[0] and sv[-2] > 1e-4 * sv[0], sv
    # ... whose direction is the common scale of m2, the inertias and the frictions.
    assert ident["only_ratios"] and ident["structural_scale"]
    assert set(ident["undetermined"]) == set(SCALE_SET)
    # The fit held m2 at its start, so that the solver did not wander along the scale.
    assert ident["held"] == "m2" and fit["parameters"]["m2"] == start["m2"]
    for name in SCALE_SET:
        assert fit["standard_errors"][name] is None, name
    # What it does determine: the lengths, and the ratios (here over m2).
    for name in ("l1", "l2"):
        np.testing.assert_allclose(
            fit["parameters"][name], getattr(TRUE, name), rtol=GEOMETRY_TOLERANCE, err_msg=name
        )
    for name in ("I1", "I2"):
        np.testing.assert_allclose(
            fit["ratios"][f"{name}/m2"],
            getattr(TRUE, name) / TRUE.m2,
            rtol=GEOMETRY_TOLERANCE,
            err_msg=name,
        )


def test_the_same_fit_with_a_torque_determines_the_scale(tmp_path, native_fmu):
    path = tmp_path / "excited.csv"
    write_recording(path, torque=True, seed=3)
    fit = cosim.identify(
        path, ("m2", *FIT), {"g": TRUE.g}, start={**START, "m2": TRUE.m2 * 1.2}, arm_sign="+1"
    )
    assert fit["identifiability"]["undetermined"] == []
    assert not fit["identifiability"]["only_ratios"]
    np.testing.assert_allclose(fit["parameters"]["m2"], TRUE.m2, rtol=GEOMETRY_TOLERANCE)


def test_the_arm_sign_of_a_reversed_recording_is_found(tmp_path, native_fmu):
    # The same rig read with the arm's sense (and the torque's) reversed.
    path = tmp_path / "excited.csv"
    write_recording(path, torque=True, seed=4)
    fit = cosim.identify(
        path, FIT, {"m2": TRUE.m2}, start=START, signs={"theta1": -1, "tau": -1}, arm_sign="both"
    )
    assert fit["arm_sign"]["chosen"] == -1
    cost = fit["arm_sign"]["cost"]
    assert cost["+1"] > 100 * cost["-1"], cost
    np.testing.assert_allclose(fit["parameters"]["l1"], TRUE.l1, rtol=GEOMETRY_TOLERANCE)


def test_samples_off_the_masters_grid(tmp_path, native_fmu):
    # Irregular sampling (steps of 12 to 28 ms) with the torque held from each sample
    # to the next: the fit steps from sample to sample as they come.
    rng = np.random.default_rng(7)
    times = np.concatenate([[0.0], np.cumsum(rng.uniform(0.012, 0.028, size=400))])
    path = tmp_path / "irregular.csv"
    write_recording(path, torque=True, seed=7, times=times)
    fit = cosim.identify(path, FIT, {"m2": TRUE.m2}, start=START, arm_sign="+1")
    for name in ("l1", "l2", "I1", "I2"):
        np.testing.assert_allclose(
            fit["parameters"][name], getattr(TRUE, name), rtol=GEOMETRY_TOLERANCE, err_msg=name
        )


def test_any_plant_fmu_the_pythonfmu_edition_fits_alike(tmp_path, native_fmu, plant_fmu):
    # The native edition is generated from the same Python and bit-identical to it:
    # the same fit through either FMU gives the same doubles.
    path = tmp_path / "short.csv"
    write_recording(path, torque=True, seed=8, duration=1.5)
    kwargs = {"fit": ("l1", "I1"), "fix": {"m2": TRUE.m2}, "arm_sign": "+1", "horizons": (1.0,)}
    native = cosim.identify(path, **kwargs)
    python = cosim.identify(path, fmu=plant_fmu, **kwargs)
    assert python["parameters"] == native["parameters"]
    assert python["options"]["fmu"] == str(plant_fmu)
