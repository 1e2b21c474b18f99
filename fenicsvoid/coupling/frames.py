# SPDX-License-Identifier: MIT
"""The macro deposition plane and the fibre models' plane; the fibre history along a streamline.

**The one mapping** (:func:`to_fibre_plane`). The fibre models (:mod:`fenicsvoid.jeffery`,
:mod:`fenicsvoid.fibre`) are planar in the (X2, X3) plane of :mod:`fenicsvoid.kinematics`
(spec 05 §1), with 2D coordinates ``(y1, y2) = (X2, X3)`` and the ellipse angle φ measured from
y1 towards y2 (counter-clockwise). The macro flow lives in the deposition frame (x, y) of spec 07
§9.5. We identify ``(y1, y2) = (x, y)`` — a proper rotation-free identification, so the in-plane
gradient is the macro ``∇u`` itself (made trace-free), and ``φ = θ``, the fibre angle measured
counter-clockwise from the macro x axis (spec 07 §2.4 [CHOICE]: CCW from global x). Check
(spec 07 V8): macro simple shear ``u_x = γ̇ y`` gives ``θ' = −(γ̇/2)(1 − κ cos 2θ)`` and the
period ``2π(r_e + 1/r_e)/γ̇`` (38.75 s for r_e = 6, γ̇ = 1); the homogeneous shear of the fibre
scenes (``v3 = γ̇ X2``) is the macro flow ``u_y = γ̇ x``.

**Time stepping** (:func:`rk4_angles`): classical RK4 on the angles of all initial orientations
at once, with the step equal to ``stride`` sampling intervals of the streamline, and L(t) at the
stage times from a cubic spline through the streamline samples (exact for constant L; spec 07
§5 item 7: ``Δt ≤ 0.02/|L|max`` is the sampling step). Both fidelities use this driver, so their
difference is the model only.

**Angles**: the default initial set is θ0 ∈ [−π/2, π/2] in steps of π/12 (13 angles, spec 07
§2.5), in the global frame. Angles are continuous in time; :func:`fold` maps to (−π/2, π/2].
"""

import dataclasses

import numpy as np
from scipy.interpolate import CubicSpline

from fenicsvoid import kinematics

__all__ = ["FibreHistory", "GradientPath", "default_initial_angles", "fold", "rk4_angles",
           "to_fibre_plane"]


def to_fibre_plane(grad_u):
    """Macro ∇u in (x, y) → the trace-free in-plane gradient of the fibre models, (y1, y2).

    The identification is ``(y1, y2) = (X2, X3) = (x, y)``, ``φ = θ`` (module docstring).

    Args:
        grad_u: (..., 2, 2), ``grad_u[..., i, j] = ∂u_i/∂x_j``, 1/s.

    Returns:
        L2, (..., 2, 2), 1/s, for :func:`fenicsvoid.jeffery.orbits.planar_angular_velocity` and
        :func:`fenicsvoid.kinematics.local_gradient` with ``orbits.planar_rotation(θ)``.
    """
    L = np.asarray(grad_u, dtype=float)
    if L.shape[-2:] != (2, 2):
        raise ValueError(f"grad_u: expected (..., 2, 2), found shape {L.shape}")
    return kinematics.deviatoric(L)


def default_initial_angles(n=13):
    """θ0 ∈ [−π/2, π/2], n equally spaced (13: steps of π/12, spec 07 §2.5), rad."""
    return np.linspace(-0.5 * np.pi, 0.5 * np.pi, n)


def fold(theta):
    """Angles modulo π in (−π/2, π/2] (a fibre has no preferred end)."""
    theta = np.asarray(theta, dtype=float)
    out = theta - np.pi * np.round(theta / np.pi)
    return np.where(out <= -0.5 * np.pi, out + np.pi, out)


class GradientPath:
    """L(t) along a streamline: a cubic spline through the samples, in the fibre plane.

    Args:
        t: (K,) sample times, s, increasing.
        L: (K, 2, 2) macro gradients, 1/s.
    """

    def __init__(self, t, L):
        self.t = np.asarray(t, dtype=float)
        L2 = to_fibre_plane(L)
        self.constant = bool(np.all(L2 == L2[0]))
        self.L0 = L2[0]
        self._spline = None if self.constant or len(self.t) < 3 else \
            CubicSpline(self.t, L2.reshape(len(self.t), 4), axis=0)
        self._samples = L2

    def __call__(self, t):
        """L2 at times t (...,) → (..., 2, 2)."""
        t = np.asarray(t, dtype=float)
        if self.constant:
            return np.broadcast_to(self.L0, t.shape + (2, 2)).copy()
        if self._spline is None:
            flat = self._samples.reshape(len(self.t), 4)
            return np.stack([np.interp(t, self.t, c) for c in flat.T], axis=-1).reshape(
                t.shape + (2, 2))
        return kinematics.deviatoric(self._spline(t).reshape(t.shape + (2, 2)))


