# SPDX-License-Identifier: MIT
"""Analytic 2D macro flows that implement the macro-flow interface (spec 07 §2, §7 V6).

The interface (shared with :mod:`fenicsvoid.deposition`) is duck-typed: ``comm``,
``evaluate(points) -> (u, grad_u, p, found)``, ``zone(points)``, ``inlet``, ``exit_x``,
``print_speed``, ``capillary_entrance_y``, ``nozzle_exit_y``; frame of spec 07 §9.5 (x along the
substrate, y up), SI units, ``grad_u[k, i, j] = ∂u_i/∂x_j``.

Flows (all exact creeping-flow solutions, so ∇p = μ∇²u holds):

* :class:`PoiseuilleChannel`: plane Poiseuille flow along +x between walls y = 0 and y = W,
  ``u = 1.5 U (1 − (2s/W)²)``, ``s = y − W/2``, ``dp/dx = −12 μ U/W²`` (spec 07 §7 V1). The
  streamlines are straight lines, the residence time to ``x = exit_x`` is ``exit_x/u(y)``.
* :class:`SolidRotation`: ``u = ω e_z × (x − x_c)``, p constant (∇²u = 0); closed circles of
  period 2π/ω (V6a).
* :class:`LinearFlow`: homogeneous ``u = u0 + L (x − x0)`` with trace-free L, p constant
  (∇²u = 0). ``LinearFlow.stagnation(ε, ...)`` is the plane stagnation flow
  ``u = (εx, −εy)``, which turns a downward inflow onto +x like the deposition flow (stream
  function ``ψ = εxy``); ``LinearFlow.simple_shear`` is ``u_x = γ̇ y``.

Choices the spec leaves open:

* The analytic flows have no nozzle: :meth:`zone` returns ``"capillary"`` inside the domain of
  definition (channel: 0 ≤ y ≤ W and x ≥ 0; rotation: r ≤ ``radius``; linear flow: the box
  ``bounds``) and ``"outside"`` elsewhere; ``capillary_entrance_y`` and ``nozzle_exit_y`` are
  NaN unless given (then zone crossings are located as for the deposition flow).
* ``evaluate`` is pure numpy (no communication); it is still "collective" in the sense of the
  interface, since every rank computes the same values from the same points.
"""

import math

from mpi4py import MPI

import numpy as np

__all__ = ["LinearFlow", "PoiseuilleChannel", "SolidRotation"]


def _points(points):
    X = np.asarray(points, dtype=float)
    if X.ndim != 2 or X.shape[1] != 2:
        raise ValueError(f"points: expected an (n, 2) array, found shape {X.shape}")
    return X


def _mask(u, grad, p, found):
    u[~found] = np.nan
    grad[~found] = np.nan
    p[~found] = np.nan
    return u, grad, p, found


class _AnalyticFlow:
    """Common attributes of the analytic flows (see the module docstring)."""

    def __init__(self, comm, inlet, exit_x, print_speed, capillary_entrance_y, nozzle_exit_y):
        self.comm = MPI.COMM_WORLD if comm is None else comm
        (x0, y0), (x1, y1) = inlet
        self.inlet = ((float(x0), float(y0)), (float(x1), float(y1)))
        self.exit_x = float(exit_x)
        self.print_speed = float(print_speed)
        self.capillary_entrance_y = float(capillary_entrance_y)
        self.nozzle_exit_y = float(nozzle_exit_y)

    def _inside(self, X):
        raise NotImplementedError

    def zone(self, points):
        """``"capillary"`` inside the flow's domain of definition, ``"outside"`` elsewhere."""
        X = _points(points)
        return np.where(self._inside(X), "capillary", "outside")


