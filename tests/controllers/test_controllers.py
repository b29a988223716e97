"""Unit tests of the sliding mode controllers and the RBF compensator (``controllers``).

Oracles independent of the code under test:

* the paper's closed forms of M_s and f_s (Sec. "Applied Example", below
  Eq. 12), typed in literally, corrected (``2 l1^2`` -> ``2 l1^2 m2``) and
  mirrored (l1 -> -l1, the paper's positive theta1 is this project's -theta1);
* the Gaussians, centres and widths of the paper's Fig. 2 written out here;
* the sliding identity s' = -(d_hat + kappa sw(s)), with s' computed from the
  plant's accelerations, when the controller's model is the plant;
* a hand-written linearisation of the upright equilibrium for the
  eigenvalues of the sliding dynamics.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from furuta_model import PendulumParameters, accelerations, dynamics
from numpy.testing import assert_allclose

from controllers import ControllerGains, SlidingModeController, Variant, rbf, sat, sgn
from cosim.config import make_scenario

# The closed forms and the project's M^-1 route take a few dozen flops each and
# det(M) has only a mild cancellation (M12^2 / (M11 M22) < 0.3): rounding is
# ~1e-15 relative (measured max 6e-15); 1e-12 leaves margin and is 9 orders
# below the effect of the misprint or of the unmirrored convention.
CLOSED_FORM_RTOL = 1e-12
# f_s vanishes at theta2 = 0 (it is proportional to sin theta2): an absolute
# floor for rounding around that zero, 1e-14 of |f_s| <= ~300 rad/s2.
CLOSED_FORM_ATOL = 3e-12
# The misprinted "2 l1^2" (no m2) and the unmirrored forms must be off by far
# more than rounding: the misprint changes its term by 2 l1^2 (1 - m2), about
# 20 % of 2 M11 for the paper's values (measured: up to 3x of |f_s|).
MISPRINT_MIN_RELATIVE_ERROR = 1e-3
# s' = M_s tau + f_s + sdot_r sums terms up to ~300 rad/s2 (ulp 6e-14);
# measured max residual 1.3e-13, 1e-11 rad/s2 allows ~150 ulp.
IDENTITY_ATOL = 1e-11
# Eigenvalues of the exact (hand-written) linearisation: backward-stable 3x3
# eigenproblem with entries O(100), so ~1e-16 * 100 (measured |Re| 5e-15).
EIG_EXACT_ATOL = 1e-12
# Central differences with step 1e-6: truncation O(eps^2) ~ 1e-12 and rounding
# O(1e-16 |F| / eps) ~ 1e-9 in the Jacobian entries (|F| ~ 10); measured 2e-12.
EIG_FD_ATOL = 1e-8
FD_EPS = 1e-6

N_RANDOM = 200  # random states per property test

PAPER_PLANT = PendulumParameters()
PAPER_MODEL = PAPER_PLANT.model_estimate(0.15)  # the paper's "15 % error"


# -- the paper's closed forms, typed in as printed (only the m2 correction) ---


def paper_ms_fs(theta2, omega1, omega2, alpha_a, alpha_u, p, corrected=True):
    """M_s and f_s as printed below the paper's Eq. (12).

    ``corrected=False`` keeps the misprint ``2 l1^2`` (without m2) in f_s.
    The caller mirrors the convention by passing a parameter set with -l1.
    """
    m2, l1, l2, I1, I2, g = p["m2"], p["l1"], p["l2"], p["I1"], p["I2"], p["g"]
    A = I2 + l2**2 * m2
    B = (l1**2 + l2**2) * m2
    C = l2**2 * m2
    D = l1 * l2 * m2 * math.cos(theta2)
    E = l2 * m2 * math.sin(theta2)
    den = (
        -2 * I1 * (A)
        - m2 * (I2 * (2 * l1**2 + l2**2) + l2**2 * B)
        + C * (I2 + B) * math.cos(2 * theta2)
    )
    ms = -2 * (alpha_a * (A) + alpha_u * D) / den
    two_l1sq = 2 * l1**2 * m2 if corrected else 2 * l1**2
    fs = (
        -E
        * (2 * alpha_a * D + alpha_u * (2 * I1 + two_l1sq + C - C * math.cos(2 * theta2)))
        * (g + l2 * math.cos(theta2) * omega1**2)
    ) / den + (
        E
        * (
            4 * l2 * math.cos(theta2) * (alpha_a * (A) + alpha_u * D) * omega1 * omega2
            + 2 * l1 * (alpha_a * (A) + alpha_u * D) * omega2**2
        )
    ) / den
    return ms, fs


def _as_dict(p: PendulumParameters, mirror: bool) -> dict:
    """Parameters for the paper's forms; ``mirror`` applies l1 -> -l1."""
    return {
        "m2": p.m2,
        "l1": -p.l1 if mirror else p.l1,
        "l2": p.l2,
        "I1": p.I1,
        "I2": p.I2,
        "g": p.g,
    }


