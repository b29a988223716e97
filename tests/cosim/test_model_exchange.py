"""The Model Exchange plant driver (``cosim.plant.model_exchange``), run in this process.

The driver integrates the FMU's derivatives with CVode between communication
points, the torque held over each step and the integrator restarted at every
point (the torque jumps there).  Oracle: DOP853 (scipy, rtol = atol = 1e-12)
on the equations of motion derived with sympy from the Lagrangian
(``tests/models/test_dynamics.py``'s oracle), integrated interval by interval
with each interval's torque, so a driver that does not restart at a jump, or
holds another torque, leaves the tolerance.  The FMI 3.0 edition
(pythonfmu3) and the native FMI 2.0 edition take both branches of the driver;
the FMI 2.0 pythonfmu edition has no Model Exchange interface and is refused.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from furuta_model import PendulumParameters, PendulumState
from numpy.testing import assert_allclose

from cosim.data import PROJECT_BUILD
from cosim.fmu import FmuError
from cosim.plant import PlantSettingError
from cosim.plant.model_exchange import ModelExchangePlant

FMUS = {
    "fmi3": PROJECT_BUILD / "fmi3" / "FurutaPendulum.fmu",
    "native fmi2": PROJECT_BUILD / "native" / "FurutaPendulum.fmu",
}
#: Communication step [s] and steps; a torque that jumps at every point.
H, N = 0.01, 60
TAUS = [0.05 * math.sin(0.7 * k) for k in range(N)]
X0 = PendulumState(0.1, 0.4, -0.2, 0.3)
#: The oracle's tolerance (solve_ivp's rtol = atol).
REF_TOL = 1e-12
#: Allowed distance to the oracle, relative to each state's range over the run: CVode
#: at the driver's default rtol 1e-10 (as tests/framework/test_fmi3.py's ME_RANGE_TOL).
RANGE_TOL = 1e-7
#: Bounds of the largest error over 30 steps at the default rtol and at rtol 1e-4
#: (measured 5.3e-8 and 2.0e-2): a factor 20 and 200 from what was seen.
DEFAULT_ERROR_BOUND, LOOSE_ERROR_BOUND = 1e-6, 1e-4


@pytest.fixture(params=sorted(FMUS))
def fmu(request):
    path = FMUS[request.param]
    if not path.is_file():
        pytest.skip(f"{path} not built: run 'make fmu'")
    return path


def _quiet(*_):
    pass


def _reference(p: PendulumParameters, x0, taus, h):
    """The oracle's state at every communication point, each interval with its torque."""
    from scipy.integrate import solve_ivp
    from test_dynamics import lagrangian_oracle

    acc = lagrangian_oracle()["acc"]
    params = (p.m2, p.l1, p.l2, p.I1, p.I2, p.c1, p.c2, p.g)
    rows, x = [tuple(x0)], list(x0)
    for k, tau in enumerate(taus):
        sol = solve_ivp(
            lambda _t, s, tau=tau: [s[2], s[3], *acc(*s, tau, *params)],
            (k * h, (k + 1) * h),
            x,
            method="DOP853",
            rtol=REF_TOL,
            atol=REF_TOL,
        )
        assert sol.success, sol.message
        x = list(sol.y[:, -1])
        rows.append(tuple(x))
    return np.array(rows)


def _run(plant, p, x0, taus, h, start=None):
    """The outputs at every point; ``start`` None: initialize's default start time, 0."""
    plant.initialize(p, x0) if start is None else plant.initialize(p, x0, start)
    start = start or 0.0
    rows = [plant.outputs()]
    for k, tau in enumerate(taus):
        assert plant.do_step(start + k * h, h, tau)
        rows.append(plant.outputs())
    return np.array(rows)


def test_the_plant_follows_the_independent_solution_through_torque_jumps(fmu):
    p = PendulumParameters(m2=0.9 * PendulumParameters().m2)  # not the defaults the FMU starts with
    with ModelExchangePlant(fmu, log=_quiet) as plant:
        rows = _run(plant, p, X0, TAUS, H)
    ref = _reference(p, X0, TAUS, H)
    assert rows.shape == ref.shape
    assert_allclose(rows[0], X0, rtol=0, atol=0)
    for j in range(4):
        span = np.ptp(ref[:, j])
        assert_allclose(rows[:, j], ref[:, j], rtol=0, atol=RANGE_TOL * span, err_msg=str(j))


def test_reset_and_a_new_initialization_repeat_the_run_bit_for_bit(fmu):
    p = PendulumParameters()
    with ModelExchangePlant(fmu, log=_quiet) as plant:
        first = _run(plant, p, X0, TAUS[:20], H)
        plant.reset()
        again = _run(plant, p, X0, TAUS[:20], H)
    assert np.array_equal(first, again)


def test_a_start_time_other_than_zero_gives_the_same_states(fmu):
    """The system is autonomous: a run from t0 = 2.5 s equals the run from 0, up to
    CVode's tolerance (its steps fall elsewhere in floating point)."""
    p = PendulumParameters()
    with ModelExchangePlant(fmu, log=_quiet) as plant:
        from_zero = _run(plant, p, X0, TAUS[:20], H)
    with ModelExchangePlant(fmu, log=_quiet) as plant:
        later = _run(plant, p, X0, TAUS[:20], H, start=2.5)
    span = np.ptp(from_zero, axis=0)
    assert np.all(np.abs(later - from_zero) <= RANGE_TOL * span)


