# SPDX-License-Identifier: MIT
"""The FEA fibre path: the 2D single-fibre FEA driven by L(t), p(t) along a streamline.

Spec 07 §2.4, Eqs. (5.90)–(5.94): a rigid ellipse in a circular fluid domain of radius m·a, mesh
fixed in the fibre frame, far field ``u_loc = Rᵀ u_ψ + (Rᵀ L_ψ R) ΔX`` (BC1), pressure gauge from
p_ψ (BC2), rigid no-slip fibre (BC3), fibre velocity from zero net force and torque. The
problem is that of :mod:`fenicsvoid.fibre.stokes` (public API only: :class:`StokesProblem`,
:class:`Superposition`, :class:`NonlinearStokes`, :class:`ScaledLaw`; meshes from
:func:`fenicsvoid.fibre.geometry.ellipse_in_disk`); lengths in units of b there, which leaves
the angular velocity (1/s) and the pressure (Pa = μ × rate) unchanged.

* **Newtonian** (spec 07 §2.4 "efficient exact form"): one factorisation and the unit solutions
  of :class:`Superposition` serve the whole ensemble (every streamline, every angle). Everything
  along a path is then numpy on small matrices, vectorised over angles and times:
  ``c = coefficients(L_loc)``, ``Ẏ = −R⁻¹ F_L c``, ``θ' = Ẏ3``; the surface pressure is the same
  combination of the unit pressures (``far_p``, ``rigid_p``, gauges), and its extremes over the
  distributed surface dofs are reduced over the communicator once per path.
* **Shear-thinning**: the outer Newton of :class:`NonlinearStokes` (SNES at given rotation,
  Newton on the torque) at every RK4 stage; non-dimensionalised with a fixed reference rate per
  streamline, γ̇_ref = the mean of γ̇_ψ over the path (``ScaledLaw(law, γ̇_ref)``; the law is
  then evaluated at the true local rate). Warm start (``predictor=True``): the previous stage's
  solution w_prev and rotation ω_prev, shifted by the *Newtonian* response to the change of
  the far field and of the rotation, ``w0 = w_prev + w_N(L, ω0) − w_N(L_prev, ω_prev)`` with
  ``ω0 = ω_prev + ω_N(L) − ω_N(L_prev)`` (ω_N the superposition's torque-free rotation; w_N
  linear in the boundary data, so w0 satisfies the new Dirichlet data exactly and the SNES
  starts at the new far field). In 2D the shear-thinning θ' stays close to the Newtonian one
  (dissertation L4494–4512), so ω0 is nearly converged and most stages need one outer
  iteration. ``predictor=False`` is the plain warm start (previous w and ω).

Choices the spec leaves open:

* Gauge: the mean pressure over the far-field circle equals p_ψ (the fibre module's gauge,
  spec 05 §5 [CHOICE]; the dissertation pins one outer node, (5.94)).
* Translation: by central symmetry the fibre centre moves with the streamline (``u_c = u_ψ``);
  the computed ``Ẏ1, Ẏ2`` (≈ 0, rounding of the mesh) are reported in ``info``, not applied.
* The surface points and tip markers are those of :class:`StokesProblem` (P1 pressure dofs);
  "at the tip" as :data:`fenicsvoid.coupling.frames.TIP_FRACTION`.
* Domain size: the circle radius is ``R = radius_factor · a`` (the fibre module's
  ``domain_factor``). The dissertation's domain factor m of Eqs. 7.7–7.9 corresponds to
  ``R = m a / 2`` (:data:`fenicsvoid.coupling.effective_domain.RADIUS_PER_DOMAIN_FACTOR`; with
  R = m a our FEA reproduces none of Eq. 7.7 and does not stall at all for m ≥ 2.7, with
  R = m a/2 it reproduces Eq. 7.7 within 2 % for m ≤ 4, see that module). Default
  ``radius_factor = 2`` (m = 4, spec 07 §3) and the fibre scene's 2D sizes (tip 0.025 b,
  surface 0.1 b, far 3 b, growth 0.2); the dilute comparison uses a large radius.
"""