def _random_cases(seed: int, n: int = N_RANDOM):
    """Random (state, alpha_a, alpha_u, model parameters), reproducible from ``seed``."""
    rng = np.random.default_rng(seed)
    for i in range(n):
        x = tuple(rng.uniform((-3, -1.5, -8, -8), (3, 1.5, 8, 8)).tolist())
        alpha_a = float(rng.uniform(0.02, 2.0) * rng.choice((-1.0, 1.0)))
        alpha_u = float(rng.uniform(-3.0, 3.0))
        if i % 2 == 0:
            model = PAPER_MODEL
        else:  # any positive parameter set, +-50 % around the paper's
            model = PendulumParameters(
                **{
                    n: getattr(PAPER_PLANT, n) * float(rng.uniform(0.5, 1.5))
                    for n in ("m2", "l1", "l2", "I1", "I2", "g")
                },
                c1=0.0,
                c2=0.0,
            )
        yield x, alpha_a, alpha_u, model


def _project_and_paper(seed, mirror=True, corrected=True):
    ours, paper = [], []
    for x, aa, au, model in _random_cases(seed):
        ctrl = SlidingModeController(model, ControllerGains(alpha_a=aa, alpha_u=au))
        ours.append(ctrl.sliding_model(x))
        paper.append(
            paper_ms_fs(x[1], x[2], x[3], aa, au, _as_dict(model, mirror), corrected=corrected)
        )
    return np.array(ours), np.array(paper)


class TestClosedForms:
    """M_s, f_s against the paper's closed forms (corrected, mirrored)."""

    def test_ms_fs_equal_mirrored_corrected_closed_forms(self):
        # Mapping: the paper's forms evaluated with l1 -> -l1 equal the project's
        # M_s = [alpha_a, alpha_u] M^-1 [1, 0]^T and f_s = [alpha_a, alpha_u] M^-1 f
        # with no change of sign: the printed denominator is -2 det(M) and the
        # printed numerators carry the same factor -2, so the paper's M_s, f_s are
        # themselves [alpha_a, alpha_u] M^-1 (.) of the positive-definite model
        # (u = -M_s^-1 [...] of Eqs. 6, 8 then has the same sign as here).
        ours, paper = _project_and_paper(seed=11)
        assert_allclose(ours[:, 0], paper[:, 0], rtol=CLOSED_FORM_RTOL, err_msg="M_s")
        assert_allclose(
            ours[:, 1], paper[:, 1], rtol=CLOSED_FORM_RTOL, atol=CLOSED_FORM_ATOL, err_msg="f_s"
        )

    def test_paper_denominator_is_minus_two_det_m(self):
        rng = np.random.default_rng(12)
        p = _as_dict(PAPER_MODEL, mirror=False)
        for theta2 in rng.uniform(-1.5, 1.5, 50).tolist():
            m11 = p["I1"] + p["m2"] * p["l1"] ** 2 + p["m2"] * p["l2"] ** 2 * math.sin(theta2) ** 2
            m12 = p["m2"] * p["l1"] * p["l2"] * math.cos(theta2)
            m22 = p["I2"] + p["m2"] * p["l2"] ** 2
            # M_s with alpha_a = 1, alpha_u = 0 is -2 A / den, i.e. A / det(M)
            ms, _ = paper_ms_fs(theta2, 0.0, 0.0, 1.0, 0.0, p)
            assert_allclose(ms, m22 / (m11 * m22 - m12**2), rtol=CLOSED_FORM_RTOL)

    def test_unmirrored_closed_forms_do_not_match(self):
        # Without l1 -> -l1 the coupling terms change sign: a real mismatch.
        ours, paper = _project_and_paper(seed=13, mirror=False)
        rel = np.abs(ours - paper) / np.abs(ours).max(axis=0)
        assert rel[:, 0].max() > MISPRINT_MIN_RELATIVE_ERROR
        assert rel[:, 1].max() > MISPRINT_MIN_RELATIVE_ERROR

    def test_misprinted_two_l1_squared_does_not_match(self):
        ours, paper = _project_and_paper(seed=14, corrected=False)
        assert_allclose(ours[:, 0], paper[:, 0], rtol=CLOSED_FORM_RTOL)  # M_s unaffected
        rel = np.abs(ours[:, 1] - paper[:, 1]) / np.abs(ours[:, 1]).max()
        assert rel.max() > MISPRINT_MIN_RELATIVE_ERROR
        with pytest.raises(AssertionError):
            assert_allclose(ours[:, 1], paper[:, 1], rtol=CLOSED_FORM_RTOL, atol=CLOSED_FORM_ATOL)


