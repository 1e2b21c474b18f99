# SPDX-License-Identifier: MIT
"""Tip pressure of an ellipse or spheroid by a least-squares fit over each tip cap.

The P1 pressure at the tip vertex is the noisiest surface value: the irregular fan of cells at
the pole moves it by several per cent from mesh to mesh (spec 05 §10; measured at r_e = 6,
R = 10a: −6.0/−3.6 % at the two tips with h_tip = b/64, +1.0/+23 % at b/32). On an ellipsoid in
a linear flow Jeffery's surface pressure is exactly a quadratic form in the unit outward normal,
``p − p0 = 4μ Σ_j Ч_j0 Λ_jj − (8μ/(a1 a2 a3)) n·Λ_s·n`` (spec 05 §3.3; 2D: ``μ(c − nᵀQn)``,
§3.6). Near the tip n = n1 e1 + n_⊥ (tip frame), and with ``n1² = 1 − |n_⊥|²`` that form is spanned
by ``{1, n1 n2, n1 n3, n2², n2 n3, n3²}`` (2D: ``{1, n1 n2, n2²}``), whose constant is the tip
value. :class:`TipFit` fits the owned P1 surface values on the cap ``|n_⊥| < cap`` of each tip
to that basis (global normal equations) and evaluates it at the tip: a linear functional of the
surface pressure, exact for the unconfined Newtonian solution on any cap and a second-order
expansion in the normal otherwise (confinement, shear-thinning). Measured with the Jeffery rate
imposed at φ = π/4 (shear, R = 10a, h_surface = b/3; error of the two tips against the exact
−15.534 at r_e = 6 and −4.411 at r_e = 2):

==========================================  =================  =================
mesh                                        P1 vertex          fit, cap 0.5
==========================================  =================  =================
r_e = 6, h_tip = b/32, growth 0.3 (151k)    +1.0 % / +23.3 %   −0.8 % / +1.0 %
r_e = 6, h_tip = b/64 (164k DOFs)           −6.0 % / −3.6 %    +1.3 % / +0.3 %
r_e = 6, h_tip = b/128 (174k DOFs)          +0.04 % / −0.4 %   −0.1 % / −0.2 %
r_e = 2, h_tip = b/20, h_s = 0.3b, g = 0.5  +15.4 % / −15.1 %  +2.1 % / +4.0 %
==========================================  =================  =================

The cap ``|n_⊥| < 0.5`` (normal within 30° of the axis; 14–80 vertices on these meshes) is the
tip region the tip refinement covers; larger caps reach coarser cells (cap 0.9 at r_e = 2:
+4.1/+4.5 %; at r_e = 6, b/32: +0.7/+3.0 %), smaller ones average too few vertices (cap 0.3 at
b/32: +2.8/+23 %, the pole vertex dominating).
"""

from mpi4py import MPI

import numpy as np

__all__ = ["CAP", "TipFit"]

CAP = 0.5
"""Default cap: surface vertices with ``|n_⊥| < 0.5`` (normal within 30° of the tip axis)."""


def _basis(n):
    """Fit basis at tip-frame normals n (N, d): columns 1, n1·n_⊥, the quadratics of n_⊥."""
    if n.shape[1] == 2:
        return np.column_stack([np.ones(len(n)), n[:, 0] * n[:, 1], n[:, 1] ** 2])
    n1, n2, n3 = n.T
    return np.column_stack([np.ones(len(n)), n1 * n2, n1 * n3, n2 * n2, n2 * n3, n3 * n3])


class TipFit:
    """Linear functionals ``p_tip,k = Σ_i w_ki p_i`` over the owned surface pressures (collective).

    Args:
        points: owned surface points of the pressure values (N, d), on the ellipsoid
            ``Σ x_j²/a_j² = 1`` (e.g. ``StokesProblem.surface_x``).
        semi_axes: (a, b) or (a, b, b), the tips at ±a e1.
        comm: the mesh communicator.
        cap: largest ``|n_⊥|`` of a fitted vertex (0 < cap ≤ 1).

    Attributes:
        counts: global number of fitted vertices per tip (2,).

    Raises:
        ValueError: bad cap, or a cap with too few vertices for the fit (every rank).
    """

    def __init__(self, points, semi_axes, comm, *, cap=CAP):
        if not 0.0 < cap <= 1.0:
            raise ValueError(f"tip fit cap: expected 0 < cap ≤ 1, found {cap}")
        x = np.asarray(points, dtype=float).reshape(-1, len(semi_axes))
        axes = np.asarray(semi_axes, dtype=float)
        n = x / axes**2
        n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), np.finfo(float).tiny)
        self.comm = comm
        self.rows, self.basis, self.inverse, counts = [], [], [], []
        for sign in (1.0, -1.0):  # tip +a e1, then −a e1 (ParticleMesh.tips)
            t = sign * n  # tip frame: the tip normal is +e1 (the reflection keeps the basis)
            rows = np.flatnonzero((t[:, 0] > 0) & (np.linalg.norm(t[:, 1:], axis=1) < cap))
            B = _basis(t[rows])
            G = comm.allreduce(B.T @ B, op=MPI.SUM)
            count = comm.allreduce(len(rows), op=MPI.SUM)
            if count < 2 * B.shape[1] or np.linalg.cond(G) > 1e12:
                raise ValueError(f"tip fit: {count} surface vertices on the cap |n_⊥| < {cap} "
                                 f"of the tip {sign * axes[0]:+g} e1; the fit needs at least "
                                 f"{2 * B.shape[1]} spread over it (refine the tip)")
            self.rows.append(rows)
            self.basis.append(B)
            self.inverse.append(np.linalg.inv(G))
            counts.append(count)
        self.counts = np.array(counts)

    def coefficients(self, p_surface):
        """Fitted coefficients (2, n_basis) of owned surface values (one allreduce)."""
        p = np.asarray(p_surface)
        local = np.array([B.T @ p[r] for r, B in zip(self.rows, self.basis, strict=True)])
        moments = self.comm.allreduce(local, op=MPI.SUM)
        return np.array([G @ m for G, m in zip(self.inverse, moments, strict=True)])

    def __call__(self, p_surface):
        """Fitted tip values (2,) of owned surface values ``p_surface`` (N,), same gauge."""
        return self.coefficients(p_surface)[:, 0]

    def smoothed(self, p_surface):
        """A copy of ``p_surface`` with each cap's values replaced by the fitted ones.

        The surface extremes of this field do not see the pole outlier (the exact surface
        minimum over a shear orbit of r_e = 6 is the tip value; the P1 vertex minimum on the
        b/32 mesh is 23 % below it, at one pole).
        """
        out = np.array(p_surface, dtype=float, copy=True)
        for r, B, c in zip(self.rows, self.basis, self.coefficients(p_surface), strict=True):
            out[r] = B @ c
        return out
