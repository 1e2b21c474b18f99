# SPDX-License-Identifier: MIT
"""The shear-thinning fibre's response table: outer-Newton solves once, every streamline after.

Spec 07 §2.4 and §5 item 8: along a streamline the shear-thinning (GNF) fibre FEA of the
dissertation's Section 7.1.2.2 solves a nonlinear Stokes problem at every RK4 stage. With the
streamlines of the main job sampled at Δt ≤ 0.02/max‖L‖ (up to 2·10⁴ nodes) that is ≈ 10⁵ SNES
solves per streamline and angle. Two exact properties of the problem reduce it to a table:

1. **The rotation part of L does not matter.** Write the local far-field gradient as
   ``L_loc = D + W`` (D symmetric trace-free, W = [[0, −w], [w, 0]]). The rigid rotation
   ``u = W x`` has no rate of strain, so the viscosity field, the stress and the pressure of the
   problem with far field ``L_loc`` and fibre rotation ω are those of the far field D with the
   fibre rotating at ω − w, for *any* generalised Newtonian law (γ̇ depends on D only). The
   torque-free rotation is therefore ``θ' = w + ω_D(D)`` and the surface pressure that of D.
2. **D has two parameters**: ``D = d [[cos 2χ, sin 2χ], [sin 2χ, −cos 2χ]]`` (d ≥ 0, χ the
   angle of its stretching axis from the fibre axis, γ̇ = 2d). The ellipse's mirror symmetry
   about its axis maps χ → −χ, ω_D → −ω_D and leaves the surface-pressure extremes unchanged
   (the locations mirror, y → −y); D has period π in χ. So χ ∈ [0, π/2] suffices.

For a pure power law the problem is homogeneous — velocity ∝ d, stress and pressure ∝ m dⁿ — so
``ω_D / γ̇`` and ``p / (μ(γ̇) γ̇)`` are functions of χ alone; the regularisation rate γ̇_ε (or a
Carreau law's λ) breaks this only where γ̇ ≈ γ̇_ε. The table therefore holds the
non-dimensional response ``ω̂ = ω_D/γ̇``, ``P̂ = p/(μ(γ̇) γ̇)`` (surface min, max, tip mean; gauge:
far-field mean 0) on a grid of χ × log γ̇, each entry one outer-Newton solve of
:class:`fenicsvoid.fibre.stokes.NonlinearStokes` at ``ScaledLaw(law, γ̇)`` (warm-started along
χ); it is evaluated by a periodic cubic spline in χ on the symmetric extension (period π) and
linearly in log γ̇, clamped to the table's rate range (outside it the hats of the nearest rate
are used: exact for a pure power law). The *surface field* is interpolated and its extremes
taken afterwards, so a minimum that moves along the surface with χ is followed (interpolating
the minimum itself would smooth its kinks). A monotone (PCHIP) interpolant was tried first: it
flattens every node value at its extrema in χ and left 2e-3 of max ``|p|`` at n = 1 with 33 nodes.

At n = 1 the table reproduces the superposition of :class:`fenicsvoid.fibre.stokes.Superposition`
up to the interpolation in χ (tests/test_coupling_gnf_response.py measures it); for n < 1 it is
compared with the direct outer Newton at every RK4 stage
(:meth:`fenicsvoid.coupling.fibre_fem.FibreFEA.along_streamline_gnf`) on a short path.

Choices the spec leaves open:

* ``angles = 33`` nodes on [0, π/2] (Δχ = 2.8°); rate nodes from candidates one per half
  decade of the streamlines' γ̇ range, kept only where the law's local power index changes
  (:meth:`ResponseTable.rate_nodes`), at most :data:`MAX_RATES`; the lowest rate at least
  :data:`RATE_FLOOR` × the highest (below it the hats of the floor are used; there the fibre's
  pressure differences are ≤ (10⁻³)ⁿ of the largest ones).
* Built over the ensemble's sub-communicators: each rate row is cut into one block of χ nodes
  per group, the blocks dealt round robin to the groups (each with its own mesh and
  factorisation, warm-starting along its block) and all-gathered; the blocks are checked to
  share their surface nodes (:meth:`ResponseTable.from_rows`).
"""

import dataclasses
import math

import numpy as np

from fenicsvoid import kinematics

__all__ = ["LOCAL_INDEX_TOLERANCE", "MAX_RATES", "RATE_FLOOR", "ResponseTable", "decompose",
           "strain"]