# -- RBF compensator -----------------------------------------------------------

PAPER_CENTRES = np.array([-1 / 4, -1 / 20, -1 / 40, 0.0, 1 / 40, 1 / 20, 1 / 4])
PAPER_WIDTHS = np.array([1 / 2, 1 / 5, 1 / 5, 1 / 15, 1 / 5, 1 / 5, 1 / 2])
# Centres/widths are one product phi * fraction: exact up to one rounding.
RBF_RTOL = 1e-15
# exp of the same argument computed in a different order: a few ulp.
ACTIVATION_RTOL = 1e-13


def _psi(s, phi=0.4, psi=0.4):
    return np.exp(-0.5 * ((s - phi * PAPER_CENTRES) / (psi * PAPER_WIDTHS)) ** 2)


class TestRbf:
    @pytest.mark.parametrize("phi, psi", [(0.4, 0.4), (0.25, 1.3)])
    def test_centres_and_widths_of_fig_2(self, phi, psi):
        assert_allclose(rbf.rbf_centres(phi), phi * PAPER_CENTRES, rtol=RBF_RTOL)
        assert_allclose(rbf.rbf_widths(psi), psi * PAPER_WIDTHS, rtol=RBF_RTOL)
        ctrl = SlidingModeController(PAPER_MODEL, ControllerGains(phi=phi, psi=psi))
        assert_allclose(ctrl.centres, phi * PAPER_CENTRES, rtol=RBF_RTOL)
        assert_allclose(ctrl.widths, psi * PAPER_WIDTHS, rtol=RBF_RTOL)

    def test_activation_is_one_at_each_centre(self):
        c, w = rbf.rbf_centres(0.4), rbf.rbf_widths(0.4)
        for j, cj in enumerate(c):
            assert rbf.activations(cj, c, w)[j] == 1.0

    def test_activations_are_the_gaussians(self):
        c, w = rbf.rbf_centres(0.4), rbf.rbf_widths(0.4)
        for s in np.random.default_rng(21).uniform(-0.5, 0.5, 50).tolist():
            assert_allclose(rbf.activations(s, c, w), _psi(s), rtol=ACTIVATION_RTOL)

    def test_first_compute_is_update_then_evaluate(self):
        gains = ControllerGains()  # paper: eta = 200, phi = psi = 0.4
        ctrl = SlidingModeController(PAPER_MODEL, gains, Variant.SMC_ANN, dt=0.01)
        x = (0.02, 0.05, -0.1, 0.2)
        out = ctrl.compute(x)
        s = out.s
        expected = 0.01 * 200.0 * s * np.sum(_psi(s) ** 2)
        assert_allclose(out.d_hat, expected, rtol=ACTIVATION_RTOL)
        assert_allclose(out.weights, 0.01 * 200.0 * s * _psi(s), rtol=ACTIVATION_RTOL)
        assert out.d_hat != 0.0  # evaluate-then-update would give exactly 0

    def test_compute_keeps_weights_commit_and_step_change_them(self):
        ctrl = SlidingModeController(PAPER_MODEL, ControllerGains(), "smc-ann", dt=0.01)
        x1, x2 = (0.0, 0.1, 0.0, 0.0), (0.01, 0.08, 0.3, -0.2)
        out = ctrl.compute(x1)
        assert ctrl.weights == (0.0,) * 7
        assert ctrl.compute(x1) == out  # repeatable: nothing changed
        ctrl.commit(out)
        assert ctrl.weights == out.weights
        out2 = ctrl.step(x2)
        assert ctrl.weights == out2.weights
        w2 = np.array(out.weights) + 0.01 * 200.0 * out2.s * _psi(out2.s)
        assert_allclose(out2.weights, w2, rtol=ACTIVATION_RTOL)
        assert_allclose(out2.d_hat, w2 @ _psi(out2.s), rtol=ACTIVATION_RTOL)
        ctrl.reset()
        assert ctrl.weights == (0.0,) * 7

    @pytest.mark.parametrize("variant", ["smc-sat", "smc-sgn"])
    def test_smc_variants_have_no_compensator(self, variant):
        ctrl = SlidingModeController(PAPER_MODEL, ControllerGains(), variant)
        # plain floats, as the master passes them (sgn() does not take numpy scalars)
        for x in np.random.default_rng(22).uniform(-0.5, 0.5, (20, 4)).tolist():
            out = ctrl.step(x)
            assert out.d_hat == 0.0
            assert out.kappa == pytest.approx(0.6, abs=1e-15)  # zeta + delta
        assert ctrl.weights == (0.0,) * 7

    def test_kappa_of_smc_ann_is_bound_plus_abs_d_hat(self):
        ctrl = SlidingModeController(PAPER_MODEL, ControllerGains(), "smc-ann")
        signs = set()
        for x in np.random.default_rng(23).uniform(-0.3, 0.3, (40, 4)).tolist():
            out = ctrl.step(x)
            signs.add(np.sign(out.d_hat))
            assert_allclose(out.kappa, 0.6 + abs(out.d_hat), rtol=1e-15)
        assert {-1.0, 1.0} <= signs  # both signs of d_hat were exercised

    def test_sgn_and_sat(self):
        assert sgn(0.0) == 0 and sgn(-0.0) == 0
        assert sgn(1e-300) == 1 and sgn(-2.5) == -1
        assert sat(0.3) == 0.3 and sat(-0.7) == -0.7
        assert sat(1.0) == 1.0 and sat(-1.0) == -1.0
        assert sat(2.0) == 1.0 and sat(-1e9) == -1.0


