# SPDX-License-Identifier: MIT
"""Transient orientation ``a(t)``: fixed-step RK4 and ``scipy.integrate.solve_ivp`` (spec 06 §7).

Both integrate the model's rate on the Newton unknowns x (spec 06 §1: ``[a11, a12, a13, a22,
a23]``, 2-D ``[a11, a12]``), so symmetry and unit trace hold exactly at every step. The
steady-state measure is ``‖R‖₂`` (the residual of :mod:`fenicsvoid.orientation.newton`) relative to
the flow scale ``s = max(γ̇, ω)``; a run is *steady* at the first time where ``‖R‖₂ < tol·s`` for
every point.

Choices the spec leaves open (recorded here):

* Reference integrator (spec 06 §7 "Recommended"): ``solve_ivp(method="DOP853", rtol=1e-10,
  atol=1e-12)`` with a terminal event ``max_points ‖R‖₂/s − steady_tol = 0`` (steady_tol 1e-8).
  All N points share one adaptive step (one ODE system of size N·n).
* RK4: the classical four-stage scheme with a fixed step; a given ``dt`` is shortened so that a
  whole number of steps ends at ``t_end``; with ``steady_tol`` it stops after the first step at
  which every point is steady.
* Neither integrator clips or renormalises a drifting state; neither raises when the end time
  is reached before steady state: the result says so (``steady``, ``message``).
  :func:`long_time_state` is the variant that raises.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from scipy import integrate as _integrate

from fenicsvoid.orientation.models import OrientationModel
from fenicsvoid.orientation.newton import _flow_scale, from_unknowns, to_unknowns

__all__ = ["Transient", "integrate", "long_time_state", "rk4"]


@dataclasses.dataclass
class Transient:
    """Orientation history of N points.

    Attributes:
        t: output times (M,), s.
        a: tensors (M, N, d, d) (with ``keep=False``: only the last state, M = 1).
        residual_norm: ‖R‖₂ at each output time (M, N), 1/s.
        steady: every point reached ``‖R‖₂ < steady_tol·s`` (bool).
        t_steady: the time it did (s), or None.
        method: "RK4" or the solve_ivp method name.
        n_evaluations: number of rate evaluations.
        message: what ended the run.
    """

    t: np.ndarray
    a: np.ndarray
    residual_norm: np.ndarray
    steady: bool
    t_steady: float | None
    method: str
    n_evaluations: int
    message: str


def _prepare(model, L, a0):
    if not isinstance(model, OrientationModel):
        raise ValueError(f"model: expected an OrientationModel, found {model!r}")
    d = model.dim
    L = np.asarray(L, dtype=float)
    a0 = np.asarray(a0, dtype=float)
    if a0.shape == (d, d):
        a0 = a0[None]
    if a0.ndim != 3 or a0.shape[-2:] != (d, d):
        raise ValueError(f"a0: expected shape (N, {d}, {d}) or ({d}, {d}), found {a0.shape}")
    if L.shape not in ((d, d), (a0.shape[0], d, d)):
        raise ValueError(f"L: expected shape ({d}, {d}) or ({a0.shape[0]}, {d}, {d}), "
                         f"found {L.shape}")
    scale = np.broadcast_to(_flow_scale(L), (a0.shape[0],))
    return L, a0, np.where(scale > 0, scale, 1.0)


def _rhs(model, L):
    d = model.dim

    def f(x):
        return to_unknowns(model.rate(from_unknowns(x, d), L))
    return f


def rk4(model, L, a0, t_end, *, dt=None, n_steps=None, steady_tol=None, keep=True):
    """Fixed-step classical RK4 of ``Da/Dt = F(a)`` (spec 06 §7).

    Args:
        model: the orientation model.
        L: velocity gradient (d, d) or (N, d, d), 1/s.
        a0: initial tensors (N, d, d) or (d, d).
        t_end: end time (s), > 0.
        dt: step (s); shortened to end exactly at t_end. Give dt or n_steps.
        n_steps: number of steps.
        steady_tol: stop once every point has ``‖R‖₂ < steady_tol·s`` (None: run to t_end).
        keep: store every step (True) or only the final state (False).

    Returns:
        :class:`Transient`.

    Raises:
        ValueError: bad shapes, times or step options.
        RuntimeError: a stage left the domain of the model (the step is too large).
    """
    L, a0, scale = _prepare(model, L, a0)
    if not t_end > 0:
        raise ValueError(f"t_end: expected a positive time (s), found {t_end!r}")
    if (dt is None) == (n_steps is None):
        raise ValueError("dt: give exactly one of dt and n_steps")
    if n_steps is None:
        if not dt > 0:
            raise ValueError(f"dt: expected a positive step (s), found {dt!r}")
        n_steps = int(np.ceil(t_end / dt - 1e-12))
    if not (int(n_steps) == n_steps and n_steps >= 1):
        raise ValueError(f"n_steps: expected a positive integer, found {n_steps!r}")
    n_steps = int(n_steps)
    h = t_end / n_steps
    f = _rhs(model, L)
    x = to_unknowns(a0)
    k1 = f(x)
    ts, xs, rs = [0.0], [x.copy()], [np.linalg.norm(k1, axis=-1)]
    n_eval, steady, t_steady, message = 1, False, None, f"reached t_end = {t_end:g} s"
    if steady_tol is not None and np.all(rs[0] < steady_tol * scale):
        steady, t_steady, message = True, 0.0, "steady at t = 0"
        n_steps = 0
    for step in range(1, n_steps + 1):
        try:
            k2 = f(x + 0.5 * h * k1)
            k3 = f(x + 0.5 * h * k2)
            k4 = f(x + h * k3)
            x = x + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
            k1 = f(x)
        except ValueError as err:  # a stage left the domain of the closure or the model
            raise RuntimeError(
                f"RK4: the step dt = {h:.4g} s is unstable for this flow and model (a stage "
                f"at t = {(step - 1) * h:.4g} s left the orientation tensors' domain: {err}); "
                f"reduce [time] dt well below 1/rate = {1 / float(np.max(scale)):.3g} s, or "
                "give dt = 0 for the adaptive DOP853") from None
        n_eval += 4
        rn = np.linalg.norm(k1, axis=-1)
        if keep:
            ts.append(step * h)
            xs.append(x.copy())
            rs.append(rn)
        else:
            ts, xs, rs = [step * h], [x.copy()], [rn]
        if not np.all(np.isfinite(x)):
            message = f"state no longer finite at t = {step * h:g} s"
            break
        if steady_tol is not None and np.all(rn < steady_tol * scale):
            steady, t_steady = True, step * h
            message = f"steady (|R| < {steady_tol:g} s) at t = {t_steady:g} s"
            break
    a = from_unknowns(np.array(xs), model.dim)
    return Transient(np.array(ts), a, np.array(rs), steady, t_steady, "RK4", n_eval, message)


def integrate(model, L, a0, t_end, *, method="DOP853", rtol=1e-10, atol=1e-12, steady_tol=1e-8,
              t_eval=None):
    """Adaptive integration by ``scipy.integrate.solve_ivp`` with a steady-state event (spec 06 §7).

    Args:
        model: the orientation model.
        L: velocity gradient (d, d) or (N, d, d), 1/s.
        a0: initial tensors (N, d, d) or (d, d).
        t_end: end time (s), > 0.
        method: a solve_ivp method (default "DOP853").
        rtol: relative tolerance.
        atol: absolute tolerance.
        steady_tol: terminal event at ``max ‖R‖₂/s = steady_tol`` (None: run to t_end).
        t_eval: output times (None: the integrator's own steps).

    Returns:
        :class:`Transient`.

    Raises:
        ValueError: bad shapes or times.
        RuntimeError: when solve_ivp itself fails (its message is carried).
    """
    L, a0, scale = _prepare(model, L, a0)
    if not t_end > 0:
        raise ValueError(f"t_end: expected a positive time (s), found {t_end!r}")
    N, n = a0.shape[0], a0.shape[-1] * (a0.shape[-1] + 1) // 2 - 1
    f = _rhs(model, L)
    count = [0]

    def rhs(t, y):
        count[0] += 1
        return f(y.reshape(N, n)).ravel()

    events = None
    x0 = to_unknowns(a0)
    if steady_tol is not None:
        if np.all(np.linalg.norm(f(x0), axis=-1) < steady_tol * scale):
            a = from_unknowns(x0[None], model.dim)
            return Transient(np.array([0.0]), a, np.linalg.norm(f(x0), axis=-1)[None], True, 0.0,
                             method, 1, "steady at t = 0")

        def event(t, y):
            r = np.linalg.norm(f(y.reshape(N, n)), axis=-1)
            return float(np.max(r / scale)) - steady_tol
        event.terminal = True
        event.direction = -1
        events = event
    sol = _integrate.solve_ivp(rhs, (0.0, float(t_end)), x0.ravel(), method=method, rtol=rtol,
                               atol=atol, events=events, t_eval=t_eval)
    if sol.status == -1:
        raise RuntimeError(f"solve_ivp ({method}) failed: {sol.message}")
    ts, ys = sol.t, sol.y.T.reshape(-1, N, n)
    steady, t_steady = False, None
    message = f"reached t_end = {t_end:g} s"
    if events is not None and sol.t_events[0].size:
        t_steady = float(sol.t_events[0][0])
        y_ev = sol.y_events[0][0].reshape(1, N, n)
        if ts.size == 0 or ts[-1] < t_steady:
            ts, ys = np.append(ts, t_steady), np.concatenate([ys, y_ev])
        else:
            ys[-1] = y_ev[0]
        steady = True
        message = f"steady (|R| < {steady_tol:g} s) at t = {t_steady:g} s"
    rn = np.array([np.linalg.norm(f(y), axis=-1) for y in ys])
    return Transient(ts, from_unknowns(ys, model.dim), rn, steady, t_steady, method,
                     int(count[0]), message)


def long_time_state(model, L, a0, t_max, *, steady_tol=1e-8, rtol=1e-10, atol=1e-12):
    """The steady state reached by time integration (the reference of spec 06 §7 and §10 item 6).

    Args:
        model: the orientation model.
        L: velocity gradient (d, d) or (N, d, d), 1/s.
        a0: initial tensors (N, d, d) or (d, d).
        t_max: longest time allowed (s).
        steady_tol: event tolerance on ``‖R‖₂/s``.
        rtol: relative tolerance of DOP853.
        atol: absolute tolerance of DOP853.

    Returns:
        (a (N, d, d), t_steady).

    Raises:
        RuntimeError: if the steady state is not reached by t_max.
    """
    tr = integrate(model, L, a0, t_max, rtol=rtol, atol=atol, steady_tol=steady_tol)
    if not tr.steady:
        raise RuntimeError(f"no steady state by t = {t_max:g} s (|R| = "
                           f"{tr.residual_norm[-1].max():.3e}); raise t_max")
    return tr.a[-1], tr.t_steady