import math
import time

from mpi4py import MPI

import numpy as np

from fenicsvoid import kinematics
from fenicsvoid.coupling import frames
from fenicsvoid.fibre import geometry, stokes
from fenicsvoid.jeffery import orbits

__all__ = ["DEFAULT_SIZES", "FibreFEA", "along_streamline_table"]

DEFAULT_SIZES = geometry.MeshSizes(tip=0.025, surface=0.1, far=3.0, growth=0.2)
"""2D mesh sizes in units of b (the fibre scene's 2D defaults)."""


class FibreFEA:
    """One fibre mesh, problem and Newtonian factorisation on ``comm`` (collective).

    Args:
        comm: communicator of the fibre problem (a sub-communicator of an ensemble).
        aspect_ratio: r_e = a/b.
        semi_major: a, m (only scales the reported surface points).
        radius_factor: R/a of the circular fluid domain (dissertation m = 2 R/a).
        sizes: :class:`fenicsvoid.fibre.geometry.MeshSizes` (units of b).
        options: PETSc options of the Newtonian solver.
    """

    def __init__(self, comm, *, aspect_ratio=6.0, semi_major=42e-6, radius_factor=2.0,
                 sizes=DEFAULT_SIZES, options=None):
        if not radius_factor > 1:
            raise ValueError(f"radius_factor: expected R/a > 1, found {radius_factor!r}")
        start = time.perf_counter()
        self.comm = comm
        self.r_e, self.a = float(aspect_ratio), float(semi_major)
        self.b = self.a / self.r_e
        self.radius_factor = float(radius_factor)
        self.pmesh = geometry.ellipse_in_disk(comm, self.r_e, 1.0, self.radius_factor * self.r_e,
                                              sizes)
        self.problem = stokes.StokesProblem(self.pmesh)
        self.sup = stokes.Superposition(self.problem, options=options)
        B = self.sup.basis.reshape(len(self.sup.basis), -1).T
        self._basis_pinv = np.linalg.pinv(B)                       # (3, 4)
        self._mobility = -np.linalg.solve(self.sup.resistance, self.sup.far_forces)  # (3, 3)
        self.setup_time = comm.allreduce(time.perf_counter() - start, op=MPI.MAX)

    @property
    def dofs(self):
        """Global number of dofs of the fibre problem."""
        return self.problem.dofs

    # ------------------------------------------------------------------ Newtonian kernels
    def coefficients(self, L_loc):
        """Coefficients (..., 3) of trace-free local gradients (..., 2, 2) in the unit basis."""
        L_loc = kinematics.deviatoric(L_loc)
        return L_loc.reshape(L_loc.shape[:-2] + (4,)) @ self._basis_pinv.T

    def velocity(self, L_loc):
        """Force- and torque-free Ẏ = (U1, U2, θ') (..., 3) for local gradients (..., 2, 2)."""
        return self.coefficients(L_loc) @ self._mobility.T

    def angular_velocity(self, L2, theta):
        """θ' (rad/s) of the fibre at angle θ in the in-plane gradient L2 (Newtonian FEA)."""
        L_loc = kinematics.local_gradient(L2, orbits.planar_rotation(theta))
        return self.velocity(L_loc)[..., 2]

    def surface_extremes(self, L_loc):
        """Min, max and tip surface pressure per unit viscosity for local gradients (N, 2, 2).

        Collective. Gauge: far-field mean 0.

        Returns:
            dict of ``min``, ``max``, ``tip`` (N,) (1/s × μ = Pa) and ``x_min``, ``x_max``
            (N, 2) local points (m).
        """
        sup, pr = self.sup, self.problem
        L_loc = np.asarray(L_loc, dtype=float).reshape(-1, 2, 2)
        c = self.coefficients(L_loc)                 # (N, 3)
        Y = c @ self._mobility.T                     # (N, 3)
        P = sup.far_p @ c.T + sup.rigid_p @ Y.T      # (n_local, N)
        P -= (c @ sup.far_gauge + Y @ sup.rigid_gauge)[None, :]
        N = len(L_loc)
        if P.shape[0]:
            kmin, kmax = np.argmin(P, axis=0), np.argmax(P, axis=0)
            cols = np.arange(N)
            local = (P[kmin, cols], pr.surface_x[kmin], P[kmax, cols], pr.surface_x[kmax])
        else:
            local = (np.full(N, math.inf), np.zeros((N, 2)), np.full(N, -math.inf),
                     np.zeros((N, 2)))
        tips = np.zeros(N)
        for k in pr.tip_local:                       # mean of the two tips
            if k >= 0:
                tips += 0.5 * P[k]
        tips = self.comm.allreduce(tips, op=MPI.SUM)
        gathered = self.comm.allgather(local)
        mins = np.array([g[0] for g in gathered])
        maxs = np.array([g[2] for g in gathered])
        rmin, rmax = np.argmin(mins, axis=0), np.argmax(maxs, axis=0)
        cols = np.arange(N)
        x_min = np.array([gathered[r][1][k] for k, r in enumerate(rmin)]) * self.b
        x_max = np.array([gathered[r][3][k] for k, r in enumerate(rmax)]) * self.b
        return {"min": mins[rmin, cols], "max": maxs[rmax, cols], "tip": tips,
                "x_min": x_min, "x_max": x_max}

    # ------------------------------------------------------------------ paths
    def along_streamline(self, line, *, theta0=None, viscosity, stride=1):
        """Newtonian FEA orbits and surface pressures of all angles along a streamline.

        Args:
            line: :class:`fenicsvoid.coupling.streamlines.Streamline`.
            theta0: (A,) initial angles (rad); default the 13 of spec 07 §2.5.
            viscosity: μ, Pa·s.
            stride: RK4 step in sampling intervals.

        Returns:
            :class:`fenicsvoid.coupling.frames.FibreHistory` (``model = "fea"``).
        """
        mu = float(viscosity)
        if not mu > 0:
            raise ValueError(f"viscosity: expected a positive viscosity (Pa·s), found "
                             f"{viscosity!r}")
        theta0 = frames.default_initial_angles() if theta0 is None else np.atleast_1d(theta0)
        path = frames.GradientPath(line.t, line.L)
        start = time.perf_counter()
        nodes, theta, rate = frames.rk4_angles(self.angular_velocity, theta0, line.t, path,
                                               stride=stride)
        L2 = frames.to_fibre_plane(line.L[nodes])
        L_loc = kinematics.local_gradient(L2[None], orbits.planar_rotation(theta))
        A, M = theta.shape
        ext = self.surface_extremes(L_loc.reshape(-1, 2, 2))
        translation = np.abs(self.velocity(L_loc)[..., :2]).max() if L_loc.size else 0.0
        elapsed = self.comm.allreduce(time.perf_counter() - start, op=MPI.MAX)
        return self._history(line, "fea", theta0, nodes, theta, rate, ext, mu, A, M,
                             {"dofs": self.dofs, "radius_factor": self.radius_factor,
                              "max_translation": float(translation * self.b),
                              "path_time": elapsed, "stride": stride})

    def _history(self, line, model, theta0, nodes, theta, rate, ext, scale, A, M, info):
        return _history(line, model, theta0, nodes, theta, rate, ext, scale, A, M, info,
                        (self.a, self.b))

    def _newtonian_array(self, L_loc, omega):
        """Values of the superposed Newtonian solution w_N(L_loc, (0, 0, ω)) (local array)."""
        c = self.coefficients(L_loc)
        out = omega * self.sup.rigid[2].x.array
        for ck, wk in zip(c, self.sup.far, strict=True):
            out = out + ck * wk.x.array
        return out

    def along_streamline_gnf(self, line, law, *, theta0=None, stride=1, options=None,
                             torque_tolerance=1e-8, predictor=True):
        """Shear-thinning FEA along a streamline: outer Newton at every RK4 stage (collective).

        Args:
            line: :class:`fenicsvoid.coupling.streamlines.Streamline`.
            law: viscosity law (:mod:`fenicsvoid.rheology`), e.g. ``PowerLaw``.
            theta0: (A,) initial angles, rad.
            stride: RK4 step in sampling intervals.
            options: SNES options (prefix ``fenicsvoid_fibre_snes_``).
            torque_tolerance: outer-Newton tolerance relative to μ_ref γ̇_ref a².
            predictor: Newtonian-shifted warm start of w and ω (module docstring).

        Returns:
            :class:`fenicsvoid.coupling.frames.FibreHistory` (``model = "fea_gnf"``).

        Raises:
            fenicsvoid.solvers.SolverError: SNES or outer Newton failure (with the reason).
        """
        theta0 = frames.default_initial_angles() if theta0 is None else np.atleast_1d(theta0)
        pr = self.problem
        rate_ref = float(np.mean(line.gamma_dot))
        if not rate_ref > 0:
            raise ValueError(f"streamline {line.label}: expected a non-zero shear rate for the "
                             f"shear-thinning fibre, found mean γ̇ = {rate_ref}")
        scaled = stokes.ScaledLaw(law, rate_ref)
        gnf = stokes.NonlinearStokes(pr, self.sup, scaled, options=options,
                                     torque_tolerance=torque_tolerance * self.r_e ** 2)
        path = frames.GradientPath(line.t, line.L)
        start = time.perf_counter()
        warm = {"omega": None, "w": None, "L": None, "omega_n": None}
        thetas, rates, exts = [], [], []
        outer = []

        def solve(L2, theta):
            L_loc = kinematics.local_gradient(L2, orbits.planar_rotation(theta)) / rate_ref
            omega_n = float(self.velocity(L_loc)[2])
            guess = warm["w"]
            if warm["omega"] is None:
                omega0 = omega_n
            elif not predictor:
                omega0 = float(warm["omega"][0])
            else:
                omega0 = float(warm["omega"][0]) + omega_n - warm["omega_n"]
                guess = warm["w"].copy()
                guess.x.array[:] += self._newtonian_array(L_loc, omega0) - \
                    self._newtonian_array(warm["L"], float(warm["omega"][0]))
            omega, w, its = gnf.solve(L_loc, np.atleast_1d(omega0), guess)
            outer.append(its)
            warm.update(omega=omega, w=w, L=L_loc, omega_n=omega_n)
            return float(omega[0]) * rate_ref, w

        for th0 in theta0:
            warm.update(omega=None, w=None, L=None, omega_n=None)
            record = {}

            def rate(L2, theta, record=record):
                om, w = solve(L2[0], float(theta[0]))
                record["w"] = w
                return np.array([om])

            def observe(m, t, L2, theta, th_rate, record=record):
                w = record["w"]
                p = pr.surface_pressure(w) - pr.gauge(w)
                record.setdefault("ext", []).append(pr.extremes(p))

            # the record of the node is the solve at the node (the last call before observe)
            nodes, th, rt = frames.rk4_angles(rate, [th0], line.t, path, stride=stride,
                                              observe=observe)
            thetas.append(th[0])
            rates.append(rt[0])
            exts.append(record["ext"])
        A, M = len(theta0), len(nodes)
        ext = {"min": [e["min"] for row in exts for e in row],
               "max": [e["max"] for row in exts for e in row],
               "tip": [float(np.mean(e["tips"])) for row in exts for e in row],
               "x_min": [np.asarray(e["x_min"]) * self.b for row in exts for e in row],
               "x_max": [np.asarray(e["x_max"]) * self.b for row in exts for e in row]}
        ext = {k: np.array(v) for k, v in ext.items()}
        elapsed = self.comm.allreduce(time.perf_counter() - start, op=MPI.MAX)
        scale = scaled.reference * rate_ref
        return self._history(line, "fea_gnf", theta0, nodes, np.array(thetas), np.array(rates),
                             ext, scale, A, M,
                             {"dofs": self.dofs, "radius_factor": self.radius_factor,
                              "reference_rate": rate_ref, "reference_viscosity":
                              scaled.reference, "snes_iterations": gnf.snes_iterations,
                              "outer_iterations": int(np.sum(outer)), "solves": len(outer),
                              "path_time": elapsed, "stride": stride})