# -- the control law drives the model ---------------------------------------------


@pytest.mark.parametrize("variant", [v.value for v in Variant])
def test_control_law_imposes_sliding_dynamics_on_its_model(variant):
    # Controller's model == plant (no damping, param_error 0): then along the
    # model s' = M_s tau + f_s + sdot_r = -(d_hat + kappa sw(s)), Eq. (8).
    scenario = make_scenario(
        "demo", controller=variant, param_error=0.0, plant={"c1": 0.0, "c2": 0.0}
    )
    model = scenario.controller_model()
    assert model == PendulumParameters(c1=0.0, c2=0.0)
    rng = np.random.default_rng(31)
    gains = ControllerGains(alpha_a=0.3, alpha_u=1.2, lambda_a=0.2, lambda_u=2.5)
    ctrl = SlidingModeController(model, gains, variant, dt=0.01, theta1_ref=0.05)
    for _ in range(N_RANDOM):
        x = tuple(rng.uniform((-1, -1.2, -4, -4), (1, 1.2, 4, 4)).tolist())
        out = ctrl.step(x)  # step: the ANN weights become nonzero as we go
        a1, a2 = accelerations(x, out.tau, model)
        sdot = (
            gains.alpha_a * a1 + gains.alpha_u * a2 + gains.lambda_a * x[2] + gains.lambda_u * x[3]
        )
        sw = sgn(out.s) if variant == "smc-sgn" else max(-1.0, min(1.0, out.s / gains.phi))
        assert_allclose(sdot, -(out.d_hat + out.kappa * sw), rtol=0, atol=IDENTITY_ATOL)
    if variant == "smc-ann":
        assert any(w != 0.0 for w in ctrl.weights)


