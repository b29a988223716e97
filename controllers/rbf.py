"""Gaussian radial-basis-function compensator of the sliding mode controller.

Eq. (9): d_hat(s) = W^T Psi(s), with seven Gaussians
psi_j(s) = exp(-1/2 ((s - c_j) / w_j)^2), where w_j is the standard deviation.
Eq. (10): dW/dt = eta s Psi(s), integrated with the controller's sampling
period (explicit Euler: W <- W + dt eta s Psi(s)).

Written in the subset of Python that the native controller FMU's C is
translated from (:mod:`controllers.law`).

Centres and widths are those of the paper's Fig. 2 ("Applied Example"):
centres phi * [-1/4, -1/20, -1/40, 0, 1/40, 1/20, 1/4] and widths
psi * [1/2, 1/5, 1/5, 1/15, 1/5, 1/5, 1/2].
"""

from __future__ import annotations

from math import exp

CENTRE_FRACTIONS = (-1 / 4, -1 / 20, -1 / 40, 0.0, 1 / 40, 1 / 20, 1 / 4)
WIDTH_FRACTIONS = (1 / 2, 1 / 5, 1 / 5, 1 / 15, 1 / 5, 1 / 5, 1 / 2)


def rbf_centres(phi: float) -> tuple[float, ...]:
    """Centres c_j of the Gaussians [same unit as s], from the boundary layer phi."""
    return tuple([phi * f for f in CENTRE_FRACTIONS])


def rbf_widths(psi: float) -> tuple[float, ...]:
    """Standard deviations w_j of the Gaussians [same unit as s], from psi."""
    return tuple([psi * f for f in WIDTH_FRACTIONS])


#: |z| beyond which the Gaussian exp(-z^2/2) is 0.0: it underflows from |z| ~ 38.6 on, and
#: from about 1.3e154 on Python's ``z ** 2`` raises OverflowError (C's pow gives inf).
GAUSSIAN_ZERO = 1e150


def gaussian(z: float) -> float:
    """exp(-z^2/2) of the distance ``z`` in widths; 0.0 (its value) beyond :data:`GAUSSIAN_ZERO`."""
    return 0.0 if abs(z) > GAUSSIAN_ZERO else exp(-0.5 * z**2)


def activations(s: float, centres, widths) -> tuple[float, ...]:
    """Activation vector Psi(s) of Eq. (9)."""
    return tuple([gaussian((s - c) / w) for c, w in zip(centres, widths)])


def adapt(weights, s: float, psi_s, eta: float, dt: float) -> tuple[float, ...]:
    """One Euler step of the adaptation law Eq. (10): W + dt eta s Psi(s)."""
    k = dt * eta * s
    return tuple([w + k * a for w, a in zip(weights, psi_s)])


def evaluate(weights, psi_s) -> float:
    """Network output d_hat = W^T Psi(s), Eq. (9), summed from the first unit on.

    A loop, not ``sum()``: Python 3.12 made ``sum`` of floats compensated, and the
    native controller FMU computes this sum in C, term after term.
    """
    total = 0.0
    for w, a in zip(weights, psi_s):
        total = total + w * a
    return total