MAX_RATES = 9
"""At most this many rate nodes (log-spaced) in the table."""

RATE_FLOOR = 1e-3
"""The table's lowest rate relative to its highest."""

LOCAL_INDEX_TOLERANCE = 0.01
"""A new rate node where the law's local power index changes by more than this."""


def strain(chi, d=1.0):
    """``D = d [[cos 2χ, sin 2χ], [sin 2χ, −cos 2χ]]`` (..., 2, 2)."""
    c, s = np.cos(2 * np.asarray(chi)), np.sin(2 * np.asarray(chi))
    d = np.asarray(d, dtype=float)
    return d[..., None, None] * np.stack([np.stack([c, s], -1), np.stack([s, -c], -1)], -2)


def decompose(L_loc):
    """``(w, d, χ)`` of local gradients (..., 2, 2): rotation rate, strain magnitude and angle.

    ``L_loc`` is made trace-free first; ``D = d [[cos 2χ, sin 2χ], [sin 2χ, −cos 2χ]]`` with
    χ ∈ (−π/2, π/2], ``w = (L21 − L12)/2``.
    """
    L = kinematics.deviatoric(np.asarray(L_loc, dtype=float))
    w = 0.5 * (L[..., 1, 0] - L[..., 0, 1])
    a, b = 0.5 * (L[..., 0, 0] - L[..., 1, 1]), 0.5 * (L[..., 0, 1] + L[..., 1, 0])
    return w, np.hypot(a, b), 0.5 * np.arctan2(b, a)


def _same_nodes(a, b):
    if a.shape != b.shape or np.abs(a - b).max() > 1e-9 * np.abs(a).max():
        raise RuntimeError("response table: rows or blocks were computed on different fibre "
                           "meshes (surface nodes differ); build every one with the same mesh "
                           "sizes and group size")


