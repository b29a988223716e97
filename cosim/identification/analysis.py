"""What the recording determines: the Jacobian at the optimum, its singular values, the errors.

The terms of the equations of motion (:mod:`furuta_model.dynamics`)::

    a = I1 + m2 l1^2   (M11 at theta2 = 0)      b = I2 + m2 l2^2   (M22)
    c = m2 l1 l2       (the coupling M12 / cos) d = m2 g l2        (gravity)
    e = m2 l2^2        (the sin^2 part of M11, the centrifugal terms)

    (a + e S^2) th1'' + c C th2'' + 2 e S C th1' th2' - c S th2'^2
        + c1 th1' + fc1 tanh(th1'/omega_c) = tau
    c C th1'' + b th2'' - e S C th1'^2 - d S + c2 th2' + fc2 tanh(th2'/omega_c) = 0

With ``tau = 0`` both equations are homogeneous in (a, b, c, d, e, c1, c2,
fc1, fc2): multiplying all of them by one factor k leaves the motion as it
is.  In the plant's own parameters that factor is m2, I1, I2, c1, c2, fc1 and
fc2 scaled together, with l1, l2 and g unchanged (a ... e are then all scaled
by k).  A free swing therefore fixes only the ratios of those seven; the
lengths it does fix, since l2 = g e / d and l1 = l2 c / e.  A measured torque
breaks the homogeneity and fixes the scale.  Independently of torque, (l1, l2,
g, m2) -> (k l1, k l2, k g, m2 / k^2) leaves a ... e unchanged: g and the
lengths are never all determined together.

:func:`analyse` finds such directions numerically, without being told: the
Jacobian of the residuals with respect to the unknowns (each relative to its
scale), its columns normalised, has a singular value near zero for each
combination the data cannot see.  The right singular vector names the
parameters that move in it; they are reported as not determined.  The
standard errors and correlations of the others come from
``s^2 (J^T J)^-1`` with ``s^2`` the residuals' variance: they assume white
measurement noise, and a model error that correlates the residuals makes
them too small.
"""

from __future__ import annotations

import math

import numpy as np
from furuta_model import PendulumParameters

from cosim.variables import INITIAL_STATE_NAMES

from .fit import DIFF_STEP, SCALE_SET, Problem, scale_structurally_free

#: A singular value of the column-normalised Jacobian below this is a direction
#: the data does not see: a structural symmetry gives one at the finite-difference
#: error (about 1e-8 here), a parameter that the data merely weakly determines one
#: of 1e-3 or more (a collinearity index 1/sigma of 1000).
NULL_SINGULAR_VALUE = 1e-5
#: A parameter takes part in an unseen direction when its component in the unit
#: vector of that direction (in the scaled unknowns) exceeds this.
NULL_COMPONENT = 0.05
#: The unseen direction is "the scale" when its cosine with the scaling is above this.
SCALE_COSINE = 0.99

#: Fitted parameters correlated beyond this are named in the summary: the data
#: determines them, but mostly as a combination (their errors move together).
STRONG_CORRELATION = 0.99


def terms(p: PendulumParameters) -> dict:
    """The terms a ... e of the equations of motion (module docstring) [kg.m2, N.m]."""
    return {
        "a": p.I1 + p.m2 * p.l1**2,
        "b": p.I2 + p.m2 * p.l2**2,
        "c": p.m2 * p.l1 * p.l2,
        "d": p.m2 * p.g * p.l2,
        "e": p.m2 * p.l2**2,
    }


def jacobian(problem: Problem, z: np.ndarray) -> np.ndarray:
    """Central-difference Jacobian of the residuals over the whole recording, in z."""
    cols = []
    for j in range(len(z)):
        h = DIFF_STEP * max(abs(z[j]), 1.0)
        up, down = z.copy(), z.copy()
        up[j] += h
        down[j] = max(z[j] - h, problem.lower[j])
        cols.append((problem.residuals(up) - problem.residuals(down)) / (up[j] - down[j]))
    return np.column_stack(cols)


