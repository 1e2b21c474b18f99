# SPDX-License-Identifier: MIT
"""Effective fluid-domain size from fibre interaction (spec 07 §3, Eqs. 7.1–7.9).

The chain, computed as the dissertation did (L4268–4360):

1. ``C_I`` from Bay's correlation (D.56), :func:`fenicsvoid.orientation.interaction.
   bay_interaction_coefficient`: 8.4 vol %, r_e = 6 → 0.012834.
2. The in-plane steady angle θ_FT of the Folgar–Tucker tensor in simple shear from the batched
   orientation Newton (:func:`fenicsvoid.orientation.interaction.steady_angle`; planar, α = 2,
   VST closure, D_r = 2 C_I γ̇: the variant spec 07 §3 [CMP] found within 10 % of Eq. 7.8).
3. The stall angle θ_s(m) of the 2D fibre FEA (:class:`fenicsvoid.coupling.fibre_fem.FibreFEA`,
   Newtonian) in simple shear ``u_x = γ̇ y`` for several domain factors m.
4. m such that θ_s(m) = θ_FT, from a least-squares quadratic in m through the computed θ_s (the
   form of Eq. 7.7; linear for two points).

Eqs. 7.7–7.9 are the reference (:func:`stall_angle_fit`, :func:`steady_angle_fit`,
:func:`domain_factor_fit`), not a shortcut.

**Finding: what m is.** The text defines ``m = d_f/(2 H1)`` (d_f the domain diameter, H1 = a
= 42 µm, L4332), i.e. R = m a. With R = m a our FEA (validated against the exact confined
circle, spec 05 F1) stalls only for m ≲ 2.65 and gives θ_s(2) = 0.129 rad where Eq. 7.7 says
0.264. With ``R = m a / 2`` (d_f = m a) it reproduces Eq. 7.7: θ_s = 0.2392 / 0.2004 / 0.1639 /
0.1293 / 0.0946 / 0.0541 rad at m = 2.5 / 3 / 3.5 / 4 / 4.5 / 5 against 0.2353 / 0.2031 / 0.1671
/ 0.1272 / 0.0835 / 0.0359 (within 2 % for m ≤ 4; the dissertation's transient criterion
``|θ'| ≤ 1e-3`` gives 0.0626 at m = 5, closer to the fit, which is a quadratic through points that
probably carry that bias), and no stall beyond m ≈ 5.4 (Eq. 7.9(0) = 5.35). So the
dissertation's m is ``2R/a``: :data:`RADIUS_PER_DOMAIN_FACTOR` = 0.5 converts it to the FEA
radius factor R/a. This is an erratum to spec 07 §2.4/§5 item 10 (m = R/a there).

Choices the spec leaves open:

* θ from the flow axis x towards the gradient axis y (Fig. 7.3b), i.e. the macro angle of
  :mod:`fenicsvoid.coupling.frames`.
* Stall angle: by default the stable zero of the Newtonian FEA angular velocity θ'(θ)
  (``method="root"``: a 181-point scan of (−π/2, π/2] for sign changes with dθ'/dθ < 0, then
  Brent to 1e-12 rad) — the limit the dissertation's transient approaches. ``method="transient"``
  integrates from θ0 = π/2 (RK4, Δt = 0.05/γ̇) until ``|θ'| ≤ 1e-3 s⁻¹`` at γ̇ = 1 s⁻¹
  (Fig. 7.4b caption) and reports θ there, as the dissertation did. If θ'(θ) has no zero (m large:
  no stall, e.g. m ≳ 5.35 by Eq. 7.9) the stall angle is None.
"""

import math

import numpy as np
from scipy import optimize

from fenicsvoid.coupling import fibre_fem
from fenicsvoid.orientation import interaction

__all__ = ["RADIUS_PER_DOMAIN_FACTOR", "STALL_TOLERANCE", "domain_factor_fit",
           "effective_domain", "interaction_coefficient", "match_domain_factor", "stall_angle",
           "stall_angle_fit", "steady_angle", "steady_angle_fit"]