# -- linearised sliding dynamics about the upright equilibrium --------------------


def _linear_model(p: PendulumParameters):
    """A, B of x' = A x + B u at the upright equilibrium, written out by hand.

    At x = 0: M0 = [[I1 + m2 l1^2, m2 l1 l2], [m2 l1 l2, I2 + m2 l2^2]], the
    only first-order generalized force is gravity m2 g l2 theta2 on the
    pendulum (centrifugal/Coriolis terms are quadratic in the rates).
    """
    m0 = np.array(
        [[p.I1 + p.m2 * p.l1**2, p.m2 * p.l1 * p.l2], [p.m2 * p.l1 * p.l2, p.I2 + p.m2 * p.l2**2]]
    )
    k = np.array([[0.0, 0.0], [0.0, p.m2 * p.g * p.l2]])
    m0_inv = np.linalg.inv(m0)
    a = np.zeros((4, 4))
    a[:2, 2:] = np.eye(2)
    a[2:, :2] = m0_inv @ k
    b = np.concatenate([np.zeros(2), m0_inv @ [1.0, 0.0]])
    return a, b


def _restricted_to_surface(a_cl, s_row):
    """Matrix of the closed loop on the 3-dimensional subspace S x = 0."""
    basis = np.linalg.svd(s_row[None, :])[2][1:].T  # orthonormal basis of null(S)
    return basis.T @ a_cl @ basis


def sliding_eigenvalues_exact(p, gains):
    """Eigenvalues on s = 0 under u_eq = -(S A x)/(S B) (s' = 0, sdot_r included)."""
    a, b = _linear_model(p)
    s_row = np.array([gains.lambda_a, gains.lambda_u, gains.alpha_a, gains.alpha_u])
    a_cl = a - np.outer(b, s_row @ a) / (s_row @ b)
    assert_allclose(s_row @ a_cl, 0.0, atol=1e-12)  # s is invariant: S A_cl = 0
    return np.linalg.eigvals(_restricted_to_surface(a_cl, s_row))


def sliding_eigenvalues_of_controller(p, gains):
    """The same from the project's code: Jacobian of the model under u_eq of the controller."""
    ctrl = SlidingModeController(p, gains)

    def closed_loop(x):
        _, sdot_r = ctrl.sliding_variable(x)
        m_s, f_s = ctrl.sliding_model(x)
        return np.array(dynamics(x, -(f_s + sdot_r) / m_s, p))  # s' = 0

    jac = np.empty((4, 4))
    for j in range(4):
        dx = np.zeros(4)
        dx[j] = FD_EPS
        jac[:, j] = (closed_loop(dx) - closed_loop(-dx)) / (2 * FD_EPS)
    s_row = np.array([gains.lambda_a, gains.lambda_u, gains.alpha_a, gains.alpha_u])
    return np.linalg.eigvals(_restricted_to_surface(jac, s_row))


def _sorted(ev):
    return ev[np.lexsort((ev.imag, ev.real))]


# Computed here with the +15 % model (param_error 0.15): published gains give
# {-1, +-5.4447j}; lambda_u = 3 gives {-1.6636 +- 4.8018j, -1.1479}.  The
# issue's +-5.88j is the value for the nominal parameters (param_error 0):
# {-1, +-5.8793j}.  With lambda_a/alpha_a = lambda_u/alpha_u the surface is
# s = (d/dt + 1)(alpha_a theta1 + alpha_u theta2): one real -1, and the
# undamped zero dynamics of alpha_a theta1 + alpha_u theta2 = 0 on the
# conservative model, hence exactly imaginary.
PUBLISHED_SLIDING_EIGS_MODEL = np.array([-1.0, -5.44470465j, 5.44470465j])
PUBLISHED_SLIDING_EIGS_NOMINAL = np.array([-1.0, -5.87927766j, 5.87927766j])
DEMO_SLIDING_EIGS_MODEL = np.array(
    [-1.66364488 - 4.80184612j, -1.66364488 + 4.80184612j, -1.1478917]
)
# The expected values above are printed to 8 decimals.
PRINTED_ATOL = 1e-7


