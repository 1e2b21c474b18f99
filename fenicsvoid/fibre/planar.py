# SPDX-License-Identifier: MIT
"""Planar orbits from the torque-free rate at a few angles, not at every RK4 stage (spec 05 §5).

A particle whose axis starts in the flow–gradient plane (X2, X3) of a flow without coupling to
X1 (``L12 = L21 = L13 = L31 = 0``: SS, SUA, PST, SBA, STA and the 2D flows) stays in that plane
by the mirror symmetry X1 → −X1, turning about X1 only, and its state is the angle φ alone
(from X2 towards X3, as :mod:`fenicsvoid.fibre.motion`). The rotation rate ``f(φ) = φ̇`` of the
quasi-static Stokes problem is a smooth function of φ of period π (the body is centrally
symmetric; for any generalised Newtonian law, since the local problem at φ + π is the one at
φ). So, instead of one FEA solve per RK4 stage (four per step, ~100 steps an orbit):

1. ``f`` is evaluated (one torque-free solve each) at N angles ``φ_k = φ0 + s kπ/N`` in the
   direction of motion s, and interpolated by its trigonometric polynomial (spectral
   convergence for a smooth periodic function). Jeffery's rate has the harmonics 0 and 2φ
   only, so a Newtonian orbit is exact from N = 4. The error is estimated by the interpolant
   of every other node, ``max|f_N − f_(N/2)| / max|f_N|`` on a fine grid; while it is above
   the tolerance, N is doubled (the new nodes halve the spacing), up to a maximum.
2. The orbit follows from ``dt/dφ = 1/f(φ)``: tumbling (f of one sign) gives the time of every
   node and the half period ``∫ dφ/f`` over π; the period is twice that (the state at φ + π
   is the state at φ). A root of f ahead of φ0 is a stall: the stall angle is where ``|f|`` first
   falls to the stall tolerance (as :func:`fenicsvoid.fibre.motion.integrate` reports it),
   the stall time the integral up to it.
3. The history is the FEA evaluations at the nodes reached, at their times (each row an exact
   solve; no pressure is interpolated). Over half a period both tips together see every value
   a tip sees over a period, and the surface field at φ + π is the one at φ turned by π.

In 3D the mesh is not exactly mirror-symmetric, so the solves carry a small rotation about
the other axes: its largest size relative to ``|φ̇|`` is reported (``off_plane``).
"""

import dataclasses
import math

import numpy as np
from scipy import integrate as sp_integrate
from scipy import optimize

from fenicsvoid import progress
from fenicsvoid.fibre.motion import Orbit, _phi_and_rate, nearest_rotation

__all__ = ["FINE", "PlanarInfo", "RateSeries", "planar_orbit", "planar_reason"]

FINE = 2048
"""Points per period of the grid on which interpolants are compared and roots bracketed."""


def planar_reason(L, start, *, tol=1e-12):
    """Why an orbit is not planar (None if it is): the flow's X1 coupling or the start.

    Args:
        L: deviatoric velocity gradient (3, 3) in the dissertation frame, or (2, 2) (2D:
            always planar).
        start: φ0 (2D) or the start rotation Z0 (3, 3), whose first column is the axis p.
        tol: relative tolerance.
    """
    L = np.asarray(L, float)
    if L.shape == (2, 2):
        return None
    scale = max(np.abs(L).max(), 1e-300)
    coupling = max(abs(L[0, 1]), abs(L[1, 0]), abs(L[0, 2]), abs(L[2, 0])) / scale
    if coupling > tol:
        return (f"the flow couples X1 to the flow–gradient plane (|L1j|, |Lj1| up to "
                f"{coupling:.3g} of |L|): the axis leaves the plane")
    p = np.asarray(start, float)[:, 0]
    if abs(p[0]) > tol:
        return f"the axis starts out of the (X2, X3) plane (p1 = {p[0]:.6g})"
    return None


