# SPDX-License-Identifier: MIT
"""Streamlines through a 2D macro flow: seeding, adaptive RK, sampling, zones (spec 07 §2.1–2.3).

Works on any object with the macro-flow interface (``comm``, ``evaluate``, ``zone``, ``inlet``,
``exit_x``, ``print_speed``, ``capillary_entrance_y``, ``nozzle_exit_y``; see
:mod:`fenicsvoid.coupling.analytic_flows`), e.g. the FE deposition flow.

1. **Seeding** (spec 07 §2.1 [CHOICE]): N points on Γ1 at equal flux fractions ``(i − 0.5)/N``
   (i = 1…N, numbered from the first end point of ``flow.inlet``, the left wall), plus the exact
   geometric centreline ψc (``label = "psi_c"``, ``id = 0``). The flux ``q(s) = ∫_0^s u·n dl``
   along Γ1 is integrated with 8-point Gauss–Legendre on ``panels`` equal panels (exact for the
   parabolic inflow, and for P2 velocities on panels inside one cell), and inverted by Newton
   iterations on the same quadrature (to rounding). n is oriented so that the total flux is
   positive.
2. **Integration** (§2.2): ``dX/dt = u(X)`` by the embedded Dormand–Prince 5(4) pair (the
   tableau of :class:`scipy.integrate.RK45`, with its 4th-order dense output), written here for
   all streamlines at once so that each stage is ONE collective ``flow.evaluate`` of the stage
   points of every active streamline. Every rank integrates with identical data, so every rank
   makes the same calls in the same order. Defaults rtol = 1e-8, atol = ``1e-6·|Γ1|`` (§2.2 uses D).
   Step control: RMS error norm, factor ``0.9 err^(−1/5)`` clipped to [0.2, 10].
3. **Stopping**: at ``x ≥ exit_x`` (the crossing located on the dense output by bisection; the
   streamline ends exactly on ``x = exit_x``), at ``t_max``, or when the flow leaves the domain.
   A step whose stage points leave the domain is retried with h/4; when the Euler prediction of
   the step crosses ``exit_x`` (an FE flow is not defined beyond Γ5) the step is instead
   shortened to 0.999 of the predicted time to the exit, and once the remaining distance is
   below atol the path is closed by an Euler step onto ``x = exit_x`` (error ≤ atol). Statuses:
   ``"exit"``, ``"t_max"``, ``"left_domain"`` (h below 1e-12 of the initial step while stages
   are outside and not near the exit), ``"stalled"`` (``|u| = 0``, e.g. a wall point),
   ``"max_steps"``. ``strict=True`` raises for anything but exit/t_max.
4. **Sampling** (§2.2–2.3): uniform times ``t_k = k T/n`` with ``n = ceil(T/Δt_out)``,
   ``Δt_out = min(dt_out, 0.02/max‖L‖_F)`` (‖L‖_F over all accepted stages ≥ the spectral norm),
   but at most ``max_samples`` intervals (the lip singularities of §1.7 would otherwise ask for
   millions). The positions come from the dense output, then u, L, p from one collective
   evaluation of all samples of all streamlines. L is made trace-free (§2.3); γ̇ = sqrt(2D:D);
   flow-type ξ = (γ̇ − ω)/(γ̇ + ω), ω = sqrt(2W:W) (spec 07 §5 item 12, B.16), NaN where
   L = 0 (undefined); arc length by the trapezoidal rule on ``|u(t_k)|`` (exact for ``|u|``
   constant).
5. **Zones** (§2.3): Zone 1 = first downward crossing of ``y = capillary_entrance_y``; Zone 2 =
   the next downward crossing of ``y = nozzle_exit_y``; Zone 3 = first sample after Zone 2 with
   ``|u − V_s e_x| < 0.01 V_s``. Crossing times by bisection on the dense output; a level
   that is NaN (analytic flows) or never crossed gives None.
"""

import dataclasses
import math

import numpy as np
from scipy.integrate import RK45

from fenicsvoid import kinematics

__all__ = ["Seeds", "Streamline", "Trajectory", "feature_labels", "flux_across", "sample",
           "seed_inlet", "streamlines", "trace"]

_A, _B, _C, _E, _P = RK45.A, RK45.B, RK45.C, RK45.E, RK45.P
_GL_X, _GL_W = np.polynomial.legendre.leggauss(8)
_STATUS_OK = ("exit", "t_max")