RADIUS_PER_DOMAIN_FACTOR = 0.5
"""R/a of the FEA domain per unit of the dissertation's domain factor m (module docstring)."""

STALL_TOLERANCE = 1e-3
"""Stall criterion ``|θ'| ≤ 1e-3`` s⁻¹ of the dissertation (L4338)."""

_SHEAR = np.array([[0.0, 1.0], [0.0, 0.0]])  # u_x = γ̇ y, γ̇ = 1 1/s


def interaction_coefficient(volume_fraction=0.084, aspect_ratio=6.0):
    """Bay's C_I (D.56) for the fibre volume fraction and aspect ratio (spec 07 §3 item 5)."""
    return interaction.bay_interaction_coefficient(volume_fraction, aspect_ratio)


def steady_angle(C_I, *, aspect_ratio=6.0, **options):
    """θ_FT (rad) from the orientation Newton (spec 07 §3 item 2).

    The steady in-plane angle of the Folgar–Tucker tensor in simple shear, by
    :func:`fenicsvoid.orientation.interaction.steady_angle`, whose keywords ``options`` are
    (``closure``, ``planar``, ``rate_factor``, ``tol``).
    """
    return interaction.steady_angle(C_I, aspect_ratio=aspect_ratio, **options)


def steady_angle_fit(C_I):
    """Eq. 7.8: θ_FT(C_I) (rad), the dissertation's fit."""
    return interaction.steady_angle_fit(C_I)


def stall_angle_fit(m):
    """Eq. 7.7: θ_s(m) = 0.33839 − 0.022 m − 0.0077 m² (rad), the dissertation's FEA fit."""
    m = np.asarray(m, dtype=float)
    return 0.33839 - 0.022 * m - 0.0077 * m ** 2


def domain_factor_fit(C_I):
    """Eq. 7.9, the dissertation's domain factor m(C_I) (valid for C_I ∈ [0, ~0.05], spec 07 §3).

    ``m = −1.4285 + sqrt(45.89 − 1.48e3 C_I + 2.38e4 C_I² − 2.30e5 C_I³ + 8.68e5 C_I⁴)``.
    """
    c = np.asarray(C_I, dtype=float)
    return -1.4285 + np.sqrt(45.89 - 1.48e3 * c + 2.38e4 * c ** 2 - 2.30e5 * c ** 3
                             + 8.68e5 * c ** 4)


def stall_angle(fea, *, method="root", shear_rate=1.0, tolerance=STALL_TOLERANCE, t_max=None):
    """Stall angle of the FEA fibre in simple shear ``u_x = γ̇ y`` (spec 07 §3 item 4).

    Args:
        fea: :class:`fenicsvoid.coupling.fibre_fem.FibreFEA` (Newtonian superposition).
        method: ``"root"`` (stable zero of θ'(θ)) or ``"transient"`` (RK4 from π/2 until
            ``|θ'| ≤ tolerance``).
        shear_rate: γ̇, 1/s.
        tolerance: stall criterion on ``|θ'|`` (1/s), transient only.
        t_max: transient horizon (s), default 3 Jeffery periods.

    Returns:
        θ_s (rad, CCW from the flow axis), or None if the fibre does not stall.
    """
    L2 = shear_rate * _SHEAR

    def rate(theta):
        return fea.angular_velocity(L2, np.asarray(theta, dtype=float))

    if method == "root":
        grid = np.linspace(-0.5 * math.pi, 0.5 * math.pi, 181)
        w = rate(grid)
        idx = np.flatnonzero((w[:-1] > 0) & (w[1:] <= 0))
        if idx.size == 0:
            return None
        k = int(idx[0])
        return float(optimize.brentq(lambda th: float(rate(th)), grid[k], grid[k + 1],
                                     xtol=1e-12))
    if method != "transient":
        raise ValueError(f"method: expected 'root' or 'transient', found {method!r}")
    r_e = fea.r_e
    horizon = t_max if t_max is not None else 3 * 2 * math.pi * (r_e + 1 / r_e) / shear_rate
    dt = 0.05 / shear_rate
    theta, t = 0.5 * math.pi, 0.0
    while t < horizon:
        k1 = float(rate(theta))
        if abs(k1) <= tolerance:
            return theta
        k2 = float(rate(theta + 0.5 * dt * k1))
        k3 = float(rate(theta + 0.5 * dt * k2))
        k4 = float(rate(theta + dt * k3))
        theta += dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        t += dt
    return None