class TestSlidingDynamics:
    @pytest.mark.parametrize("lambda_u", [1.0, 3.0])
    def test_controller_linearisation_matches_hand_written_one(self, lambda_u):
        gains = ControllerGains(lambda_u=lambda_u)
        assert_allclose(
            _sorted(sliding_eigenvalues_of_controller(PAPER_MODEL, gains)),
            _sorted(sliding_eigenvalues_exact(PAPER_MODEL, gains)),
            atol=EIG_FD_ATOL,
        )

    def test_published_gains_are_only_marginally_stable(self):
        ev = sliding_eigenvalues_exact(PAPER_MODEL, ControllerGains())
        assert_allclose(ev.real.max(), 0.0, atol=EIG_EXACT_ATOL)  # an undamped pair
        assert_allclose(_sorted(ev), _sorted(PUBLISHED_SLIDING_EIGS_MODEL), atol=PRINTED_ATOL)
        ev_nominal = sliding_eigenvalues_exact(PAPER_PLANT, ControllerGains())
        assert_allclose(
            _sorted(ev_nominal), _sorted(PUBLISHED_SLIDING_EIGS_NOMINAL), atol=PRINTED_ATOL
        )

    def test_demo_gains_are_stable(self):
        ev = sliding_eigenvalues_exact(PAPER_MODEL, ControllerGains(lambda_u=3.0))
        assert ev.real.max() < -1.0
        assert_allclose(_sorted(ev), _sorted(DEMO_SLIDING_EIGS_MODEL), atol=PRINTED_ATOL)


# -- construction: defaults, refusals, the scenario's settings -------------------------


def test_defaults_are_the_papers_100_hz_smc_ann_at_set_point_zero():
    """Defaults of the docstring: smc-ann, the paper's 100 Hz controller (dt = 10 ms),
    theta1_ref = 0; the same outputs as with every setting given explicitly."""
    default = SlidingModeController(PAPER_MODEL)
    explicit = SlidingModeController(
        PAPER_MODEL, ControllerGains(), "smc-ann", dt=0.01, theta1_ref=0.0
    )
    assert default.variant is Variant.SMC_ANN
    assert default.dt == 0.01 and default.theta1_ref == 0.0
    # theta1 = 0 is the default set-point: e1 = 0, so s = lambda_u theta2 at rest
    assert default.sliding_variable((0.0, 0.1, 0.0, 0.0))[0] == pytest.approx(0.1, abs=1e-15)
    for x in np.random.default_rng(24).uniform(-0.3, 0.3, (5, 4)).tolist():
        assert default.step(x) == explicit.step(x)  # the adaptation integrates with dt


@pytest.mark.parametrize("variant", ["pid", "SMC-ANN", ""])
def test_unknown_variant_is_refused_naming_the_known_ones(variant):
    from controllers import ControllerError

    with pytest.raises(ControllerError) as info:
        SlidingModeController(PAPER_MODEL, variant=variant)
    assert str(info.value) == f"unknown controller {variant!r}; known: smc-sgn, smc-sat, smc-ann"


def test_from_scenario_takes_its_step_set_point_gains_or_the_given_gains():
    scenario = make_scenario("demo", controller="smc-ann", step=0.005, theta1_ref=0.2, t_end=1.0)
    ctrl = SlidingModeController.from_scenario(scenario)
    assert ctrl.dt == 0.005 and ctrl.theta1_ref == 0.2 and ctrl.variant is Variant.SMC_ANN
    assert ctrl.gains == scenario.params == ControllerGains(lambda_u=3.0)  # the demo preset
    assert ctrl.model == scenario.controller_model()
    other = ControllerGains(lambda_u=2.0, eta=50.0)
    assert SlidingModeController.from_scenario(scenario, other).gains == other
    # the step is the adaptation's dt: the same outputs as a controller built by hand
    by_hand = SlidingModeController(
        scenario.controller_model(), scenario.params, "smc-ann", dt=0.005, theta1_ref=0.2
    )
    for x in np.random.default_rng(25).uniform(-0.3, 0.3, (5, 4)).tolist():
        assert ctrl.step(x) == by_hand.step(x)


