# SPDX-License-Identifier: MIT
"""The tip-cap fit of the surface pressure (:mod:`fenicsvoid.fibre.tip`).

Jeffery's surface pressure on an ellipsoid is a quadratic form in the normal (spec 05 §3.3,
§3.6), so the fit must return the exact tip value from exact surface values, for any flow, any
point set spread over the cap and any split of the points over the ranks.
"""

from mpi4py import MPI

import numpy as np
import pytest

from fenicsvoid import kinematics
from fenicsvoid.fibre.tip import TipFit
from fenicsvoid.jeffery import pressure


def _surface_points(axes, n, seed):
    """Random points on the ellipsoid, clustered towards the tips, this rank's share."""
    rng = np.random.default_rng(seed)
    d = len(axes)
    v = rng.standard_normal((n, d))
    v[:, 0] *= 4.0  # more points near ±e1
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    x = v * np.asarray(axes)
    x /= np.sqrt(np.sum(x**2 / np.asarray(axes) ** 2, axis=1, keepdims=True))
    comm = MPI.COMM_WORLD
    return np.array_split(x, comm.size)[comm.rank]


@pytest.mark.parametrize("flow", ["SS", "UA", "PST"])
def test_fit_is_exact_for_jeffery_spheroid(flow):
    axes = np.array([6.0, 1.0, 1.0])
    L = kinematics.deviatoric(kinematics.velocity_gradient(flow))
    Z = kinematics.rotation_matrix(0.4, -1.2, 0.3)
    L_loc = kinematics.local_gradient(L, Z)
    x = _surface_points(axes, 3000, 1)
    p = pressure.surface_pressure(x, L_loc, axes, surface_tol=1e-8) if len(x) else np.zeros(0)
    fit = TipFit(x, axes, MPI.COMM_WORLD)
    exact = float(pressure.spheroid_tip_pressure(L_loc, axes))
    np.testing.assert_allclose(fit(p), [exact, exact], rtol=1e-10)
    # the fitted caps reproduce exact data: smoothing changes nothing
    np.testing.assert_allclose(fit.smoothed(p), p, atol=1e-10 * abs(exact))
    assert fit.counts.min() > 12


def test_fit_is_exact_for_the_2d_ellipse():
    axes = np.array([6.0, 1.0])
    L_loc = np.array([[0.1, 1.0], [-0.3, -0.1]])
    x = _surface_points(axes, 2000, 2)
    p = pressure.ellipse_surface_pressure(x, L_loc, axes, surface_tol=1e-8)
    exact = pressure.ellipse_pressure_extrema(L_loc, axes).p_tip
    np.testing.assert_allclose(TipFit(x, axes, MPI.COMM_WORLD)(p), [exact, exact], rtol=1e-10)


def test_fit_refuses_a_bare_cap():
    axes = np.array([6.0, 1.0, 1.0])
    x = _surface_points(axes, 40, 3)
    x = x[np.abs(x[:, 0]) < 5.0]  # nothing near the tips
    with pytest.raises(ValueError, match="tip fit"):
        TipFit(x, axes, MPI.COMM_WORLD)
    with pytest.raises(ValueError, match="cap"):
        TipFit(x, axes, MPI.COMM_WORLD, cap=1.5)