class PoiseuilleChannel(_AnalyticFlow):
    """Plane Poiseuille flow along +x between y = 0 and y = W (spec 07 §7 V1).

    Args:
        width: W, m.
        mean_velocity: U, m/s (> 0).
        length: channel length = ``exit_x``, m; the inlet Γ1 is x = 0.
        viscosity: μ, Pa·s.
        inlet_pressure: p at x = 0, Pa.
        comm: MPI communicator (default COMM_WORLD).
    """

    def __init__(self, width, mean_velocity, length, *, viscosity=1.0, inlet_pressure=0.0,
                 comm=None):
        if not (width > 0 and mean_velocity > 0 and length > 0 and viscosity > 0):
            raise ValueError(f"PoiseuilleChannel: expected positive width, mean_velocity, length "
                             f"and viscosity, found {width}, {mean_velocity}, {length}, "
                             f"{viscosity}")
        # Γ1 from the left wall to the right wall looking downstream (+x): y = W to y = 0
        super().__init__(comm, ((0.0, width), (0.0, 0.0)), length, mean_velocity, math.nan,
                         math.nan)
        self.width, self.mean_velocity, self.length = float(width), float(mean_velocity), \
            float(length)
        self.viscosity, self.inlet_pressure = float(viscosity), float(inlet_pressure)

    @property
    def pressure_gradient(self):
        """dp/dx = −12 μ U/W² (Pa/m)."""
        return -12.0 * self.viscosity * self.mean_velocity / self.width ** 2

    def velocity(self, y):
        """u_x(y) = 1.5 U (1 − (2s/W)²), m/s."""
        s = np.asarray(y, dtype=float) - 0.5 * self.width
        return 1.5 * self.mean_velocity * (1.0 - (2.0 * s / self.width) ** 2)

    def shear_rate(self, y):
        """du_x/dy = −12 U s/W², 1/s."""
        s = np.asarray(y, dtype=float) - 0.5 * self.width
        return -12.0 * self.mean_velocity * s / self.width ** 2

    def flux_below(self, y):
        """∫_0^y u_x dy (m²/s), the stream function with ψ(0) = 0."""
        y = np.asarray(y, dtype=float)
        W, U = self.width, self.mean_velocity
        return 6.0 * U * (y ** 2 / (2 * W) - y ** 3 / (3 * W ** 2))

    def _inside(self, X):
        tol = 1e-12 * self.width
        return (X[:, 1] >= -tol) & (X[:, 1] <= self.width + tol) & (X[:, 0] >= -tol) & \
            (X[:, 0] <= self.length + tol)

    def evaluate(self, points):
        """Exact u, ∇u, p at ``points`` (n, 2); see the interface in the module docstring."""
        X = _points(points)
        found = self._inside(X)
        n = len(X)
        u = np.zeros((n, 2))
        grad = np.zeros((n, 2, 2))
        u[:, 0] = self.velocity(X[:, 1])
        grad[:, 0, 1] = self.shear_rate(X[:, 1])
        p = self.inlet_pressure + self.pressure_gradient * X[:, 0]
        return _mask(u, grad, p, found)


class SolidRotation(_AnalyticFlow):
    """Rigid rotation ``u = ω e_z × (x − x_c)`` with constant pressure (V6a).

    Args:
        angular_velocity: ω, rad/s (> 0 counter-clockwise).
        radius: radius of the domain of definition, m.
        centre: x_c, m.
        inlet: Γ1 end points (default: the radius along +x from 0.1 R to 0.9 R).
        pressure: the constant p, Pa.
        comm: MPI communicator.
    """

    def __init__(self, angular_velocity, radius, *, centre=(0.0, 0.0), inlet=None, pressure=0.0,
                 comm=None):
        if not (angular_velocity != 0 and radius > 0):
            raise ValueError(f"SolidRotation: expected ω ≠ 0 and radius > 0, found "
                             f"{angular_velocity}, {radius}")
        c = np.asarray(centre, dtype=float)
        if inlet is None:
            inlet = ((c[0] + 0.1 * radius, c[1]), (c[0] + 0.9 * radius, c[1]))
        super().__init__(comm, inlet, math.inf, 0.0, math.nan, math.nan)
        self.omega, self.radius, self.centre, self.pressure = float(angular_velocity), \
            float(radius), c, float(pressure)

    def _inside(self, X):
        return np.linalg.norm(X - self.centre, axis=1) <= self.radius * (1 + 1e-12)

    def evaluate(self, points):
        """Exact u, ∇u, p at ``points`` (n, 2)."""
        X = _points(points)
        found = self._inside(X)
        d = X - self.centre
        u = self.omega * np.column_stack([-d[:, 1], d[:, 0]])
        grad = np.broadcast_to(np.array([[0.0, -self.omega], [self.omega, 0.0]]),
                               (len(X), 2, 2)).copy()
        p = np.full(len(X), self.pressure)
        return _mask(u, grad, p, found)


