# SPDX-License-Identifier: MIT
"""Planar Newtonian extrudate swell (spec 07 §7 V5) by the kinematic iteration FS1, 2 ranks.

Reference: creeping planar Newtonian extrudate swell without surface tension or gravity swells
to h_jet/H ≈ 1.19 (Tanner, Engineering Rheology, 2nd ed. 2000). Numerical studies of the same
problem report values close to it — e.g. the singular-FE method of Georgiou & Boudouvis, Int. J.
Numer. Meth. Fluids 29 (1999) 363 (the dissertation cites it for the method, its ref. [346],
L6148–6152, without a number) and the spectral/hp ALE study of Claus, Cantwell & Phillips,
arXiv:1408.5167 — but their digits were not checked here. A four-digit value (1.1863) quoted
for Georgiou & Boudouvis in earlier notes could not be verified against the
paper and is not used: the test holds the spec's ±1 % around 1.19.
"""

from mpi4py import MPI

import numpy as np
import pytest

from fenicsvoid import rheology
from fenicsvoid.deposition import fields, free_surface, geometry, problems

H, U = 1.0, 1.0          # half width (mm), mean die velocity (mm/s)
SWELL_REFERENCE = 1.19  # ≈ literature value (module docstring)


def _swell(law, factor):
    sizes = geometry.MeshSizes(bulk=H / 8, corner=H / 60, surface=H / 20,
                               growth=0.25).scaled(factor)
    fmesh = geometry.swell_mesh(MPI.COMM_WORLD, H, 5.0, 10.0, sizes)
    flow = problems.swell_flow(fmesh, law, U)
    surfaces, history = free_surface.iterate(flow, length_scale=H, relaxation=0.7,
                                             max_iterations=40)
    return flow, surfaces[0], history


@pytest.fixture(scope="module")
def newtonian():
    return _swell(rheology.Newtonian(1.0), 1.5)


def test_newtonian_swell_ratio(newtonian):
    """FS1 converges to a streamline surface with the literature swell ratio.

    Measured (lip H/40, surface H/13, 8.9e3 dofs): 1.1883 (−0.14 % from 1.19); on the 1.5×
    finer mesh 1.1870 (scripts/bench_deposition.py). The spec asks ±1 % (V5).
    """
    flow, top, history = newtonian
    ratio = top.points[-1, 1] / H
    assert ratio == pytest.approx(SWELL_REFERENCE, rel=1e-2)
    # the jet has become a plug: flat over its last 2H
    tail = top.points[top.points[:, 0] > 8.0]
    assert np.ptp(tail[:, 1]) < 2e-3 * H
    # kinematic condition: length-weighted RMS of u·n/|u| (measured 3.1e-4) at the fixed point
    assert history.residual[-1] < 1e-3
    assert history.move[-1] < 1e-4
    # mass: what enters the die leaves through the jet end; nothing crosses the free surface
    Q = U * H
    assert flow.boundary_flux(geometry.OUTLET) == pytest.approx(Q, rel=1e-3)
    assert abs(flow.boundary_flux(geometry.FREE)) < 1e-3 * Q
    # plug flow far downstream: u = Q/h_jet across the jet end
    u, _ = flow.split()
    y = np.linspace(0.0, 0.98 * ratio * H, 9)
    (uv,), found = fields.evaluate_functions(flow.mesh, [u], np.column_stack([0 * y + 9.9, y]))
    assert found.all()
    assert np.abs(uv[:, 0] - Q / (ratio * H)).max() < 2e-3 * U


def test_shear_thinning_swells_less(newtonian):
    """A power-law melt (n = 0.45) swells less than a Newtonian one (flatter die profile).

    Measured on the same mesh: 1.0327 against 1.1883.
    """
    _, top_n, _ = newtonian
    flow, top_pl, hist = _swell(rheology.PowerLaw(1.0, 0.45, 1e-3 * 3.0), 1.5)
    assert flow.snes_iterations > 0
    newt, pl = top_n.points[-1, 1] / H, top_pl.points[-1, 1] / H
    assert hist.residual[-1] < 1e-3
    assert 1.0 < pl < newt - 0.1