class RateSeries:
    """The trigonometric interpolant of ``f(φ)`` (period π) through N equispaced values.

    Args:
        start: the angle of the first node.
        step: the node spacing (± π/N: the sign is the direction of the nodes).
        values: (N,) f at ``start + k·step``.
    """

    def __init__(self, start, step, values):
        self.values = np.asarray(values, float)
        n = self.values.size
        if n < 1 or not math.isclose(abs(step) * n, math.pi, rel_tol=1e-12):
            raise ValueError(f"RateSeries: expected N values spaced π/N, found {n} spaced "
                             f"{step}")
        self.start, self.step, self.n = float(start), float(step), n
        self.coefficients = np.fft.rfft(self.values) / n

    def __call__(self, phi):
        """The interpolated rate at the angles ``phi`` (any shape)."""
        # θ = 2π (φ − start) / (N step): the node index times 2π/N, period N in the index
        theta = (np.asarray(phi, float) - self.start) / self.step * (2 * math.pi / self.n)
        c = self.coefficients
        out = np.full(np.shape(theta), c[0].real)
        last = self.n // 2 if self.n % 2 == 0 else None
        for m in range(1, c.size):
            term = c[m] * np.exp(1j * m * theta)
            out = out + (term.real if m == last else 2.0 * term.real)
        return out

    def coarse(self):
        """The interpolant of every other node (N/2 of them), or None for odd N."""
        if self.n % 2 or self.n < 4:
            return None
        return RateSeries(self.start, 2 * self.step, self.values[::2])

    def relative_error(self):
        """``max|f_N − f_(N/2)| / max|f_N|`` on :data:`FINE` points (inf if N is odd or < 4)."""
        coarse = self.coarse()
        if coarse is None:
            return math.inf
        x = self.start + np.linspace(0.0, math.pi, FINE, endpoint=False)
        fine = self(x)
        return float(np.abs(fine - coarse(x)).max() / max(np.abs(fine).max(), 1e-300))


@dataclasses.dataclass
class PlanarInfo:
    """How a planar orbit was computed.

    Attributes:
        nodes: angles evaluated (N).
        rate_error: the interpolant's estimated relative error (:meth:`RateSeries.relative_error`).
        converged: whether ``rate_error`` met the tolerance within the node limit.
        off_plane: the largest rotation rate about the in-plane axes relative to ``|φ̇|`` (0 in
            2D).
        series: the :class:`RateSeries`.
    """

    nodes: int
    rate_error: float
    converged: bool
    off_plane: float
    series: RateSeries


def _root_ahead(series, phi0, sign, level):
    """The first φ ahead of φ0 (direction sign, within π) where ``|f|`` falls to ``level``.

    The grid brackets the first sign change of f (a fixed point) or the first point with
    ``|f| ≤ level`` (a near-tangency); the crossing of ``level`` before it is then solved for.
    """
    def g(s):  # as a function of the distance s ≥ 0 travelled from φ0
        return abs(float(series(phi0 + sign * s))) - level

    if g(0.0) <= 0:
        return float(phi0)
    s_grid = np.linspace(0.0, math.pi, FINE + 1)
    f = series(phi0 + sign * s_grid)
    low = np.abs(f) <= level
    change = np.sign(f[1:]) != np.sign(f[:-1])
    hits = np.flatnonzero(low[1:] | change)
    if not hits.size:
        return None
    k = int(hits[0])  # the event lies in [s_k, s_(k+1)]
    a, b = s_grid[k], s_grid[k + 1]
    if not low[k + 1]:  # a sign change between grid points: stop at the root itself
        b = optimize.brentq(lambda s: float(series(phi0 + sign * s)), a, b, xtol=1e-15)
    if g(b) > 0:  # the root was found only to rounding: |f(b)| just above the level
        return float(phi0 + sign * b)
    return float(phi0 + sign * optimize.brentq(g, a, b, xtol=1e-15))


def _time_to(series, phi0, phi):
    """``∫ dφ/f`` from φ0 to φ (f of one sign on the way)."""
    if phi == phi0:
        return 0.0
    value, _ = sp_integrate.quad(lambda x: 1.0 / series(x), phi0, phi, limit=400,
                                 epsabs=0.0, epsrel=1e-12)
    return float(value)