def test_sliding_model_of_other_parameters_is_their_closed_form():
    """``params`` replaces the controller's own model (the true plant, for instance)."""
    ctrl = SlidingModeController(PAPER_MODEL, ControllerGains())
    plant = PAPER_PLANT.with_values(c1=0.0, c2=0.0)
    for x in np.random.default_rng(26).uniform(-1.0, 1.0, (10, 4)).tolist():
        got = ctrl.sliding_model(x, plant)
        expected = paper_ms_fs(x[1], x[2], x[3], 0.1, 1.0, _as_dict(plant, mirror=True))
        assert_allclose(got, expected, rtol=CLOSED_FORM_RTOL, atol=CLOSED_FORM_ATOL)
        assert got[0] != ctrl.sliding_model(x)[0]  # not the 15 %-off model's


def test_gains_take_numbers_zero_where_nonnegative_and_refuse_bools_and_text():
    """The rules of the gain table: zeta, delta and eta may be 0 (>= 0), not below;
    a bool or a text is not a gain (bool is an int in Python)."""
    from controllers import ControllerError

    gains = ControllerGains(zeta=0.0, delta=0.0, eta=0, alpha_u=0.0)
    assert (gains.zeta, gains.delta, gains.eta, gains.alpha_u) == (0.0, 0.0, 0, 0.0)
    with pytest.raises(ControllerError, match=r"^gain delta must be >= 0, got -1e-300$"):
        ControllerGains(delta=-1e-300)
    for value in (True, "0.4", None):
        with pytest.raises(ControllerError) as info:
            ControllerGains(phi=value)
        assert str(info.value) == f"gain phi must be a finite number, got {value!r}"


def test_the_gain_field_helper_files_each_argument_under_its_key():
    """``_gain`` builds every field of ControllerGains at import, where a mutation tester
    cannot switch a mutant on; called here, its default and metadata are checked."""
    from dataclasses import fields

    from controllers.gains import ControllerGains, _gain

    f = _gain("eta", "a weight", "1/s", "positive")
    assert f.default == 200.0  # the paper's eta: the default is the published gain of the name
    assert dict(f.metadata) == {"description": "a weight", "unit": "1/s", "rule": "positive"}
    assert all(set(f.metadata) == {"description", "unit", "rule"} for f in fields(ControllerGains))


def test_the_controller_fmu_and_the_master_build_one_controller_model():
    """The controller's model rule is written once (furuta_model.controller_model): the
    controller FMU's model, from the ``*_hat`` parameters the master gives it, is the
    master's own (model_estimate), torque limit and friction scale included.  Oracle:
    the rule stated here (m2 l1 l2 I1 I2 scaled, g, tau_max, omega_c kept, the damping
    and the Coulomb friction zero) on a plant where each of them differs from its default."""
    from types import SimpleNamespace

    from furuta_fmus.SmcAnnController import TABLE, parameter_values
    from furuta_fmus.SmcAnnController.model import ControllerModel

    plant = PendulumParameters(
        c1=0.01, c2=0.002, g=9.8, tau_max=0.3, fc1=0.005, fc2=0.0002, omega_c=0.02
    )
    model = plant.model_estimate(0.15)
    expected = {
        "m2": plant.m2 * 1.15,
        "l1": plant.l1 * 1.15,
        "l2": plant.l2 * 1.15,
        "I1": plant.I1 * 1.15,
        "I2": plant.I2 * 1.15,
        "g": 9.8,
        "tau_max": 0.3,
        "omega_c": 0.02,
        "c1": 0.0,
        "c2": 0.0,
        "fc1": 0.0,
        "fc2": 0.0,
    }
    assert {n: getattr(model, n) for n in expected} == expected
    values = parameter_values(Variant.SMC_ANN, ControllerGains(), 0.0, 0.01, model)
    assert set(values) == set(TABLE.parameters)
    fmu = SimpleNamespace(**values)
    assert ControllerModel.build_model(fmu) == ""
    assert fmu._controller.model == model