def test_the_relative_tolerance_is_the_one_given():
    """CVode at rtol 1e-4 is far from the oracle, at the default 1e-10 close to it (30 steps:
    measured 2.0e-2 and 5.3e-8 at most, in any state)."""
    path = FMUS["fmi3"]
    if not path.is_file():
        pytest.skip(f"{path} not built: run 'make fmu'")
    p = PendulumParameters()
    ref = _reference(p, X0, TAUS[:30], H)
    errors = {}
    for rtol in (1e-4, None):
        with ModelExchangePlant(path, log=_quiet, relative_tolerance=rtol) as plant:
            errors[rtol] = np.abs(_run(plant, p, X0, TAUS[:30], H) - ref).max()
    assert errors[None] < DEFAULT_ERROR_BOUND and errors[1e-4] > LOOSE_ERROR_BOUND, errors


NATIVE_FMI3 = PROJECT_BUILD / "native" / "fmi3" / "FurutaPendulum.fmu"


@pytest.mark.parametrize("path", [*FMUS.values(), NATIVE_FMI3], ids=[*FMUS, "native fmi3"])
def test_a_non_finite_torque_is_an_error_naming_it(path):
    """Every edition refuses the derivatives inside CVode's callback (the native ones with
    a status error, pythonfmu3 with NaN behind OK), which CVode reports as its own
    failure: the driver raises the FMU's refusal, not a divergence with CVode's words."""
    if not path.is_file():
        pytest.skip(f"{path} not built: run 'make fmu'")
    call = "fmi3GetContinuousStateDerivatives" if "fmi3" in path.parts else "fmi2GetDerivatives"
    messages = []
    with ModelExchangePlant(path, log=lambda *m: messages.append(m)) as plant:
        plant.initialize(PendulumParameters(), X0)
        assert plant.do_step(0.0, H, 0.0)
        # the default instance name, the call and the FMU's message
        with pytest.raises(
            FmuError, match=f"^plant: {call}: derivatives refused: input tau must be finite"
        ):
            plant.do_step(H, H, math.nan)
    assert any(m[1] == "error" and "input tau must be finite" in m[3] for m in messages)


def test_do_step_before_initialize_is_an_error_also_after_a_reset(fmu):
    with ModelExchangePlant(fmu, log=_quiet) as plant:
        with pytest.raises(FmuError, match="do_step before initialize"):
            plant.do_step(0.0, H, 0.0)
        plant.initialize(PendulumParameters(), X0)
        assert plant.do_step(0.0, H, 0.0)
        plant.reset()
        with pytest.raises(FmuError, match="do_step before initialize"):
            plant.do_step(0.0, H, 0.0)


@pytest.mark.parametrize("rtol", [0.0, -1e-6, 1.0, 2.0, math.nan, math.inf])
def test_a_relative_tolerance_outside_zero_one_is_refused(rtol):
    with pytest.raises(PlantSettingError, match="relative tolerance must be in \\(0, 1\\)"):
        ModelExchangePlant(FMUS["fmi3"], relative_tolerance=rtol)


def test_an_fmu_without_model_exchange_is_refused_naming_those_that_have_it(plant_fmu):
    with pytest.raises(
        PlantSettingError,
        match="has no Model Exchange interface; these FMUs have one: build/fmi3/FurutaPendulum.fmu",
    ):
        ModelExchangePlant(plant_fmu)


def test_a_long_communication_step_is_integrated_in_one_call(fmu):
    """CVode may take up to 100 000 internal steps per communication step (fmpy's default
    is 500): 2 s of a swinging pendulum at rtol 1e-10 needs more than 500."""
    with ModelExchangePlant(fmu, log=_quiet) as plant:
        plant.initialize(PendulumParameters(), PendulumState(0.0, 2.5, 0.0, 0.0))
        assert plant.do_step(0.0, 2.0, 0.0)
        got = np.array(plant.outputs())
    want = _reference(PendulumParameters(), PendulumState(0.0, 2.5, 0.0, 0.0), [0.0], 2.0)[-1]
    assert_allclose(got, want, rtol=0, atol=1e-5)


def test_do_step_after_close_is_an_error(fmu):
    plant = ModelExchangePlant(fmu, log=_quiet)
    plant.initialize(PendulumParameters(), X0)
    plant.close()
    with pytest.raises(FmuError, match="do_step before initialize"):
        plant.do_step(0.0, H, 0.0)


def test_a_step_cvode_cannot_finish_is_discarded_with_cvodes_words(fmu):
    """1000 s of an undamped swing in one step needs more than the 100 000 internal steps
    allowed: CVode fails without a refusal of the FMU, and the driver reports the step
    as not taken."""
    with ModelExchangePlant(fmu, log=_quiet) as plant:
        plant.initialize(PendulumParameters(c1=0.0, c2=0.0), PendulumState(0.0, 2.5, 0.0, 0.0))
        assert plant.do_step(0.0, 1000.0, 0.0) is False
        assert "mxstep steps taken before reaching tout" in plant._fmu.last_message