class LinearFlow(_AnalyticFlow):
    """Homogeneous linear flow ``u = u0 + L (x − x0)``, trace-free L, constant p.

    Args:
        L: velocity gradient (2, 2), 1/s, trace-free (``L_ij = ∂u_i/∂x_j``).
        inlet: Γ1 end points ((x0, y0), (x1, y1)), m.
        exit_x: streamlines stop at x ≥ exit_x, m.
        velocity: u0, m/s, at ``origin``.
        origin: x0, m.
        bounds: ((x_min, x_max), (y_min, y_max)) of the domain of definition, m.
        pressure: the constant p, Pa.
        print_speed: V_s (m/s) reported by the interface.
        capillary_entrance_y, nozzle_exit_y: y-levels for the zone crossings (NaN: none).
        comm: MPI communicator.
    """

    def __init__(self, L, inlet, exit_x, *, velocity=(0.0, 0.0), origin=(0.0, 0.0),
                 bounds=((-math.inf, math.inf), (-math.inf, math.inf)), pressure=0.0,
                 print_speed=0.0, capillary_entrance_y=math.nan, nozzle_exit_y=math.nan,
                 comm=None):
        L = np.asarray(L, dtype=float)
        if L.shape != (2, 2) or not np.all(np.isfinite(L)):
            raise ValueError(f"L: expected a finite (2, 2) gradient, found {L.tolist()}")
        if abs(np.trace(L)) > 1e-12 * max(np.abs(L).max(), 1e-300):
            raise ValueError(f"L: expected a trace-free gradient (incompressible), found trace "
                             f"{np.trace(L):.3g}")
        super().__init__(comm, inlet, exit_x, print_speed, capillary_entrance_y, nozzle_exit_y)
        self.L = L
        self.u0, self.origin = np.asarray(velocity, float), np.asarray(origin, float)
        self.bounds = np.asarray(bounds, dtype=float)
        self.pressure = float(pressure)

    @classmethod
    def stagnation(cls, rate, inlet, exit_x, **kwargs):
        """Plane stagnation flow ``u = (εx, −εy)`` (stream function ``ψ = εxy``)."""
        return cls(np.diag([rate, -rate]), inlet, exit_x, **kwargs)

    @classmethod
    def simple_shear(cls, rate, inlet, exit_x, **kwargs):
        """Simple shear ``u_x = γ̇ y`` (V8 frame: flow x, gradient y)."""
        return cls(np.array([[0.0, rate], [0.0, 0.0]]), inlet, exit_x, **kwargs)

    def _inside(self, X):
        (x0, x1), (y0, y1) = self.bounds
        return (X[:, 0] >= x0) & (X[:, 0] <= x1) & (X[:, 1] >= y0) & (X[:, 1] <= y1)

    def evaluate(self, points):
        """Exact u, ∇u, p at ``points`` (n, 2)."""
        X = _points(points)
        found = self._inside(X)
        u = self.u0 + (X - self.origin) @ self.L.T
        grad = np.broadcast_to(self.L, (len(X), 2, 2)).copy()
        p = np.full(len(X), self.pressure)
        return _mask(u, grad, p, found)