# --------------------------------------------------------------------------------- seeding
@dataclasses.dataclass(frozen=True)
class Seeds:
    """Seed points on Γ1.

    Attributes:
        points: (M, 2) seed positions, m.
        fractions: (M,) flux fraction q(s)/Q of each seed.
        ids: (M,) 1…N for the flux seeds, 0 for the centreline.
        labels: (M,) ``"psi1"``… and ``"psi_c"``.
        flux: total flux Q through Γ1 per unit depth, m²/s.
        normal: the unit normal n used (total flux positive).
    """

    points: np.ndarray
    fractions: np.ndarray
    ids: np.ndarray
    labels: tuple
    flux: float
    normal: np.ndarray


def _segment(a, b):
    a, b = np.asarray(a, float), np.asarray(b, float)
    d = b - a
    length = float(np.linalg.norm(d))
    if not length > 0:
        raise ValueError(f"segment: expected two distinct end points, found {a}, {b}")
    return a, d, length


def _normal_flux(flow, a, d, s_lo, s_hi, normal):
    """∫_{s_lo}^{s_hi} u·n dl along x = a + s d (arrays of intervals, 8-point GL); collective."""
    s_lo, s_hi = np.atleast_1d(s_lo).astype(float), np.atleast_1d(s_hi).astype(float)
    half = 0.5 * (s_hi - s_lo)
    s = 0.5 * (s_hi + s_lo)[:, None] + half[:, None] * _GL_X[None, :]
    X = a + s.reshape(-1, 1) * d
    u, _, _, found = flow.evaluate(X)
    if not np.all(found):
        k = int(np.flatnonzero(~found)[0])
        raise RuntimeError(f"flux: the point {X[k].tolist()} on the section is outside the flow")
    un = (u @ normal).reshape(s.shape)
    return np.linalg.norm(d) * half * (un @ _GL_W)


def flux_across(flow, a, b, *, panels=64):
    """Flux ∫ u·n dl across the segment a → b, n = d rotated by −90° (m²/s); collective.

    Args:
        flow: macro flow (interface of :mod:`fenicsvoid.coupling.analytic_flows`).
        a: first end point (2,), m.
        b: second end point (2,), m.
        panels: number of Gauss–Legendre panels.
    """
    a, d, length = _segment(a, b)
    normal = np.array([d[1], -d[0]]) / length
    edges = np.linspace(0.0, 1.0, panels + 1)
    return float(np.sum(_normal_flux(flow, a, d, edges[:-1], edges[1:], normal)))


def seed_inlet(flow, n=22, *, centreline=True, panels=200, newton_iterations=30):
    """Seeds on Γ1 at flux fractions (i − 0.5)/n and the centreline (spec 07 §2.1); collective.

    Args:
        flow: macro flow.
        n: number of flux seeds N ≥ 1.
        centreline: add ψc at the geometric midpoint of Γ1.
        panels: Gauss–Legendre panels of the flux integral.
        newton_iterations: maximum Newton iterations of the inversion.

    Returns:
        :class:`Seeds` (flux seeds first, then ψc).

    Raises:
        ValueError: n < 1 or no net flux through Γ1; RuntimeError: inversion not converged.
    """
    if not (isinstance(n, int | np.integer) and n >= 1):
        raise ValueError(f"n: expected a positive number of streamlines, found {n!r}")
    a, d, length = _segment(*flow.inlet)
    normal = np.array([d[1], -d[0]]) / length
    edges = np.linspace(0.0, 1.0, panels + 1)
    q = _normal_flux(flow, a, d, edges[:-1], edges[1:], normal)
    Q = float(np.sum(q))
    if Q < 0:
        normal, q, Q = -normal, -q, -Q
    if not Q > 0:
        raise ValueError(f"inlet: expected a net flux through Γ1 {flow.inlet}, found {Q:.3g}")
    cum = np.concatenate([[0.0], np.cumsum(q)])
    fractions = (np.arange(1, n + 1) - 0.5) / n
    target = fractions * Q
    k = np.clip(np.searchsorted(cum, target) - 1, 0, panels - 1)
    s = edges[k] + (target - cum[k]) / np.maximum(q[k], 1e-300) * (edges[k + 1] - edges[k])
    for _ in range(newton_iterations):
        f = cum[k] + _normal_flux(flow, a, d, edges[k], s, normal) - target
        u, _, _, _ = flow.evaluate(a + s[:, None] * d)
        dfds = (u @ normal) * length
        step = f / np.where(dfds > 0, dfds, np.inf)
        s = np.clip(s - step, edges[k], edges[k + 1])
        if np.all(np.abs(f) <= 4 * np.finfo(float).eps * Q):
            break
    else:
        raise RuntimeError(f"seed_inlet: flux inversion did not converge: residuals "
                           f"{np.abs(f).max():.3g} of Q = {Q:.3g}")
    points = a + s[:, None] * d
    ids = list(range(1, n + 1))
    labels = [f"psi{i}" for i in ids]
    if centreline:
        mid = a + 0.5 * d
        q_mid = float(np.sum(_normal_flux(flow, a, d, [0.0], [0.5], normal)))
        points = np.vstack([points, mid])
        fractions = np.append(fractions, q_mid / Q)
        ids.append(0)
        labels.append("psi_c")
    return Seeds(points, np.asarray(fractions), np.array(ids), tuple(labels), Q, normal)


