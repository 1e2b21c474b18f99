# SPDX-License-Identifier: MIT
"""Orientation of the particle by RK4 with FEA angular velocities; periods and stall (spec 05 §5).

The state is the in-plane angle φ (2D, ``φ̇ = ω``) or the rotation Z (3D, ``Ż = Z [Ψ̇]×`` with the
local angular velocity Ψ̇ from the FEA). Each RK4 stage is one FEA evaluation (5.124)–(5.125).

Choices the spec leaves open (spec 05 §5 [CHOICE], §2.3):

* RK4 on Z (not on Euler angles, which lock at p ∥ X1), each step followed by the orthonormal
  polar factor (SVD); default step ``Δt = 0.1/γ̇_c``.
* The rate evaluated at the end of a step is the first stage of the next, and its record (the
  surface-pressure extremes) is the history at that instant: one evaluation per step is reused.
* φ is the in-plane angle of p, ``atan2(p3, p2)``, unwrapped and put on the branch of φ0 (the
  branch θ0 < 0 of the default start differs by π). ``φ̇ = (p2 ṗ3 − p3 ṗ2)/(p2² + p3²)``.
* Half period: the time at which φ − φ0 reaches ±π; period: ±2π, located by cubic Hermite
  interpolation of φ(t) with the rates at both ends of the step.
* Stall (spec §2.3): the first time ``|φ̇| < stall_tolerance``, located by interpolating
  ``log |φ̇|`` linearly across the step; the stall angle is φ at that time (within
  ``stall_tolerance``/decay rate, ~1e-4 rad, of the fixed point).
"""

import dataclasses
import math

import numpy as np

from fenicsvoid import kinematics, progress

__all__ = ["Orbit", "integrate", "nearest_rotation"]


def _skew(w):
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


def nearest_rotation(Z):
    """The orthogonal polar factor of Z (the rotation nearest to it in the Frobenius norm)."""
    U, _, Vt = np.linalg.svd(np.asarray(Z, dtype=float))
    return U @ Vt


@dataclasses.dataclass
class Orbit:
    """History of an FEA orbit (non-dimensional time unless the caller scales it).

    Attributes:
        t: times (M,).
        phi: in-plane angle φ (M,), rad, continuous.
        phi_rate: φ̇ (M,).
        omega: angular velocity (M,) in 2D, local Ψ̇ (M, 3) in 3D.
        Z: rotations (M, 3, 3) (3D) or None.
        records: the rate function's record at each instant (list of dicts).
        half_period, period, stall_time, stall_angle: summary (None if not reached).
    """

    t: np.ndarray
    phi: np.ndarray
    phi_rate: np.ndarray
    omega: np.ndarray
    Z: np.ndarray | None
    records: list
    half_period: float | None = None
    period: float | None = None
    stall_time: float | None = None
    stall_angle: float | None = None


def _phi_and_rate(Z, omega_local, phi_ref):
    p = Z[:, 0]
    w = Z @ omega_local
    pdot = np.cross(w, p)
    phi = math.atan2(p[2], p[1])
    rate = (p[1] * pdot[2] - p[2] * pdot[1]) / max(p[1] ** 2 + p[2] ** 2, 1e-300)
    # nearest branch (φ + kπ) to the reference, which carries the unwrapping
    phi += math.pi * round((phi_ref - phi) / math.pi)
    return phi, rate


def _hermite_crossing(t0, t1, y0, y1, d0, d1, target):
    """Time in [t0, t1] where the cubic Hermite interpolant of y reaches target."""
    h = t1 - t0

    def y(s):
        h00, h10 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s
        h01, h11 = -2 * s**3 + 3 * s**2, s**3 - s**2
        return h00 * y0 + h10 * h * d0 + h01 * y1 + h11 * h * d1 - target

    lo, hi = 0.0, 1.0
    f_lo = y(lo)
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if (y(mid) > 0) == (f_lo > 0):
            lo, f_lo = mid, y(mid)
        else:
            hi = mid
    return t0 + 0.5 * (lo + hi) * h


