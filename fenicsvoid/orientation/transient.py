# SPDX-License-Identifier: MIT
"""Transient orientation ``a(t)``: fixed-step RK4 and ``scipy.integrate.solve_ivp`` (spec 06 §7).

Both integrate ``Da/Dt = F(a, L(t))``. This is the model's rate (spec 06 §1: ``F = Da/Dt``,
Eqs. 6.1/6.12; the models of §2, Eqs. 6.5–6.68). They work on the Newton unknowns x (spec 06 §1:
``[a11, a12, a13, a22, a23]``, 2-D ``[a11, a12]``), so symmetry and unit trace hold exactly at
every step. The steady-state measure is ``‖R‖₂`` (the residual of
:mod:`fenicsvoid.orientation.newton`) relative to the flow scale ``s = max(γ̇, ω)``. A run is
*steady* at the first time where ``‖R‖₂ < tol·s`` holds at every point.

**Velocity gradient.** The argument ``L`` of every integrator takes one of three forms:

* a constant array (d, d), or (N, d, d) with one gradient per tensor. This is the original path,
  and its arithmetic is unchanged;
* a callable ``L(t) -> array`` that returns (d, d) or (N, d, d), as in fiberoripy. Each value
  is checked when it is returned: the first check is at t = 0, before any step is taken;
* a table ``(times, values)``: a tuple whose ``times`` (K,) are finite and strictly increasing
  and whose ``values`` are (K, d, d) or (K, N, d, d). L(t) is interpolated piecewise-linearly in
  t as ``v_k + w(v_{k+1} − v_k)``, with ``w = (t − t_k)/(t_{k+1} − t_k)``. It is held constant
  beyond the ends (``v_0`` for t ≤ t_0, ``v_{K−1}`` for t ≥ t_{K−1}). At a node the value is
  exactly v_k, and between two equal rows it is exactly that row.

A constant L and a time-dependent one go through the same arithmetic on x. A callable that
returns the constant, or a table whose rows are all equal to it, therefore gives the same a(t)
bit for bit.

Choices the spec leaves open (recorded here):

* Reference integrator (spec 06 §7 "Recommended"): ``solve_ivp(method="DOP853", rtol=1e-10,
  atol=1e-12)`` with a terminal event ``max_points ‖R‖₂/s − steady_tol = 0`` (steady_tol 1e-8).
  All N points share one adaptive step (one ODE system of size N·n). With L(t) the right-hand
  side is ``F(a, L(t))`` at the solver's own times. A table's kinks are not step boundaries:
  the step-size control resolves them.
* RK4: the classical four-stage scheme with a fixed step. A given ``dt`` is shortened so that a
  whole number of steps ends at ``t_end``. With ``steady_tol`` the run stops after the first step
  at which every point is steady. With L(t), the step from ``t_n = (n−1)h`` to ``t_{n+1} = nh``
  samples L at t_n (k1), at ``t_n + h/2`` (k2 and k3, one call) and at t_{n+1} (k4; the same value
  is the next step's k1). It is fourth order when L is smooth inside each step. Put a table's
  kinks on step boundaries. A jump of L inside a step, or at one of its ends, reduces that step's
  error to O(h).
* **Steady state under L(t).** The steady-state criterion ``F(a, L) → 0`` assumes a constant L.
  With a time-dependent L, :func:`rk4` and :func:`integrate` need ``steady_tol=None`` (run to
  ``t_end``). :func:`long_time_state` refuses a time-dependent L, and both refusals raise
  ValueError. Then ``residual_norm`` is ``‖F(a(t), L(t))‖₂``, the instantaneous rate and not a
  steady-state measure, and ``steady`` is False.
* Neither integrator clips or renormalises a drifting state. Neither raises when the end time
  is reached before steady state; the result says so (``steady``, ``message``).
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
        residual_norm: ‖R‖₂ = ‖F(a(t), L(t))‖₂ at each output time (M, N), 1/s.
        steady: every point reached ``‖R‖₂ < steady_tol·s`` (bool; always False for a
            time-dependent L, which runs to t_end).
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


class _Gradient:
    """The velocity gradient as a function of time: constant, callable or table (module doc).

    ``grad(t)`` returns (d, d) or (N, d, d). A constant is returned as the very array given.
    ``initial`` is L(0), already checked. A callable's first call is the check; its value is
    reused, so that the callable is called once per distinct time.
    """

    def __init__(self, L, d, N):
        self.d, self.N = d, N
        self.constant = None
        self._func = self._times = self._values = None
        shapes = f"({d}, {d}) or ({N}, {d}, {d})"
        if callable(L):
            self.kind = "callable"
            self._func = L
        elif isinstance(L, tuple) and len(L) == 2 and _ndim(L[1]) >= 3:
            self.kind = "table"
            self._times, self._values = self._table(*L)
        else:
            self.kind = "constant"
            self.constant = self._constant(L, shapes)
        self.initial = self(0.0)  # a callable's first call: checked before any step

    def _constant(self, L, shapes):
        d, N = self.d, self.N
        try:
            L = np.asarray(L, dtype=float)
        except (TypeError, ValueError):
            raise ValueError(f"L: expected an array {shapes}, a callable L(t) or a table "
                             f"(times (K,), values (K, {d}, {d}) or (K, {N}, {d}, {d})), "
                             f"found {type(L).__name__}") from None
        if L.shape not in ((d, d), (N, d, d)):
            raise ValueError(f"L: expected shape ({d}, {d}) or ({N}, {d}, {d}), found {L.shape}")
        return L

    @property
    def time_dependent(self):
        """True for a callable or a table."""
        return self.constant is None

    def _table(self, times, values):
        d, N = self.d, self.N
        try:
            times = np.array(times, dtype=float)
            values = np.array(values, dtype=float)
        except (TypeError, ValueError):
            raise ValueError("L: table (times, values): expected numeric arrays") from None
        if times.ndim != 1 or times.size < 1:
            raise ValueError(f"L: table times: expected shape (K,) with K ≥ 1, found "
                             f"{times.shape}")
        K = times.size
        if values.shape not in ((K, d, d), (K, N, d, d)):
            raise ValueError(f"L: table values: expected shape ({K}, {d}, {d}) or "
                             f"({K}, {N}, {d}, {d}) for {K} times, found {values.shape}")
        if not np.all(np.isfinite(times)):
            raise ValueError("L: table times: expected finite values, found NaN or inf")
        if K > 1 and not np.all(np.diff(times) > 0):
            k = int(np.flatnonzero(np.diff(times) <= 0)[0])
            raise ValueError(f"L: table times: expected strictly increasing times, found "
                             f"times[{k}] = {times[k]:g} ≥ times[{k + 1}] = {times[k + 1]:g}")
        if not np.all(np.isfinite(values)):
            raise ValueError("L: table values: expected finite values, found NaN or inf")
        return times, values

    def __call__(self, t):
        if self.constant is not None:
            return self.constant
        if self._func is not None:
            return self._checked(self._func(t), t)
        times, values = self._times, self._values
        k = int(np.searchsorted(times, t, side="right")) - 1
        if k < 0:
            return values[0]
        if k >= times.size - 1:
            return values[-1]
        w = (t - times[k]) / (times[k + 1] - times[k])
        return values[k] + w * (values[k + 1] - values[k])

    def _checked(self, value, t):
        d, N = self.d, self.N
        try:
            value = np.asarray(value, dtype=float)
        except (TypeError, ValueError):
            raise ValueError(f"L: the callable L(t) returned a non-numeric "
                             f"{type(value).__name__} at t = {t:g} s") from None
        if value.shape not in ((d, d), (N, d, d)):
            raise ValueError(f"L: the callable L(t) returned shape {value.shape} at t = {t:g} s, "
                             f"expected ({d}, {d}) or ({N}, {d}, {d})")
        if not np.all(np.isfinite(value)):
            raise ValueError(f"L: the callable L(t) returned NaN or inf at t = {t:g} s")
        return value


def _ndim(x):
    try:
        return np.ndim(x)
    except ValueError:  # ragged
        return -1


def _prepare(model, L, a0):
    if not isinstance(model, OrientationModel):
        raise ValueError(f"model: expected an OrientationModel, found {model!r}")
    d = model.dim
    a0 = np.asarray(a0, dtype=float)
    if a0.shape == (d, d):
        a0 = a0[None]
    if a0.ndim != 3 or a0.shape[-2:] != (d, d):
        raise ValueError(f"a0: expected shape (N, {d}, {d}) or ({d}, {d}), found {a0.shape}")
    grad = _Gradient(L, d, a0.shape[0])
    return grad, a0, _scale(grad.initial, a0.shape[0])


def _scale(L, N):
    """Flow scale ``s = max(γ̇, ω)`` per point (N,), with 1 where the flow is at rest."""
    scale = np.broadcast_to(_flow_scale(L), (N,))
    return np.where(scale > 0, scale, 1.0)


def _refuse_steady(grad, steady_tol, name):
    if grad.time_dependent and steady_tol is not None:
        raise ValueError(f"steady_tol: {name} with a time-dependent L (a {grad.kind}) runs to "
                         "t_end; the steady-state test ‖F(a, L)‖ → 0 assumes a constant L, so "
                         f"give steady_tol=None (found {steady_tol!r})")


def _rhs(model):
    d = model.dim

    def f(x, L):
        return to_unknowns(model.rate(from_unknowns(x, d), L))
    return f


def rk4(model, L, a0, t_end, *, dt=None, n_steps=None, steady_tol=None, keep=True):
    """Fixed-step classical RK4 of ``Da/Dt = F(a, L(t))`` (Eqs. 6.1/6.12; spec 06 §7).

    Per step ``h`` from ``t_n``: ``k1 = F(x_n, L(t_n))``, ``k2 = F(x_n + h/2 k1, L(t_n + h/2))``,
    ``k3 = F(x_n + h/2 k2, L(t_n + h/2))``, ``k4 = F(x_n + h k3, L(t_n + h))`` and
    ``x_{n+1} = x_n + h/6 (k1 + 2k2 + 2k3 + k4)``. A constant L is the same scheme with L fixed.

    Args:
        model: the orientation model.
        L: velocity gradient, 1/s: a constant (d, d) or (N, d, d); a callable
            ``L(t)`` returning (d, d) or (N, d, d); or a table ``(times (K,), values (K, d, d)
            or (K, N, d, d))``, piecewise linear in t and constant beyond the ends (module
            docstring).
        a0: initial tensors (N, d, d) or (d, d).
        t_end: end time (s), > 0.
        dt: step (s); shortened to end exactly at t_end. Give dt or n_steps.
        n_steps: number of steps.
        steady_tol: stop once every point has ``‖R‖₂ < steady_tol·s`` (None: run to t_end).
            It must be None when L depends on time.
        keep: store every step (True) or only the final state (False).

    Returns:
        :class:`Transient`.

    Raises:
        ValueError: bad shapes, times or step options. Also a bad L: wrong shapes, non-increasing
            or non-finite table times, non-finite values, a callable returning a wrong shape, or
            ``steady_tol`` given with a time-dependent L.
        RuntimeError: a stage left the domain of the model (the step is too large).
    """
    grad, a0, scale = _prepare(model, L, a0)
    if not t_end > 0:
        raise ValueError(f"t_end: expected a positive time (s), found {t_end!r}")
    if (dt is None) == (n_steps is None):
        raise ValueError("dt: give exactly one of dt and n_steps")
    _refuse_steady(grad, steady_tol, "rk4")
    if n_steps is None:
        if not dt > 0:
            raise ValueError(f"dt: expected a positive step (s), found {dt!r}")
        n_steps = int(np.ceil(t_end / dt - 1e-12))
    if not (int(n_steps) == n_steps and n_steps >= 1):
        raise ValueError(f"n_steps: expected a positive integer, found {n_steps!r}")
    n_steps = int(n_steps)
    h = t_end / n_steps
    f = _rhs(model)
    x = to_unknowns(a0)
    L1 = grad.initial
    k1 = f(x, L1)
    ts, xs, rs = [0.0], [x.copy()], [np.linalg.norm(k1, axis=-1)]
    n_eval, steady, t_steady, message = 1, False, None, f"reached t_end = {t_end:g} s"
    if steady_tol is not None and np.all(rs[0] < steady_tol * scale):
        steady, t_steady, message = True, 0.0, "steady at t = 0"
        n_steps = 0
    for step in range(1, n_steps + 1):
        # L at t_n + h/2 (stages 2 and 3) and t_{n+1} (stage 4 and the next k1), outside the
        # try: a bad value from a callable is a ValueError about L, not an unstable step
        L0, Lh, L1 = L1, grad((step - 1) * h + 0.5 * h), grad(step * h)
        try:
            k2 = f(x + 0.5 * h * k1, Lh)
            k3 = f(x + 0.5 * h * k2, Lh)
            k4 = f(x + h * k3, L1)
            x = x + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
            k1 = f(x, L1)
        except ValueError as err:  # a stage left the domain of the closure or the model
            rate = float(np.max(scale if not grad.time_dependent else _scale(L0, x.shape[0])))
            raise RuntimeError(
                f"RK4: the step dt = {h:.4g} s is unstable for this flow and model (a stage "
                f"at t = {(step - 1) * h:.4g} s left the orientation tensors' domain: {err}); "
                f"reduce [time] dt well below 1/rate = {1 / rate:.3g} s, or "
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

    The right-hand side is ``F(a, L(t))`` (Eqs. 6.1/6.12) at the solver's own stage times.

    Args:
        model: the orientation model.
        L: velocity gradient, 1/s: a constant (d, d) or (N, d, d); a callable
            ``L(t)`` returning (d, d) or (N, d, d); or a table ``(times (K,), values (K, d, d)
            or (K, N, d, d))``, piecewise linear in t and constant beyond the ends (module
            docstring).
        a0: initial tensors (N, d, d) or (d, d).
        t_end: end time (s), > 0.
        method: a solve_ivp method (default "DOP853").
        rtol: relative tolerance.
        atol: absolute tolerance.
        steady_tol: terminal event at ``max ‖R‖₂/s = steady_tol`` (None: run to t_end). The
            default 1e-8 applies to a constant L. A time-dependent L needs
            ``steady_tol=None``; any other value raises ValueError.
        t_eval: output times (None: the integrator's own steps).

    Returns:
        :class:`Transient`.

    Raises:
        ValueError: bad shapes or times. Also a bad L (see :func:`rk4`), or a time-dependent L
            with ``steady_tol`` not None.
        RuntimeError: when solve_ivp itself fails (its message is carried).
    """
    grad, a0, scale = _prepare(model, L, a0)
    if not t_end > 0:
        raise ValueError(f"t_end: expected a positive time (s), found {t_end!r}")
    _refuse_steady(grad, steady_tol, "integrate")
    N, n = a0.shape[0], a0.shape[-1] * (a0.shape[-1] + 1) // 2 - 1
    f = _rhs(model)
    count = [0]

    def rhs(t, y):
        count[0] += 1
        return f(y.reshape(N, n), grad(t)).ravel()

    events = None
    x0 = to_unknowns(a0)
    if steady_tol is not None:  # a constant L (refused above otherwise)
        Lc = grad.constant
        if np.all(np.linalg.norm(f(x0, Lc), axis=-1) < steady_tol * scale):
            a = from_unknowns(x0[None], model.dim)
            return Transient(np.array([0.0]), a, np.linalg.norm(f(x0, Lc), axis=-1)[None], True,
                             0.0, method, 1, "steady at t = 0")

        def event(t, y):
            r = np.linalg.norm(f(y.reshape(N, n), Lc), axis=-1)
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
    rn = np.array([np.linalg.norm(f(y, grad(t)), axis=-1) for t, y in zip(ts, ys, strict=True)])
    return Transient(ts, from_unknowns(ys, model.dim), rn, steady, t_steady, method,
                     int(count[0]), message)