def feature_labels(n=22):
    """The paper's feature streamlines mapped onto ours (spec 07 §2.1 [CHOICE]).

    ψ4 → ``psi4``, ψ10 ("centre") → ``psi_c``, ψ18 → the mirror of ψ4, ``psi{n − 3}``.
    """
    return {"psi4": "psi4", "psi10": "psi_c", "psi18": f"psi{n - 3}"}


# --------------------------------------------------------------------------------- integration
@dataclasses.dataclass
class Trajectory:
    """Dense output of one integrated streamline.

    Attributes:
        t0: (S,) step start times; h: (S,) step sizes; y0: (S, 2) step start points;
        Q: (S, 2, 4) dense-output coefficients, ``y(t0 + θh) = y0 + h Q [θ, θ², θ³, θ⁴]``.
        t_end: end time (s); x_end: end point (2,).
        status: see the module docstring; max_gradient: max ‖L‖_F over accepted stages (1/s);
        evaluations: number of stage evaluations; rejected: rejected steps.
    """

    t0: np.ndarray
    h: np.ndarray
    y0: np.ndarray
    Q: np.ndarray
    t_end: float
    x_end: np.ndarray
    status: str
    max_gradient: float
    evaluations: int
    rejected: int

    def __call__(self, t):
        """Positions (n, 2) at times t (n,) in [0, t_end]."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        if len(self.t0) == 0:
            return np.repeat(self.x_end[None, :], len(t), axis=0)
        k = np.clip(np.searchsorted(self.t0, t, side="right") - 1, 0, len(self.t0) - 1)
        theta = (t - self.t0[k]) / self.h[k]
        powers = np.cumprod(np.repeat(theta[:, None], 4, axis=1), axis=1)
        out = self.y0[k] + self.h[k][:, None] * np.einsum("nik,nk->ni", self.Q[k], powers)
        out[t >= self.t_end] = self.x_end
        return out


def _rhs(flow, Y):
    u, grad, _, found = flow.evaluate(Y)
    norm = np.sqrt(np.einsum("nij,nij->n", np.nan_to_num(grad), np.nan_to_num(grad)))
    return np.nan_to_num(u), norm, np.asarray(found, dtype=bool)


def _dense_x(y0, h, Q, theta):
    powers = np.array([theta, theta ** 2, theta ** 3, theta ** 4])
    return y0 + h * Q @ powers


def trace(flow, points, *, rtol=1e-8, atol=None, t_max=math.inf, max_steps=100000,
          initial_step=None):
    """Integrate ``dX/dt = u(X)`` from each point with Dormand–Prince 5(4); collective.

    Args:
        flow: macro flow.
        points: (M, 2) start points, m (identical on every rank).
        rtol: relative tolerance.
        atol: absolute tolerance (m), default ``1e-6·|Γ1|``.
        t_max: stop time (s) (default: until the exit).
        max_steps: accepted steps per streamline before giving up.
        initial_step: first step (s), default ``1e-3·|Γ1|/|u(X0)|``.

    Returns:
        list of M :class:`Trajectory`.
    """
    Y = np.array(points, dtype=float, ndmin=2)
    M = len(Y)
    ell = float(np.linalg.norm(np.subtract(*flow.inlet)))
    atol = 1e-6 * ell if atol is None else float(atol)
    if not (rtol > 0 and atol > 0):
        raise ValueError(f"tolerances: expected rtol, atol > 0, found {rtol}, {atol}")
    exit_x = float(flow.exit_x)
    F, G, found = _rhs(flow, Y)
    speed = np.linalg.norm(F, axis=1)
    t = np.zeros(M)
    h = np.where(speed > 0, 1e-3 * ell / np.maximum(speed, 1e-300), 0.0)
    if initial_step is not None:
        h[:] = float(initial_step)
    h = np.minimum(h, t_max)
    h_first = h.copy()
    max_grad = np.where(found, G, 0.0)
    status = np.array([""] * M, dtype=object)
    status[~found] = "left_domain"
    status[found & (speed == 0)] = "stalled"
    status[found & (Y[:, 0] >= exit_x)] = "exit"
    steps = [[] for _ in range(M)]
    n_eval = np.ones(M, dtype=int)
    n_rej = np.zeros(M, dtype=int)
    x_end = Y.copy()
    t_end = np.zeros(M)
    while True:
        act = np.flatnonzero(status == "")
        if act.size == 0:
            break
        y, f, hh = Y[act], F[act], h[act]
        K = np.zeros((7, act.size, 2))
        K[0] = f
        inside = np.ones(act.size, dtype=bool)
        grads = [G[act]]
        for s in range(1, 6):
            ys = y + hh[:, None] * np.einsum("k,kni->ni", _A[s, :s], K[:s])
            K[s], g, ok = _rhs(flow, ys)
            inside &= ok
            grads.append(g)
        y_new = y + hh[:, None] * np.einsum("k,kni->ni", _B, K[:6])
        K[6], g_new, ok = _rhs(flow, y_new)
        inside &= ok
        grads.append(g_new)
        n_eval[act] += 6
        scale = atol + rtol * np.maximum(np.abs(y), np.abs(y_new))
        err = np.sqrt(np.mean((hh[:, None] * np.einsum("k,kni->ni", _E, K) / scale) ** 2, axis=1))
        for j, i in enumerate(act):
            if not inside[j]:
                n_rej[i] += 1
                ux = F[i, 0]
                to_exit = (exit_x - Y[i, 0]) / ux if ux > 0 else math.inf
                if to_exit <= hh[j] and (exit_x - Y[i, 0]) <= atol:
                    x_end[i] = Y[i] + to_exit * F[i]
                    x_end[i, 0] = exit_x
                    t_end[i] = t[i] + to_exit
                    status[i] = "exit"
                    continue
                if to_exit < hh[j]:
                    # strictly shorter than the rejected step: a retry never repeats itself
                    h[i] = 0.999 * to_exit
                    continue
                h[i] = 0.25 * hh[j]
                if h[i] < 1e-12 * h_first[i]:
                    status[i] = "left_domain"
                    x_end[i], t_end[i] = Y[i], t[i]
                continue
            if err[j] > 1.0:
                n_rej[i] += 1
                h[i] = hh[j] * max(0.2, 0.9 * err[j] ** -0.2)
                continue
            Qc = K[:, j, :].T @ _P  # (2, 4)
            t_new = t[i] + hh[j]
            max_grad[i] = max(max_grad[i], max(g[j] for g in grads))
            if y_new[j, 0] >= exit_x:
                lo, hi = 0.0, 1.0
                for _ in range(60):
                    mid = 0.5 * (lo + hi)
                    if _dense_x(Y[i], hh[j], Qc, mid)[0] >= exit_x:
                        hi = mid
                    else:
                        lo = mid
                steps[i].append((t[i], hh[j], Y[i].copy(), Qc))
                x_end[i] = _dense_x(Y[i], hh[j], Qc, hi)
                x_end[i, 0] = exit_x
                t_end[i] = t[i] + hi * hh[j]
                status[i] = "exit"
                continue
            steps[i].append((t[i], hh[j], Y[i].copy(), Qc))
            t[i], Y[i], F[i], G[i] = t_new, y_new[j], K[6, j], g_new[j]
            factor = 10.0 if err[j] == 0 else min(10.0, max(0.2, 0.9 * err[j] ** -0.2))
            h[i] = hh[j] * factor
            if t[i] >= t_max * (1 - 1e-14):
                status[i] = "t_max"
                x_end[i], t_end[i] = Y[i], t[i]
            elif len(steps[i]) >= max_steps:
                status[i] = "max_steps"
                x_end[i], t_end[i] = Y[i], t[i]
            elif not np.any(F[i]):
                status[i] = "stalled"
                x_end[i], t_end[i] = Y[i], t[i]
            else:
                h[i] = min(h[i], t_max - t[i])
    out = []
    for i in range(M):
        if steps[i]:
            t0, hs, y0, Qs = (np.array(v) for v in zip(*steps[i], strict=True))
        else:
            t0, hs, y0, Qs = np.zeros(0), np.zeros(0), np.zeros((0, 2)), np.zeros((0, 2, 4))
        out.append(Trajectory(t0, hs, y0, Qs, float(t_end[i]), x_end[i].copy(),
                              str(status[i]), float(max_grad[i]), int(n_eval[i]),
                              int(n_rej[i])))
    return out


# --------------------------------------------------------------------------------- sampling
@dataclasses.dataclass
class Streamline:
    """One sampled streamline (spec 07 §2.3); arrays over the K samples.

    Attributes:
        id, label: 1…N, or 0 / ``"psi_c"`` for the centreline.
        flux_fraction: q/Q at the seed.
        t: (K,) s; x: (K, 2) m; u: (K, 2) m/s; L: (K, 2, 2) 1/s, trace-free, ``L_ij = ∂u_i/∂x_j``;
        p: (K,) Pa; gamma_dot: (K,) 1/s; xi: (K,) flow type; s: (K,) arc length, m;
        zone: (K,) region names of ``flow.zone``.
        zones: {"zone1", "zone2", "zone3"} → dict(t, index, x) or None.
        status, residence_time (s), dt_out (s), trajectory: the dense :class:`Trajectory`.
    """

    id: int
    label: str
    flux_fraction: float
    t: np.ndarray
    x: np.ndarray
    u: np.ndarray
    L: np.ndarray
    p: np.ndarray
    gamma_dot: np.ndarray
    xi: np.ndarray
    s: np.ndarray
    zone: np.ndarray
    zones: dict
    status: str
    residence_time: float
    dt_out: float
    trajectory: Trajectory

    def at(self, t):
        """Linear interpolation of (x, u, L, p) at times t (n,) (for diagnostics)."""
        t = np.atleast_1d(t)
        def lin(v):
            flat = v.reshape(len(self.t), -1)
            return np.column_stack([np.interp(t, self.t, c) for c in flat.T]).reshape(
                (len(t),) + v.shape[1:])
        return lin(self.x), lin(self.u), lin(self.L), lin(self.p[:, None])[:, 0]


def _flow_type(L):
    g, w = kinematics.scalar_rate(L), kinematics.vorticity_rate(L)
    total = g + w
    return np.divide(g - w, total, out=np.full_like(total, np.nan), where=total > 0)


def _crossing(tr, t, y, level, start=0):
    """First downward crossing of y = level at or after sample ``start``: (t*, index) or None.

    The bracketing samples are found on the samples, the time by bisection on the dense output.
    """
    if not math.isfinite(level):
        return None
    above = y[start:] > level
    idx = np.flatnonzero(above[:-1] & ~above[1:])
    if idx.size == 0:
        return None
    k = start + int(idx[0])
    lo, hi = t[k], t[k + 1]
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if tr(mid)[0, 1] > level:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi), k + 1


def _zones(flow, tr, t, x, u):
    zones = {"zone1": None, "zone2": None, "zone3": None}
    c1 = _crossing(tr, t, x[:, 1], float(flow.capillary_entrance_y))
    if c1 is not None:
        zones["zone1"] = {"t": float(c1[0]), "index": int(c1[1]), "x": tr(c1[0])[0].tolist()}
    c2 = _crossing(tr, t, x[:, 1], float(flow.nozzle_exit_y), 0 if c1 is None else c1[1] - 1)
    if c2 is not None:
        zones["zone2"] = {"t": float(c2[0]), "index": int(c2[1]), "x": tr(c2[0])[0].tolist()}
        vs = float(flow.print_speed)
        if vs > 0:
            dev = np.linalg.norm(u[c2[1]:] - np.array([vs, 0.0]), axis=1)
            hit = np.flatnonzero(dev < 0.01 * vs)
            if hit.size:
                k = c2[1] + int(hit[0])
                zones["zone3"] = {"t": float(t[k]), "index": k, "x": x[k].tolist()}
    return zones


def sample(flow, seeds, trajectories, *, dt_out=None, max_samples=20000, min_samples=200):
    """Resample trajectories at uniform Δt_out and evaluate u, L, p there; collective.

    Args:
        flow: macro flow.
        seeds: the :class:`Seeds` of the trajectories.
        trajectories: list of :class:`Trajectory`.
        dt_out: sampling step (s), default 0.02/max‖L‖_F (spec 07 §2.2).
        max_samples: upper bound on the number of intervals per streamline.
        min_samples: lower bound on the number of intervals per streamline.

    Returns:
        list of :class:`Streamline`.

    Raises:
        RuntimeError: a sample point outside the flow.
    """
    grids, meta = [], []
    for tr in trajectories:
        T = tr.t_end
        dt = 0.02 / tr.max_gradient if tr.max_gradient > 0 else math.inf
        if dt_out is not None:
            dt = min(dt, float(dt_out))
        n = int(np.clip(math.ceil(T / dt) if math.isfinite(dt) and T > 0 else min_samples,
                        min_samples, max_samples))
        grid = np.linspace(0.0, T, n + 1)
        grids.append(grid)
        meta.append(T / n if n else 0.0)
    X = [tr(g) for tr, g in zip(trajectories, grids, strict=True)]
    allX = np.vstack(X)
    u, grad, p, found = flow.evaluate(allX)
    if not np.all(found):
        # points exactly on the exit boundary may miss the FE cells: pull back along the path
        missing = np.flatnonzero(~found)
        offsets = np.cumsum([0] + [len(g) for g in grids])
        back = allX.copy()
        for k in missing:
            i = int(np.searchsorted(offsets, k, side="right") - 1)
            back[k] = trajectories[i](grids[i][k - offsets[i]] * (1 - 1e-9))[0]
        u2, g2, p2, f2 = flow.evaluate(back[missing])
        if not np.all(f2):
            k = int(missing[np.flatnonzero(~f2)[0]])
            raise RuntimeError(f"streamline sampling: the point {allX[k].tolist()} is outside "
                               f"the flow")
        u[missing], grad[missing], p[missing] = u2, g2, p2
    zones_all = np.asarray(flow.zone(allX))
    out, start = [], 0
    for i, (tr, grid, x) in enumerate(zip(trajectories, grids, X, strict=True)):
        sl = slice(start, start + len(grid))
        start += len(grid)
        L = kinematics.deviatoric(grad[sl])
        speed = np.linalg.norm(u[sl], axis=1)
        s = np.concatenate([[0.0], np.cumsum(0.5 * (speed[1:] + speed[:-1]) * np.diff(grid))])
        out.append(Streamline(
            id=int(seeds.ids[i]), label=seeds.labels[i],
            flux_fraction=float(seeds.fractions[i]), t=grid, x=x, u=u[sl], L=L, p=p[sl],
            gamma_dot=kinematics.scalar_rate(L), xi=_flow_type(L), s=s, zone=zones_all[sl],
            zones=_zones(flow, tr, grid, x, u[sl]), status=tr.status, residence_time=tr.t_end,
            dt_out=meta[i], trajectory=tr))
    return out


def streamlines(flow, n=22, *, centreline=True, rtol=1e-8, atol=None, t_max=math.inf,
                dt_out=None, max_samples=20000, strict=True):
    """Seed, integrate and sample the streamlines of a macro flow (spec 07 §2); collective.

    Args:
        flow: macro flow.
        n: number of flux seeds (22 in the dissertation).
        centreline: add ψc.
        rtol: relative integration tolerance.
        atol: absolute integration tolerance (m; default ``1e-6·|Γ1|``).
        t_max: stop time (s).
        dt_out: sampling step (s), default 0.02/max‖L‖_F.
        max_samples: cap on the samples per streamline.
        strict: raise unless every streamline ended at the exit or at t_max.

    Returns:
        list of :class:`Streamline` (ψ1…ψN, then ψc).

    Raises:
        RuntimeError: (strict) a streamline left the domain, stalled or ran out of steps.
    """
    seeds = seed_inlet(flow, n, centreline=centreline)
    trajs = trace(flow, seeds.points, rtol=rtol, atol=atol, t_max=t_max)
    if strict:
        bad = [(lab, tr.status, tr.x_end.tolist()) for lab, tr in
               zip(seeds.labels, trajs, strict=True) if tr.status not in _STATUS_OK]
        if bad:
            raise RuntimeError(f"streamlines did not reach the exit x = {flow.exit_x}: {bad}")
    return sample(flow, seeds, trajs, dt_out=dt_out, max_samples=max_samples)