def integrate(rate, start, *, dt, t_end, stall_tolerance, stop_at_period=False,
              stop_at_stall=False, phi0=None):
    """RK4 orientation history with period and stall detection.

    Args:
        rate: ``rate(state) -> (omega, record)``: 2D state φ (float) → ω (float); 3D state Z
            (3, 3, a rotation: the RK4 stages pass their polar factor) → local Ψ̇ (3,).
            ``record`` is a dict kept in the history, or a callable returning it, called only
            for the instants kept (not for the inner RK4 stages).
        start: φ0 (2D, float) or Z0 (3D, (3, 3)).
        dt: step (> 0).
        t_end: final time; the run may stop earlier (below).
        stall_tolerance: stall criterion on ``|φ̇|`` (> 0).
        stop_at_period: stop once the full period is found.
        stop_at_stall: stop once the stall time is found.
        phi0: the φ of the start's Euler angles (3D branch), default from Z0.

    Returns:
        :class:`Orbit`.
    """
    planar = np.ndim(start) == 0
    if not dt > 0:
        raise ValueError(f"dt: expected a positive step, found {dt}")
    n_max = max(1, int(math.ceil(t_end / dt - 1e-9)))
    dt = t_end / n_max

    if planar:
        def deriv(state):
            w, rec = rate(float(state))
            return w, (w, rec)

        def advance(state, k, h):
            return state + h * k

        state = float(start)
        phi_ref = state
    else:
        def deriv(state):
            # the stage states Z + h k are rotations to first order only; Zᵀ L Z of such a Z
            # has a trace (1e-10 |L| measured at Δt = 0.25/γ̇), so rate sees the polar factor
            w, rec = rate(nearest_rotation(state))
            return state @ _skew(w), (np.asarray(w, float), rec)

        def advance(state, k, h):
            return state + h * k

        state = nearest_rotation(start)
        p = state[:, 0]
        phi_ref = math.atan2(p[2], p[1]) if phi0 is None else float(phi0)

    def observe(state, info):
        w, rec = info
        rec = rec() if callable(rec) else rec
        if planar:
            return state, w, w, rec
        phi, phidot = _phi_and_rate(state, w, observe.phi_ref)
        observe.phi_ref = phi
        return phi, phidot, w, rec

    observe.phi_ref = phi_ref
    k1, info = deriv(state)
    phi, phidot, w, rec = observe(state, info)
    ts, phis, rates, omegas, Zs, records = [0.0], [phi], [phidot], [w], [state], [rec]
    out = Orbit(np.empty(0), np.empty(0), np.empty(0), np.empty(0), None, [])
    start_phi = phi
    if abs(phidot) < stall_tolerance:
        out.stall_time, out.stall_angle = 0.0, phi
    t = 0.0
    tick = progress.Every()
    for step in range(n_max):
        if tick():
            progress.log.info("orbit: step %d, t γ̇ = %.3g of at most %.3g, φ = %.3f rad", step,
                              t, t_end, phis[-1])
        k2, _ = deriv(advance(state, k1, 0.5 * dt))
        k3, _ = deriv(advance(state, k2, 0.5 * dt))
        k4, _ = deriv(advance(state, k3, dt))
        new = state + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        if not planar:
            new = nearest_rotation(new)
        t += dt
        k1_new, info = deriv(new)
        phi_new, phidot_new, w, rec = observe(new, info)
        # period crossings
        for key, turn in (("half_period", math.pi), ("period", 2 * math.pi)):
            if getattr(out, key) is None:
                for sign in (1.0, -1.0):
                    target = start_phi + sign * turn
                    if (phis[-1] - target) * (phi_new - target) <= 0 and phi_new != phis[-1]:
                        setattr(out, key, _hermite_crossing(t - dt, t, phis[-1], phi_new,
                                                            rates[-1], phidot_new, target))
        if out.stall_time is None and abs(phidot_new) < stall_tolerance:
            a0, a1 = math.log(max(abs(rates[-1]), 1e-300)), math.log(max(abs(phidot_new),
                                                                          1e-300))
            s = (math.log(stall_tolerance) - a0) / (a1 - a0) if a1 != a0 else 1.0
            out.stall_time = t - dt + min(max(s, 0.0), 1.0) * dt
            out.stall_angle = phis[-1] + min(max(s, 0.0), 1.0) * (phi_new - phis[-1])
        state, k1 = new, k1_new
        ts.append(t)
        phis.append(phi_new)
        rates.append(phidot_new)
        omegas.append(w)
        Zs.append(state)
        records.append(rec)
        if (stop_at_period and out.period is not None) or (stop_at_stall and
                                                           out.stall_time is not None):
            break
    out.t, out.phi, out.phi_rate = np.array(ts), np.array(phis), np.array(rates)
    out.omega = np.array(omegas)
    out.Z = None if planar else np.array(Zs)
    out.records = records
    return out


def euler_angles(orbit, angles0):
    """Euler angles (M, 3) of an orbit: (φ, −π/2 or θ0, ψ0) in 2D; from Z in 3D, continuous."""
    if orbit.Z is None:
        return np.column_stack([orbit.phi, np.full_like(orbit.phi, angles0[1]),
                                np.full_like(orbit.phi, angles0[2])])
    phi, theta, psi = kinematics.euler_angles(orbit.Z)
    # on the θ branch of the start: (φ, θ, ψ) ~ (φ + π, −θ, ψ + π)
    if angles0[1] < 0:
        phi, theta, psi = phi + math.pi, -theta, psi + math.pi
    phi = np.unwrap(phi)
    phi += 2 * math.pi * np.round((angles0[0] - phi[0]) / (2 * math.pi))
    psi = np.unwrap(psi)
    psi += 2 * math.pi * np.round((angles0[2] - psi[0]) / (2 * math.pi))
    return np.column_stack([phi, theta, psi])