@dataclasses.dataclass
class ResponseTable:
    """Non-dimensional GNF fibre response on χ × log γ̇ nodes (module docstring).

    Attributes:
        law: the viscosity law (:mod:`fenicsvoid.rheology`).
        chi: (K,) angles on [0, π/2].
        rates: (J,) shear rates γ̇ = 2d (1/s), increasing.
        omega: (J, K) ω_D/γ̇.
        surface: (J, K, n) surface pressure p/(μ(γ̇) γ̇) at the n pressure nodes of the fibre
            surface (gauge: far-field mean 0).
        points: (n, 2) those nodes (m, local frame); tips: the indices of the two tip nodes.
        solves: outer-Newton solves made; ``snes_iterations``, ``outer_iterations``: their sums.
    """

    law: object
    chi: np.ndarray
    rates: np.ndarray
    omega: np.ndarray
    surface: np.ndarray
    points: np.ndarray
    tips: np.ndarray
    solves: int = 0
    snes_iterations: int = 0
    outer_iterations: int = 0

    # ------------------------------------------------------------------ construction
    @staticmethod
    def rate_nodes(rates, law=None, *, floor=RATE_FLOOR, max_rates=MAX_RATES, newtonian=False,
                   tolerance=LOCAL_INDEX_TOLERANCE):
        """Rate nodes for the streamlines' ``rates``: where the law stops being one power law.

        Candidates are log-spaced, one per half decade over [max(min rate, floor·max), max];
        a candidate is kept only if the law's local power index ``n(γ̇) = 1 + d ln μ/d ln γ̇``
        over [γ̇/30, 30 γ̇] (the rates on the fibre surface around a far-field γ̇) differs by
        more than ``tolerance`` from its value at the last kept node: between such nodes the
        law is the same power law and the hats are the same (module docstring). A regularised
        power law far above its γ̇_ε thus needs one node, a Carreau law several.
        """
        r = np.asarray(rates, dtype=float)
        r = r[np.isfinite(r) & (r > 0)]
        if r.size == 0:
            raise ValueError("rates: expected positive shear rates to tabulate, found none")
        hi = float(r.max())
        if newtonian or (law is not None and law.newtonian):
            return np.array([hi])
        lo = max(float(r.min()), floor * hi)
        count = max(2, math.ceil(2 * math.log10(hi / lo)) + 1) if hi > lo else 1
        candidates = np.geomspace(lo, hi, count)
        if law is None:
            return candidates[:max_rates]

        def index(g):
            g = np.asarray(g, dtype=float)
            lo_, hi_ = np.asarray(law.viscosity(g / 1.01)), np.asarray(law.viscosity(g * 1.01))
            return 1.0 + np.log(hi_ / lo_) / np.log(1.01 ** 2)

        kept = [candidates[0]]
        for c in candidates[1:]:
            window = np.geomspace(c / 30.0, c * 30.0, 13)
            ref = index(np.geomspace(kept[-1] / 30.0, kept[-1] * 30.0, 13))
            if np.abs(index(window) - ref).max() > tolerance:
                kept.append(c)
        if len(kept) == 1 and hi > lo:
            kept = [lo, hi] if np.abs(index(lo) - index(hi)) > tolerance else [hi]
        if len(kept) > max_rates:
            kept = list(np.geomspace(kept[0], kept[-1], max_rates))
        return np.array(kept)

    @staticmethod
    def solve_row(fea, law, rate, chi, *, options=None, torque_tolerance=1e-8):
        """One rate row: outer-Newton solves at every χ (collective over ``fea.comm``).

        Args:
            fea: :class:`fenicsvoid.coupling.fibre_fem.FibreFEA`.
            law: viscosity law.
            rate: γ̇ (1/s) of the row.
            chi: (K,) angles.
            options: SNES options.
            torque_tolerance: outer-Newton tolerance relative to μ_ref γ̇_ref a².

        Returns:
            dict of (K,) ``omega`` (ω_D/γ̇), (K, n) ``surface`` (p/(μ(γ̇) γ̇) at the n surface
            pressure nodes, gauge far-field mean 0), (n, 2) ``points`` (m, local frame, sorted
            by polar angle), the tip node indices ``tips`` and the iteration counts; the
            surface arrays are gathered on the communicator's rank 0 (None elsewhere).
        """
        from fenicsvoid.fibre import stokes

        pr = fea.problem
        scaled = stokes.ScaledLaw(law, float(rate))
        gnf = stokes.NonlinearStokes(pr, fea.sup, scaled, options=options,
                                     torque_tolerance=torque_tolerance * fea.r_e ** 2)
        omegas, fields = [], []
        outer, guess, omega = 0, None, None
        for c in chi:
            L_nd = strain(c, 0.5)                       # γ̂ = 1
            omega0 = fea.velocity(L_nd)[2] if omega is None else omega
            om, w, its = gnf.solve(L_nd, np.atleast_1d(omega0), guess)
            guess, omega = w, float(om[0])
            outer += its
            omegas.append(omega)
            fields.append(pr.surface_pressure(w) - pr.gauge(w))
        # the hats are in units of μ(γ̇)·γ̇ (the scaled law's reference may differ)
        ratio = scaled.reference / float(law.viscosity(float(rate)))
        comm = fea.comm
        x = comm.gather(np.asarray(pr.surface_x)[:, :2] * fea.b, root=0)
        values = comm.gather(np.array(fields).reshape(len(chi), -1) * ratio, root=0)
        row = {"omega": np.asarray(omegas), "outer": outer, "snes": gnf.snes_iterations,
               "solves": len(chi), "surface": None, "points": None, "tips": None}
        if comm.rank == 0:
            x, values = np.vstack(x), np.hstack(values)
            order = np.argsort(np.arctan2(x[:, 1], x[:, 0]))
            x, values = x[order], values[:, order]
            row.update(surface=values, points=x,
                       tips=np.array([int(np.argmax(x[:, 0])), int(np.argmin(x[:, 0]))]))
        return row

    @staticmethod
    def join(parts):
        """One row from :meth:`solve_row` results on consecutive blocks of χ nodes."""
        first = parts[0]
        for p in parts[1:]:
            _same_nodes(first["points"], p["points"])
        return {"omega": np.concatenate([p["omega"] for p in parts]),
                "surface": np.vstack([p["surface"] for p in parts]),
                "points": first["points"], "tips": first["tips"],
                "outer": sum(p["outer"] for p in parts), "snes": sum(p["snes"] for p in parts),
                "solves": sum(p["solves"] for p in parts)}

    @classmethod
    def from_rows(cls, law, chi, rates, rows):
        """Assemble a table from :meth:`solve_row` results (one per rate, in rate order).

        Raises:
            RuntimeError: the rows were computed on different surface nodes.
        """
        points = rows[0]["points"]
        for r in rows[1:]:
            _same_nodes(points, r["points"])
        return cls(law=law, chi=np.asarray(chi, float), rates=np.asarray(rates, float),
                   omega=np.array([r["omega"] for r in rows]),
                   surface=np.array([r["surface"] for r in rows]), points=points,
                   tips=rows[0]["tips"], solves=int(sum(r["solves"] for r in rows)),
                   snes_iterations=int(sum(r["snes"] for r in rows)),
                   outer_iterations=int(sum(r["outer"] for r in rows)))

    # ------------------------------------------------------------------ evaluation
    def _interpolants(self):
        if getattr(self, "_cache", None) is None:
            from scipy.interpolate import CubicSpline

            chi = self.chi
            # one period [−π/2, π/2] of the symmetric extension: ω odd, the surface field even
            # (its mirror image is only needed for the locations, see evaluate)
            ext = np.concatenate([-chi[:0:-1], chi])
            w = self.omega.copy()
            w[:, 0] = w[:, -1] = 0.0                    # ω_D(0) = ω_D(π/2) = 0 by symmetry
            omega = np.concatenate([-w[:, :0:-1], w], axis=1)
            v = self.surface
            surface = np.concatenate([v[:, :0:-1], v], axis=1)
            self._cache = (CubicSpline(ext, omega, axis=1, bc_type="periodic"),
                           CubicSpline(ext, surface, axis=1, bc_type="periodic"))
        return self._cache

    def _rate_weights(self, rate):
        lr = np.log(self.rates)
        r = np.clip(rate, self.rates[0], self.rates[-1])
        if len(lr) == 1:
            z = np.zeros(len(r), dtype=int)
            return z, z, np.zeros(len(r))
        pos = np.interp(np.log(r), lr, np.arange(len(lr)))
        j0 = np.minimum(np.floor(pos).astype(int), len(lr) - 2)
        return j0, j0 + 1, pos - j0

    def angular_velocity(self, L_loc):
        """θ' (1/s) of the torque-free fibre in local gradients (..., 2, 2) (numpy)."""
        L_loc = np.asarray(L_loc, dtype=float)
        shape = L_loc.shape[:-2]
        w, d, chi = decompose(L_loc.reshape(-1, 2, 2))
        rate = 2.0 * d
        j0, j1, f = self._rate_weights(np.where(rate > 0, rate, self.rates[0]))
        table = self._interpolants()[0](np.abs(chi))          # (J, N)
        cols = np.arange(len(chi))
        hat = (1 - f) * table[j0, cols] + f * table[j1, cols]
        return (w + np.sign(chi) * rate * hat).reshape(shape)

    def evaluate(self, L_loc, *, chunk=2048):
        """θ' and the surface-pressure extremes for local gradients (N, 2, 2) (numpy, local).

        The surface field is interpolated (χ: periodic cubic spline, log γ̇: linear) and its
        extremes taken, so a minimum that moves along the surface with χ is followed.

        Returns:
            dict of (N,) ``omega`` (θ', 1/s, rotation included), ``min``, ``max``, ``tip``
            (Pa, far-field mean 0; ``tip`` the mean of the two tip nodes) and (N, 2)
            ``x_min``, ``x_max`` (m, local frame).
        """
        L_loc = np.asarray(L_loc, dtype=float).reshape(-1, 2, 2)
        N = len(L_loc)
        _, d, chi = decompose(L_loc)
        rate = 2.0 * d
        safe = np.where(rate > 0, rate, self.rates[0])
        scale = np.where(rate > 0, rate * np.asarray(self.law.viscosity(safe), dtype=float),
                         0.0)
        j0, j1, f = self._rate_weights(safe)
        interp = self._interpolants()[1]
        out = {"omega": self.angular_velocity(L_loc), "min": np.empty(N), "max": np.empty(N),
               "tip": np.empty(N), "x_min": np.empty((N, 2)), "x_max": np.empty((N, 2))}
        for s in range(0, N, chunk):
            e = slice(s, min(N, s + chunk))
            table = interp(np.abs(chi[e]))                       # (J, n_e, n)
            cols = np.arange(table.shape[1])
            field = (1 - f[e])[:, None] * table[j0[e], cols] + f[e][:, None] * table[j1[e], cols]
            field *= scale[e][:, None]
            kmin, kmax = field.argmin(axis=1), field.argmax(axis=1)
            out["min"][e], out["max"][e] = field[cols, kmin], field[cols, kmax]
            out["tip"][e] = field[:, self.tips].mean(axis=1)
            out["x_min"][e], out["x_max"][e] = self.points[kmin], self.points[kmax]
        flip = chi < 0                                 # mirror image: y → −y (module docstring)
        out["x_min"][flip, 1] *= -1
        out["x_max"][flip, 1] *= -1
        return out
