# SPDX-License-Identifier: MIT
"""Where the nozzle's pressure drop goes (spec 07 §9.3 "lubrication estimate", §7 V3).

Lubrication estimates per section against the FE pressures at the section ends.

Sections of the planar nozzle (:class:`fenicsvoid.deposition.geometry.NozzleGeometry`, mm),
flux per unit depth Q = U_in·W_in:

* ``inlet``: the straight inlet, width W_in, length L_in;
* ``contraction``: the convergent zone, width w(y) linear from W_in to D over L_c;
* ``capillary``: width D, length L_cap;
* ``gap``: from the exit plane y = H_g (lips) to the atmosphere, i.e. the turn onto the
  substrate and the bead. No lubrication estimate exists for it (the melt is not in a slot):
  its share is the FE pressure at the exit plane.

Lubrication (fully developed, locally parallel flow) per unit length: Newtonian
``dp/dy = 12 μ Q / w³`` (spec §7 V1), power law ``dp/dy = m ((2n+1) Ū/n)^n / (w/2)^(n+1)`` with
Ū = Q/w (V2); the contraction integrates it over w(y) (Gauss–Legendre). Spec §9.3 sums the
first three (0.093 + 0.031 + 0.238 ≈ 0.36 MPa, Newtonian 817 Pa·s, preset L).

The FE pressure at a section end is the width average of p over the nozzle's cross-section at
that height (the lips' plane for the exit). Measured (Newtonian 817 Pa·s, preset L), kPa:

=================  ===========  ===================  ===================
section            lubrication  FE, FS0, 23.7k dofs  FE, FS1, 48.6k dofs
=================  ===========  ===================  ===================
inlet              92.6         89.4                 89.4
contraction        31.4         39.8                 39.9
capillary          237.9        262.9                265.5
gap (exit plane)   —            240.7                222.8
total              362.0        632.8                617.7
=================  ===========  ===================  ===================

Explanation of 0.62 MPa against the spec's 0.36 MPa: the lubrication sum stops at the nozzle
exit and assumes p = 0 there, but the exit-plane pressure is ≈ 0.22–0.24 MPa — the pressure that
turns the melt through 90° in the 1.2 mm gap and drags it out under the right lip. A
lubrication model of the gap (substrate at V_s, the lips' plane a stationary lid, the flux fed
uniformly over D and leaving as the plug V_s H_g at the right lip: dp/dx = 12 μ (V_s H_g/2 −
q(x))/H_g³) gives the mean exit-plane pressure ``μ V_s D / H_g²`` = 0.18 MPa, the FE value
is 1.2–1.3 times that. The rest (+0.03 MPa) are end effects: where the flow is developed the FE
axial gradients equal the lubrication ones (to 1 % in the straight inlet and mid-capillary),
the capillary carries ≈ 10 % more than its lubrication drop because the substrate's
disturbance reaches about one D up from the exit and the contraction's about 0.6 D down from
the entrance, and the contraction ≈ 8 kPa of entrance loss. Held by
``tests/test_deposition_flow.py::test_pressure_drop_budget``.

Power law n = 0.45, m = 1.03e4 Pa·sⁿ (23.7k dofs, FS1): FE 202 / 73 / 380 / 198 kPa (total
0.85 MPa) against the lubrication 216 / 55 / 330 kPa. It is larger than the Newtonian drop
because the wall rates of this nozzle (28–73 1/s) lie below the 100 1/s where the law matches
817 Pa·s (spec 07 §1.5), so the shear-thinning melt is the more viscous one here; the text's
"smaller pressure drop" for shear thinning (spec 07 §4) would need rates above 100 1/s.
"""

import numpy as np

from fenicsvoid.deposition import fields

__all__ = ["SECTIONS", "lubrication_drops", "section_pressures"]

SECTIONS = ("inlet", "contraction", "capillary", "gap")


def _gradient(law, Q, w):
    """Lubrication pressure gradient |dp/dy| (Pa/mm) in a slot of width w (mm) carrying Q."""
    from fenicsvoid.deposition import stokes

    return stokes.developed_pressure_gradient(law, Q / w, w / 2)


def lubrication_drops(nozzle, law, Q, points=16):
    """Lubrication pressure drops (Pa) of the inlet, contraction and capillary.

    Args:
        nozzle: :class:`fenicsvoid.deposition.geometry.NozzleGeometry` (mm).
        law: viscosity law (Pa·s).
        Q: flux per unit depth, mm²/s.
        points: Gauss–Legendre points of the contraction integral.

    Returns:
        dict section → Δp (Pa); no ``gap`` entry (module docstring).
    """
    g = nozzle
    t, wt = np.polynomial.legendre.leggauss(points)
    s = 0.5 * (t + 1.0)
    widths = g.capillary_width + (g.inlet_width - g.capillary_width) * s
    contraction = 0.5 * g.contraction_length * sum(
        wk * _gradient(law, Q, w) for wk, w in zip(wt, widths, strict=True))
    return {"inlet": _gradient(law, Q, g.inlet_width) * g.inlet_length,
            "contraction": float(contraction),
            "capillary": _gradient(law, Q, g.capillary_width) * g.capillary_length}


def section_pressures(flow, nozzle, samples=201):
    """Width-averaged FE pressures (Pa) at the section ends (collective).

    Returns:
        dict with keys ``inlet`` (Γ1), ``contraction_top``, ``capillary_entrance`` and
        ``exit_plane`` (the lips' plane y = H_g, just above it), each the trapezoidal mean of
        p over the cross-section.
    """
    from scipy import integrate

    g = nozzle
    _, p = flow.split()
    eps = 1e-9 * g.capillary_width
    levels = {"inlet": g.inlet_y - eps, "contraction_top": g.contraction_top_y,
              "capillary_entrance": g.capillary_entrance_y, "exit_plane": g.gap + eps}
    out = {}
    for name, y in levels.items():
        half = float(g.wall_x(y)) * (1.0 - 1e-9)
        x = np.linspace(-half, half, samples)
        (pv,), found = fields.evaluate_functions(flow.mesh, [p],
                                                 np.column_stack([x, np.full_like(x, y)]))
        if not found.all():
            raise RuntimeError(f"section pressures: points of the {name} section not found")
        out[name] = float(integrate.trapezoid(pv[:, 0], x) / (2 * half))
    return out


def budget(flow, nozzle, law, Q):
    """Per-section FE drops next to the lubrication estimates (Pa, collective).

    Returns:
        dict section → (FE drop, lubrication drop or None); FE drops from
        :func:`section_pressures` (``gap`` = the exit-plane pressure).
    """
    p = section_pressures(flow, nozzle)
    lub = lubrication_drops(nozzle, law, Q)
    fe = {"inlet": p["inlet"] - p["contraction_top"],
          "contraction": p["contraction_top"] - p["capillary_entrance"],
          "capillary": p["capillary_entrance"] - p["exit_plane"],
          "gap": p["exit_plane"]}
    return {k: (fe[k], lub.get(k)) for k in SECTIONS}


__all__ += ["budget"]