def analyse(problem: Problem, z: np.ndarray) -> dict:
    """Identifiability, standard errors and correlations at the optimum ``z``.

    Returns
    -------
    dict
        ``singular_values`` (of the column-normalised Jacobian), ``collinearity_index``
        (1 / the smallest), ``undetermined`` (names in an unseen direction),
        ``determined``, ``only_ratios`` (the unseen direction is the scale of
        :data:`SCALE_SET`), ``structural_scale`` (the equations alone say so),
        ``standard_errors`` and ``correlations`` (by name; None where undetermined),
        ``directions`` (each unseen direction's components by name),
        ``strongly_correlated`` (fitted names with a correlation beyond
        :data:`STRONG_CORRELATION` with another).
    """
    names = (*problem.names, *INITIAL_STATE_NAMES)
    r = problem.residuals(z)
    jac = jacobian(problem, z)
    norms = np.linalg.norm(jac, axis=0)
    norms[norms == 0.0] = 1.0
    _, sv, vt = np.linalg.svd(jac / norms, full_matrices=False)
    # Each unseen direction in the unknowns themselves (each relative to its
    # scale, the initial state in rad and rad/s): J (v / norms) = 0.
    null = []
    for k in range(len(sv)):
        if sv[k] < NULL_SINGULAR_VALUE:
            v = vt[k] / norms
            null.append(v / np.linalg.norm(v))
    undetermined = {names[j] for v in null for j in range(len(v)) if abs(v[j]) > NULL_COMPONENT}
    # The scaling of SCALE_SET: each of its fitted unknowns changes by the same
    # relative amount.
    scale = np.array([z[j] if names[j] in SCALE_SET else 0.0 for j in range(len(z))])
    only_ratios = False
    if null and np.linalg.norm(scale) > 0.0:
        unit = scale / np.linalg.norm(scale)
        only_ratios = any(abs(float(v @ unit)) > SCALE_COSINE for v in null)
    if only_ratios:  # the whole scaled set, also a member that moves little in the vector
        undetermined |= {n for n in problem.names if n in SCALE_SET}
    undetermined = sorted(undetermined, key=names.index)
    dof = max(1, len(r) - len(z))
    s2 = float(r @ r) / dof
    cov_z = s2 * np.linalg.pinv(jac.T @ jac, rcond=1e-12)
    sd = np.sqrt(np.clip(np.diag(cov_z), 0.0, None))
    physical = sd * problem.scale
    errors, correlations = {}, {}
    fitted = [n for n in problem.names]
    for i, n in enumerate(names):
        errors[n] = None if n in undetermined else float(physical[i])
    for i, n in enumerate(fitted):
        correlations[n] = {}
        for j, m in enumerate(fitted):
            if n in undetermined or m in undetermined or sd[i] == 0.0 or sd[j] == 0.0:
                correlations[n][m] = None
            else:
                correlations[n][m] = float(cov_z[i, j] / (sd[i] * sd[j]))
    strongly = sorted(
        {
            n
            for n in fitted
            for m in fitted
            if m != n
            and correlations[n][m] is not None
            and abs(correlations[n][m]) > STRONG_CORRELATION
        },
        key=names.index,
    )
    return {
        "singular_values": [float(s) for s in sv],
        "strongly_correlated": strongly,
        "collinearity_index": float(1.0 / sv[-1]) if sv[-1] > 0 else math.inf,
        "undetermined": list(undetermined),
        "determined": [n for n in names if n not in undetermined],
        "only_ratios": bool(only_ratios),
        "structural_scale": scale_structurally_free(problem),
        "directions": [
            {names[j]: float(v[j]) for j in range(len(v)) if abs(v[j]) > NULL_COMPONENT}
            for v in null
        ],
        "standard_errors": errors,
        "correlations": correlations,
        "residual_std": math.sqrt(s2),
    }


__all__ = ["SCALE_SET", "analyse", "jacobian", "scale_structurally_free", "terms"]
