# SPDX-License-Identifier: MIT
"""RK4 orientation integration in 3D (:func:`fenicsvoid.fibre.motion.integrate`)."""

import numpy as np
from scipy.linalg import expm

from fenicsvoid import kinematics
from fenicsvoid.fibre import motion


def test_rk4_rotation_about_a_fixed_body_axis():
    """Constant body rate Ψ̇: Z(t) = Z0 exp(t [Ψ̇]×) exactly; RK4 is fourth order, and every
    state handed to the rate function, the inner stages included, is a rotation (Zᵀ L Z of
    the stage states Z + h k has a trace otherwise, which the superposition refuses)."""
    omega = np.array([0.3, -0.7, 0.5])
    Z0 = kinematics.rotation_matrix(0.4, -1.1, 0.2)
    defects = []

    def rate(Z):
        defects.append(np.abs(Z.T @ Z - np.eye(3)).max())
        return omega, {}

    W = motion._skew(omega)
    errors = []
    for dt in (0.2, 0.1):
        orb = motion.integrate(rate, Z0, dt=dt, t_end=2.0, stall_tolerance=1e-12)
        errors.append(np.abs(orb.Z[-1] - Z0 @ expm(2.0 * W)).max())
    assert max(defects) < 1e-13
    assert errors[1] < 2e-6
    # measured 1.37e-5 → 8.7e-7 (×15.9, fourth order); stage defects 1.3e-15 (the raw stage
    # state Z + (dt/2) k is 7e-3 off orthogonal at dt = 0.2)
    assert errors[0] / errors[1] > 12.0