def _history(line, model, theta0, nodes, theta, rate, ext, scale, A, M, info, semi_axes):
    """The :class:`frames.FibreHistory` of extremes ``ext`` (per unit ``scale``) on ``nodes``."""
    a, b = semi_axes
    p_stream = line.p[nodes]

    def grid(v):
        return np.asarray(v).reshape((A, M) + np.shape(v)[1:])

    x_min, x_max = grid(ext["x_min"]), grid(ext["x_max"])
    return frames.FibreHistory(
        label=line.label, model=model, theta0=np.asarray(theta0, float), t=line.t[nodes],
        index=nodes, x=line.x[nodes], p_stream=p_stream, theta=theta, theta_rate=rate,
        p_min=p_stream + scale * grid(ext["min"]), p_max=p_stream + scale * grid(ext["max"]),
        p_tip=p_stream + scale * grid(ext["tip"]), x_min=x_min, x_max=x_max,
        min_at_tip=frames.at_tip(x_min, a), max_at_tip=frames.at_tip(x_max, a),
        semi_axes=(a, b), info=info)


def along_streamline_table(line, table, *, theta0=None, stride=1, semi_axes=(42e-6, 7e-6),
                           info=None):
    """Shear-thinning FEA orbits and pressures along a streamline from a response table.

    The RK4 of :func:`frames.rk4_angles` with θ' and the surface-pressure extremes of
    :class:`fenicsvoid.coupling.gnf_response.ResponseTable` (numpy, no communication; every
    angle and node at once).

    Args:
        line: :class:`fenicsvoid.coupling.streamlines.Streamline`.
        table: :class:`fenicsvoid.coupling.gnf_response.ResponseTable`.
        theta0: (A,) initial angles (rad); default the 13 of spec 07 §2.5.
        stride: RK4 step in sampling intervals.
        semi_axes: (a, b) of the fibre the table was built for, m.
        info: extra entries of the history's ``info``.

    Returns:
        :class:`fenicsvoid.coupling.frames.FibreHistory` (``model = "fea_gnf"``).
    """
    theta0 = frames.default_initial_angles() if theta0 is None else np.atleast_1d(theta0)
    path = frames.GradientPath(line.t, line.L)
    start = time.perf_counter()

    def rate(L2, theta):
        L_loc = kinematics.local_gradient(L2, orbits.planar_rotation(theta))
        return table.angular_velocity(L_loc)

    nodes, theta, rt = frames.rk4_angles(rate, theta0, line.t, path, stride=stride)
    L2 = frames.to_fibre_plane(line.L[nodes])
    L_loc = kinematics.local_gradient(L2[None], orbits.planar_rotation(theta))
    A, M = theta.shape
    ext = table.evaluate(L_loc.reshape(-1, 2, 2))
    extra = {"table_rates": len(table.rates), "table_angles": len(table.chi),
             "path_time": time.perf_counter() - start, "stride": stride}
    extra.update(info or {})
    return _history(line, "fea_gnf", theta0, nodes, theta, rt, ext, 1.0, A, M, extra,
                    semi_axes)