def planar_orbit(rate, start, *, stall_tolerance, nodes=16, tolerance=1e-4, max_nodes=256,
              phi0=None):
    """A planar orbit from the rates at N angles (module notes).

    Args:
        rate: ``rate(state) -> (omega, record)`` as for :func:`fenicsvoid.fibre.motion.integrate`
            (2D: φ → φ̇; 3D: Z → local Ψ̇), warm-starting from its previous call.
        start: φ0 (2D) or Z0 (3D, the axis in the (X2, X3) plane).
        stall_tolerance: the stall criterion on ``|φ̇|`` (non-dimensional, > 0).
        nodes: the first N (≥ 4, even).
        tolerance: the target relative rate error of the interpolant.
        max_nodes: the largest N.
        phi0: the φ of the start's Euler angles (3D: the branch φ + kπ of the reported
            angles, as :func:`fenicsvoid.fibre.motion.integrate`), default from Z0.

    Returns:
        ``(orbit, info)``: :class:`fenicsvoid.fibre.motion.Orbit` (history at the nodes
        reached, half period, period, stall) and :class:`PlanarInfo`.
    """
    if nodes < 4 or nodes % 2 or max_nodes < nodes:
        raise ValueError(f"nodes: expected an even N ≥ 4 and max_nodes ≥ N, found {nodes}, "
                         f"{max_nodes}")
    planar = np.ndim(start) == 0
    if planar:
        phi0 = float(start)
    else:
        Z0 = nearest_rotation(start)
        own = math.atan2(Z0[2, 0], Z0[1, 0])
        phi0 = own if phi0 is None else own + math.pi * round((float(phi0) - own) / math.pi)

    def state(phi):
        if planar:
            return float(phi)
        c, s = math.cos(phi - phi0), math.sin(phi - phi0)
        R = np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])  # about X1, e2 → e3
        return R @ Z0

    evaluated = {}  # node index on the finest grid (spacing π/max_nodes) → (f, ω, record)
    off_plane = [0.0]

    def evaluate(phi, key):
        st = state(phi)
        w, rec = rate(st)
        if planar:
            f = float(w)
        else:
            w = np.asarray(w, float)
            f = _phi_and_rate(st, w, phi)[1]
            axis = st.T[:, 0]  # X1 in the particle frame
            side = np.linalg.norm(w - (w @ axis) * axis)
            off_plane[0] = max(off_plane[0], side / max(abs(f), 1e-300))
        evaluated[key] = (f, w, rec)
        return f

    # the direction of motion: the sign of f at φ0
    unit = max_nodes  # index unit: the finest spacing π/max_nodes
    f0 = evaluate(phi0, 0)
    sign = 1.0 if f0 >= 0 else -1.0
    n = nodes
    while True:
        stride = unit // n if unit % n == 0 else None
        if stride is None:
            raise ValueError(f"max_nodes: expected N · 2^k, found {max_nodes} for N = {nodes}")
        for k in range(n):
            key = k * stride
            if key not in evaluated:
                evaluate(phi0 + sign * key * math.pi / unit, key)
        series = RateSeries(phi0, sign * math.pi / n, [evaluated[k * stride][0]
                                                      for k in range(n)])
        error = series.relative_error()
        progress.log.info("planar orbit: %d angles, rate error %.2g (tolerance %.2g)", n,
                          error, tolerance)
        if error <= tolerance or 2 * n > max_nodes:
            break
        n *= 2
    info = PlanarInfo(n, error, error <= tolerance, off_plane[0], series)

    out = Orbit(np.empty(0), np.empty(0), np.empty(0), np.empty(0), None, [])
    stall = _root_ahead(series, phi0, sign, stall_tolerance)
    if stall is None:
        out.half_period = abs(_time_to(series, phi0, phi0 + sign * math.pi))
        out.period = 2.0 * out.half_period
        reached = n
    else:
        out.stall_angle = stall
        out.stall_time = abs(_time_to(series, phi0, stall)) if stall != phi0 else 0.0
        reached = int(math.floor(abs(stall - phi0) / (math.pi / n) + 1e-12)) + 1
        reached = min(reached, n)
    stride = unit // n
    rows = [evaluated[k * stride] for k in range(reached)]
    phis = np.array([phi0 + sign * k * math.pi / n for k in range(reached)])
    out.t = np.array([abs(_time_to(series, phi0, p)) for p in phis])
    out.phi = phis
    out.phi_rate = np.array([r[0] for r in rows])
    out.omega = np.array([r[1] for r in rows])
    out.Z = None if planar else np.array([state(p) for p in phis])
    out.records = [r[2]() if callable(r[2]) else r[2] for r in rows]
    return out, info
