# SPDX-License-Identifier: MIT
"""The shear-thinning fibre's response table (fenicsvoid.coupling.gnf_response).

* the decomposition L_loc = D(χ, d) + W(w) is exact and inverts :func:`strain`;
* at n = 1 the table equals the superposition of the Newtonian FEA: θ' to the spline's
  interpolation error (measured 1.5e-7 of max |θ'| with 33 nodes, 1.7e-6 with 17; the
  tolerance is 1e-5 with 17), the surface-pressure extremes at χ > 0 to 1e-4 of max |p|, and at
  χ < 0 (evaluated through the mirror image) to the mesh's own mirror asymmetry, which is
  measured here from the superposition itself (≈ 2e-3 on this mesh) plus 1e-4;
* a rigid rotation added to the far field only adds its rate to θ' and leaves the pressures
  unchanged (exact for any GNF law: the rotation has no rate of strain);
* for a power law the table reproduces a direct outer-Newton solve at gradients between its
  nodes and at another magnitude (homogeneity: p ∝ m γ̇ⁿ, θ' ∝ γ̇), within the spline error.

The fibre mesh is coarser than the scene's (tip 0.1 b) so that a table row takes seconds.
"""

from mpi4py import MPI

import numpy as np
import pytest

from fenicsvoid import rheology
from fenicsvoid.coupling import fibre_fem
from fenicsvoid.coupling import gnf_response as gr
from fenicsvoid.fibre import geometry, stokes

SIZES = geometry.MeshSizes(tip=0.1, surface=0.3, far=3.0, growth=0.3)


@pytest.fixture(scope="module")
def fea():
    return fibre_fem.FibreFEA(MPI.COMM_WORLD, radius_factor=2.0, sizes=SIZES)


def _gradients(n, seed, scale=30.0):
    L = np.random.default_rng(seed).normal(size=(n, 2, 2)) * scale
    L[:, 1, 1] = -L[:, 0, 0]
    return L


def _table(fea, law, rates, K):
    chi = np.linspace(0.0, 0.5 * np.pi, K)
    rows = [gr.ResponseTable.solve_row(fea, law, r, chi) for r in rates]
    rows = MPI.COMM_WORLD.bcast(rows if MPI.COMM_WORLD.rank == 0 else None, root=0)
    # the surface arrays live on rank 0; the counts are the same everywhere
    return gr.ResponseTable.from_rows(law, chi, rates, rows)


def test_decompose_inverts_strain():
    rng = np.random.default_rng(3)
    chi = rng.uniform(-0.5 * np.pi, 0.5 * np.pi, 50)
    d = rng.uniform(0.1, 10.0, 50)
    w = rng.normal(size=50)
    W = np.zeros((50, 2, 2))
    W[:, 0, 1], W[:, 1, 0] = -w, w
    w2, d2, chi2 = gr.decompose(gr.strain(chi, d) + W)
    assert np.allclose(w2, w, rtol=0, atol=1e-13)
    assert np.allclose(d2, d, rtol=1e-13)
    assert np.allclose(chi2, chi, rtol=0, atol=1e-12)
    assert np.allclose(np.sqrt(2 * np.sum(gr.strain(chi, d) ** 2, axis=(1, 2))), 2 * d)


def test_newtonian_table_is_the_superposition(fea):
    law = rheology.Newtonian(817.0)
    table = _table(fea, law, [50.0], 17)
    L = _gradients(120, 1)
    ev = table.evaluate(L)
    omega = fea.velocity(L)[:, 2]
    ext = fea.surface_extremes(L)
    assert np.abs(ev["omega"] - omega).max() <= 1e-5 * np.abs(omega).max()
    _, _, chi = gr.decompose(L)
    pos = chi > 0
    # the mesh's mirror asymmetry: the superposition at D(χ) and at its mirror image D(−χ)
    _, d, _ = gr.decompose(L)
    mirror = fea.surface_extremes(gr.strain(-chi, d))
    for key in ("min", "max", "tip"):
        ref = 817.0 * ext[key]
        scale = np.abs(ref).max()
        err = np.abs(ev[key] - ref) / scale
        asym = np.abs(817.0 * mirror[key] - 817.0 * fea.surface_extremes(gr.strain(chi, d))[key])
        assert err[pos].max() <= 1e-4, key
        assert err[~pos].max() <= (asym / scale).max() + 1e-4, key


def test_rotation_only_shifts_the_angular_velocity(fea):
    law = rheology.PowerLaw(1.0, 0.5, 1e-6)
    table = _table(fea, law, [1.0], 9)
    L = _gradients(40, 2, scale=1.0)
    w = np.random.default_rng(4).normal(size=40)
    W = np.zeros_like(L)
    W[:, 0, 1], W[:, 1, 0] = -w, w
    a, b = table.evaluate(L), table.evaluate(L + W)
    assert np.allclose(b["omega"] - a["omega"], w, rtol=0, atol=1e-12)
    for key in ("min", "max", "tip"):       # the same D up to rounding of the decomposition
        assert np.allclose(a[key], b[key], rtol=1e-12, atol=1e-12 * np.abs(a[key]).max())


def test_power_law_table_against_direct_solves(fea):
    """n = 0.5: direct outer Newton at other magnitudes and with a rotation, at the χ nodes.

    Homogeneity (θ' ∝ γ̇, p ∝ m γ̇ⁿ) and the rotation argument are exact, so the table and the
    direct solve agree to the solver tolerances there. Between the nodes the spline's error adds
    (measured on this mesh at n = 0.5: 5e-3 of the tip pressure with 17 nodes; the scene's 33
    nodes are ≈ 16× closer by the spline's fourth order): ``scripts/bench_multiscale.py``.
    """
    n, m = 0.5, 1.0e4
    law = rheology.PowerLaw(m, n, 1e-6)
    table = _table(fea, law, [10.0], 9)
    W = np.zeros((2, 2, 2))
    W[:, 0, 1], W[:, 1, 0] = -0.3, 0.3
    L = gr.strain(table.chi[[2, 5]], np.array([0.7, 2.6])) + W   # γ̇ = 1.4, 5.2 1/s
    ev = table.evaluate(L)
    for k, Lk in enumerate(L):
        _, d, _ = gr.decompose(Lk)
        rate = 2.0 * d
        scaled = stokes.ScaledLaw(law, rate)
        solver = stokes.NonlinearStokes(fea.problem, fea.sup, scaled,
                                        torque_tolerance=1e-8 * fea.r_e ** 2)
        om, w, _ = solver.solve(Lk / rate, np.atleast_1d(fea.velocity(Lk / rate)[2]))
        p = fea.problem.surface_pressure(w) - fea.problem.gauge(w)
        e = fea.problem.extremes(p)
        scale = scaled.reference * rate
        assert ev["omega"][k] == pytest.approx(om[0] * rate, rel=1e-6)
        assert ev["tip"][k] == pytest.approx(np.mean(e["tips"]) * scale, rel=1e-6)
        assert ev["min"][k] == pytest.approx(e["min"] * scale, rel=1e-6)
        assert ev["max"][k] == pytest.approx(e["max"] * scale, rel=1e-6)