def long_time_state(model, L, a0, t_max, *, steady_tol=1e-8, rtol=1e-10, atol=1e-12):
    """The steady state reached by time integration (the reference of spec 06 §7 and §10 item 6).

    Args:
        model: the orientation model.
        L: constant velocity gradient (d, d) or (N, d, d), 1/s. A callable or a table is refused:
            the steady state ``F(a, L) = 0`` of a time-dependent flow is not defined. For its
            history use :func:`integrate` or :func:`rk4` with ``steady_tol=None``.
        a0: initial tensors (N, d, d) or (d, d).
        t_max: longest time allowed (s).
        steady_tol: event tolerance on ``‖R‖₂/s``.
        rtol: relative tolerance of DOP853.
        atol: absolute tolerance of DOP853.

    Returns:
        (a (N, d, d), t_steady).

    Raises:
        ValueError: bad inputs, or a time-dependent L.
        RuntimeError: if the steady state is not reached by t_max.
    """
    if callable(L) or (isinstance(L, tuple) and len(L) == 2 and _ndim(L[1]) >= 3):
        kind = "callable" if callable(L) else "table"
        raise ValueError(f"L: long_time_state needs a constant velocity gradient, found a {kind}; "
                         "a steady state F(a, L) = 0 is not defined for a time-dependent L (use "
                         "integrate(..., steady_tol=None) or rk4 for its history)")
    tr = integrate(model, L, a0, t_max, rtol=rtol, atol=atol, steady_tol=steady_tol)
    if not tr.steady:
        raise RuntimeError(f"no steady state by t = {t_max:g} s (|R| = "
                           f"{tr.residual_norm[-1].max():.3e}); raise t_max")
    return tr.a[-1], tr.t_steady