def rk4_angles(rate, theta0, t, path, *, stride=1, observe=None):
    """RK4 for dθ/dt = rate(L2, θ) for all initial angles, on the streamline's time grid.

    Args:
        rate: ``rate(L2 (A, 2, 2), θ (A,)) -> θ' (A,)``.
        theta0: (A,) initial angles, rad.
        t: (K,) sample times (uniform or not), s.
        path: :class:`GradientPath`.
        stride: RK4 step = ``stride`` sample intervals (the output is on those nodes).
        observe: optional ``observe(k, t_k, L2 (2, 2), θ (A,), θ' (A,))`` called at each node.

    Returns:
        ``(nodes, θ (A, M), θ' (A, M))`` with ``nodes`` the (M,) sample indices used.
    """
    theta = np.array(theta0, dtype=float)
    A = len(theta)
    t = np.asarray(t, dtype=float)
    if not (isinstance(stride, int) and stride >= 1):
        raise ValueError(f"stride: expected a positive integer, found {stride!r}")
    nodes = np.arange(0, len(t), stride)
    if nodes[-1] != len(t) - 1:
        nodes = np.append(nodes, len(t) - 1)

    # L2 at every node and step midpoint, evaluated once (one spline call each)
    tn = t[nodes]
    L_nodes = path(tn)
    L_mid = path(0.5 * (tn[1:] + tn[:-1]))
    thetas = np.empty((A, len(nodes)))
    rates = np.empty((A, len(nodes)))
    L = np.broadcast_to(L_nodes[0], (A, 2, 2))
    k1 = rate(L, theta)
    for m, k in enumerate(nodes):
        thetas[:, m], rates[:, m] = theta, k1
        if observe is not None:
            observe(m, t[k], L[0], theta.copy(), k1.copy())
        if m == len(nodes) - 1:
            break
        h = tn[m + 1] - tn[m]
        Lh = np.broadcast_to(L_mid[m], (A, 2, 2))
        k2 = rate(Lh, theta + 0.5 * h * k1)
        k3 = rate(Lh, theta + 0.5 * h * k2)
        L = np.broadcast_to(L_nodes[m + 1], (A, 2, 2))
        k4 = rate(L, theta + h * k3)
        theta = theta + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        k1 = rate(L, theta)
    return nodes, thetas, rates


@dataclasses.dataclass
class FibreHistory:
    """One streamline × all initial angles: orientation and surface pressure (spec 07 §2.6).

    Pressures are absolute in the macro gauge (p_ψ + fibre disturbance), Pa. Arrays (A, M) are
    over initial angles × output nodes.

    Attributes:
        label: streamline label; model: ``"jeffery"``, ``"fea"`` or ``"fea_gnf"``.
        theta0: (A,) rad. t: (M,) s. index: (M,) streamline sample indices of the nodes.
        x: (M, 2) fibre centre = streamline point, m. p_stream: (M,) p_ψ, Pa.
        theta, theta_rate: (A, M) global angle (CCW from x, continuous), rad and rad/s.
        p_min, p_max, p_tip: (A, M) Pa. x_min, x_max: (A, M, 2) local surface points, m.
        min_at_tip, max_at_tip: (A, M) bool (``|x1| ≥ 0.95 a``, spec 07 §2.6 "at the tips").
        semi_axes: (a, b), m. info: model details (dofs, times, ...).
    """

    label: str
    model: str
    theta0: np.ndarray
    t: np.ndarray
    index: np.ndarray
    x: np.ndarray
    p_stream: np.ndarray
    theta: np.ndarray
    theta_rate: np.ndarray
    p_min: np.ndarray
    p_max: np.ndarray
    p_tip: np.ndarray
    x_min: np.ndarray
    x_max: np.ndarray
    min_at_tip: np.ndarray
    max_at_tip: np.ndarray
    semi_axes: tuple
    info: dict = dataclasses.field(default_factory=dict)

    @property
    def dp_min(self):
        """ΔP_min = p_min − p_ψ, (A, M), Pa."""
        return self.p_min - self.p_stream

    @property
    def dp_max(self):
        """ΔP_max = p_max − p_ψ, (A, M), Pa."""
        return self.p_max - self.p_stream


TIP_FRACTION = 0.95
"""A surface point is "at the tip" if its local |x1| ≥ 0.95 a [CHOICE]."""


def at_tip(x_local, a):
    """(…,) bool: local surface points (…, 2) within the tip region |x1| ≥ 0.95 a."""
    return np.abs(np.asarray(x_local)[..., 0]) >= TIP_FRACTION * a