# -- a finite state where the law overflows -------------------------------------------------


@pytest.mark.parametrize("z", [0.0, 0.3, -1.0, 7.5, 38.5, -38.6, 40.0, 1e10, 1e150, -1e150])
def test_the_gaussian_is_its_formula_up_to_its_zero(z):
    """Where the guard does not cut in, the Gaussian is exp(-z^2/2) to the bit: the
    arithmetic of every ordinary run is unchanged."""
    assert rbf.gaussian(z) == math.exp(-0.5 * z**2)


@pytest.mark.parametrize("z", [math.nextafter(1e150, math.inf), -1e154, 1e200, math.inf])
def test_the_gaussian_beyond_its_zero_is_the_ieee_value_without_overflow(z):
    """Beyond |z| > 1e150 the Gaussian is 0.0, the value IEEE arithmetic gives (numpy's
    power overflows to inf, exp(-inf) = 0.0: the native edition's C), where Python's
    ``z ** 2`` raises OverflowError from |z| ~ 1.3e154 on."""
    with np.errstate(over="ignore"):
        ieee = float(np.exp(-0.5 * np.float64(z) ** 2))
    assert rbf.gaussian(z) == ieee == 0.0
    if math.isfinite(z) and abs(z) > 1.35e154:
        with pytest.raises(OverflowError):
            _ = z**2
    assert rbf.activations(z, rbf.rbf_centres(0.4), rbf.rbf_widths(0.4)) == (0.0,) * 7


@pytest.mark.parametrize("variant", list(Variant))
def test_a_finite_state_where_the_outputs_overflow_is_a_divergence_with_the_weights_kept(variant):
    """omega1 = 1e200: finite, M_s finite and nonzero, but f_s (omega1^2 terms) is not, and
    s / w squared exceeds the largest double.  compute and step raise ControlDivergence
    (not OverflowError) naming the state and the outputs; the weights stay as they were;
    controllers.law.problem, which the native edition runs, gives the same code."""
    from controllers import ControlDivergence, SingularControlError, law

    model = PendulumParameters().model_estimate(0.15)
    ctl = SlidingModeController(model, ControllerGains(), variant)
    ctl.step((0.01, 0.02, -0.01, 0.03))
    weights = ctl.weights
    assert (variant is Variant.SMC_ANN) == any(w != 0.0 for w in weights)
    huge = (0.0, 0.2, 1e200, 0.0)
    for call in (ctl.compute, ctl.step):
        with pytest.raises(ControlDivergence) as refused:
            call(huge)
        assert not isinstance(refused.value, SingularControlError)
        assert str(refused.value).startswith(
            "control law's output is not finite at the measured state (0.0, 0.2, 1e+200, 0.0): "
            "tau = nan, s = "
        )
        assert ctl.weights == weights
    args = (ctl.weights, variant.code, 0.0, ctl.dt, ctl.gains, model)
    assert law.problem(huge, *args) == law.OUTPUT_NOT_FINITE
    assert law.problem((0.01, 0.02, -0.01, 0.03), *args) == 0
    assert law.problem((0.0, math.nan, 0.0, 0.0), *args) == law.NOT_FINITE


def test_an_infinite_sliding_variable_with_a_finite_torque_is_a_divergence():
    """theta1 = 1e308 with lambda_a = 2: s overflows to inf while tau stays finite (theta1
    enters s only, and sat(s / phi) is 1): no control output, as the C's finite_outputs
    has it, though the torque alone would pass."""
    from controllers import ControlDivergence, law

    model = PendulumParameters().model_estimate(0.15)
    ctl = SlidingModeController(model, ControllerGains(lambda_a=2.0), Variant.SMC_SAT)
    x = (1e308, 0.0, 0.0, 0.0)
    out = law.control(x, ctl.weights, Variant.SMC_SAT.code, 0.0, ctl.dt, ctl.gains, model)
    assert math.isfinite(out[0]) and out[1] == math.inf
    with pytest.raises(ControlDivergence, match="s = inf"):
        ctl.compute(x)