def match_domain_factor(m_values, theta_s, theta_target):
    """M with θ_s(m) = θ_target from a least-squares quadratic (linear for 2 points) in m.

    Args:
        m_values: (K,) domain factors with a stall.
        theta_s: (K,) stall angles, rad.
        theta_target: θ_FT, rad.

    Returns:
        ``(m, coefficients)`` (coefficients highest power first).

    Raises:
        ValueError: fewer than two points, or no root inside the sampled m range.
    """
    m_values, theta_s = np.asarray(m_values, float), np.asarray(theta_s, float)
    if len(m_values) < 2:
        raise ValueError(f"m_values: expected at least two stalled domain factors, found "
                         f"{m_values.tolist()}")
    deg = 2 if len(m_values) >= 3 else 1
    coef = np.polyfit(m_values, theta_s, deg)
    shifted = coef.copy()
    shifted[-1] -= theta_target
    roots = np.roots(shifted)
    lo, hi = m_values.min(), m_values.max()
    real = [r.real for r in roots if abs(r.imag) < 1e-12 and lo - 1e-9 <= r.real <= hi + 1e-9]
    if not real:
        raise ValueError(f"θ_target = {theta_target:.4g} rad is not reached by the fitted "
                         f"θ_s(m) on m ∈ [{lo}, {hi}] (θ_s = {theta_s.tolist()})")
    return float(real[0]), coef


def effective_domain(comm, *, volume_fraction=0.084, aspect_ratio=6.0, m_values=(3.0, 4.0, 5.0),
                     sizes=fibre_fem.DEFAULT_SIZES, method="root", ft_options=None):
    """The whole chain C_I → θ_FT → θ_s(m) → m (spec 07 §3); collective over ``comm``.

    Args:
        comm: communicator of the fibre FEA.
        volume_fraction: ϑ_f (fraction).
        aspect_ratio: r_e.
        m_values: domain factors m of the FEA series (R = m a/2).
        sizes: fibre mesh sizes (units of b).
        method: stall-angle method (:func:`stall_angle`).
        ft_options: options of :func:`fenicsvoid.orientation.interaction.steady_angle`.

    Returns:
        dict: ``C_I``, ``theta_FT`` (computed), ``theta_FT_fit`` (7.8), ``m_values``,
        ``theta_s`` (None where no stall), ``theta_s_fit`` (7.7), ``domain_factor`` (computed),
        ``domain_factor_fit`` (7.9), ``coefficients``, ``dofs``.
    """
    C_I = interaction_coefficient(volume_fraction, aspect_ratio)
    theta_ft = float(steady_angle(C_I, aspect_ratio=aspect_ratio, **(ft_options or {})))
    theta_s, dofs = [], []
    for m in m_values:
        fea = fibre_fem.FibreFEA(comm, aspect_ratio=aspect_ratio, sizes=sizes,
                                 radius_factor=RADIUS_PER_DOMAIN_FACTOR * m)
        theta_s.append(stall_angle(fea, method=method))
        dofs.append(fea.dofs)
    stalled = [(m, th) for m, th in zip(m_values, theta_s, strict=True) if th is not None]
    m_match, coef = match_domain_factor([s[0] for s in stalled], [s[1] for s in stalled],
                                        theta_ft)
    return {"C_I": C_I, "theta_FT": theta_ft, "theta_FT_fit": float(steady_angle_fit(C_I)),
            "m_values": list(map(float, m_values)), "theta_s": theta_s,
            "theta_s_fit": stall_angle_fit(m_values).tolist(), "domain_factor": m_match,
            "domain_factor_fit": float(domain_factor_fit(C_I)), "coefficients": coef.tolist(),
            "dofs": dofs}
