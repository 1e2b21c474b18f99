# SPDX-License-Identifier: MIT
"""Reproduce Chapter 5's and Appendix B's fibre results: our value beside the published one.

Sections (``--sections``, default all):

* ``B.6``: the centre-gated disk (L2852–2854): the most negative tip pressure over the fibre's
  orientations on the walls and centreline and at X0_3 = 0.25 (its grid of 100 × 96 × 48), for
  the r_e = 6 fibre (60 µm × 10 µm semi-axes) in a disk of half gap h = 1.5 mm. The published
  values are ours divided by h in millimetres: (B.36) multiplies by h⁻¹ a pressure that is
  already dimensionless (:mod:`fenicsvoid.gated_disk.scene`).
* ``cylinder-2d``: 2D cylinders of r_c = 6 with rounded corners, r̄_κ = r_κ/H1 from 0.05 to 0.5
  (the dissertation's range, L2544–2558): the equivalent aspect ratio and the surface-pressure
  minimum at φ = π/4 in simple shear, beside the r_e = 6 ellipse's −(1 + r_e) = −7 (spec 05
  §3.6). The dissertation's cylinder values (P̄min −19.41 at r̄_κ = 0.05 to −8.68 at 0.5,
  L2783–2787, and the fit (5.130) of r_c) are 3D; they are printed for reference, not compared.

Tables 5.4–5.8 (3D shear-thinning orbits) and the 3D cylinder comparison are not in this script
yet: their rungs are benchmarks (``scripts/bench_fibre.py``).

Usage: ``.venv/bin/python scripts/reproduce_ch5_tables.py [--sections B.6,cylinder-2d]
[--json out.json]``
"""

import argparse
import json
import math

import numpy as np

PUBLISHED_B6 = {"pbar_min_wall_centreline": -10.36, "grid_pbar_min_x3_0.25": -9.63}
"""L2854."""

PUBLISHED_CYLINDER_3D = {0.05: -19.41, 0.5: -8.68}
"""L2783–2787: 3D P̄min of the cylinder matched to r_e = 6, by r̄_κ (ellipsoid −15.71)."""


def fit_5_130(fillet):
    """(5.130): the r_c whose cylinder turns like the r_e = 6 ellipsoid (3D), r̄_κ ∈ [0.05, 0.5]."""
    return 7.806 - 1.282 * fillet - 1.463 * fillet**2 + 3.859 * fillet**3


def section_b6():
    """The centre-gated disk at the dissertation's data (L2852)."""
    from fenicsvoid.gated_disk import fibre_pressure as fp

    h, q = 1.5e-3, 1e-6
    axes = (60e-6, 10e-6, 10e-6)
    kw = {"flow_rate": q, "half_gap": h}
    r2 = 30 * h
    radii = np.linspace(h, r2, 100)
    wall = float(fp.minimum_map(r2, h, axes, **kw).pbar)
    centre = float(fp.minimum_map(r2, 0.0, axes, **kw).pbar)
    grid, _ = fp.grid_minimum(radii, 0.25 * h, axes, **kw)
    exact25 = float(fp.minimum_map(r2, 0.25 * h, axes, **kw).pbar)
    rows = [("wall, X0_3 = 1", PUBLISHED_B6["pbar_min_wall_centreline"], wall),
            ("centreline, X0_3 = 0", PUBLISHED_B6["pbar_min_wall_centreline"], centre),
            ("X0_3 = 0.25, grid 100×96×48", PUBLISHED_B6["grid_pbar_min_x3_0.25"],
             float(grid[-1])),
            ("X0_3 = 0.25, exact", PUBLISHED_B6["grid_pbar_min_x3_0.25"], exact25)]
    h_mm = h * 1e3
    print("B.6 centre-gated disk, r_e = 6, outlet r = 30h (published: L2854)")
    print(f"{'position':30} {'published':>10} {'ours':>10} {'ours/h[mm]':>11} {'diff':>8}")
    out = []
    for name, pub, ours in rows:
        scaled = ours / h_mm
        print(f"{name:30} {pub:10.2f} {ours:10.4f} {scaled:11.4f} {scaled - pub:8.4f}")
        out.append({"position": name, "published": pub, "ours": ours, "ours_over_h_mm": scaled})
    return out


def section_cylinder_2d(fillets=(0.05, 0.1, 0.2, 0.3, 0.5)):
    """2D cylinders of r_c = 6: equivalent aspect ratio and the surface minimum at φ = π/4."""
    from mpi4py import MPI

    from fenicsvoid import kinematics
    from fenicsvoid.fibre import geometry, stokes
    from fenicsvoid.jeffery import orbits

    shear = kinematics.in_plane_gradient(kinematics.velocity_gradient("SS"))

    def local(phi):
        return kinematics.local_gradient(shear, orbits.planar_rotation(phi))

    r_c, rows = 6.0, []
    print("2D cylinder r_c = 6 in simple shear (R = 20a; h = r_κ/8 on the rounded corners)")
    print(f"{'r_k/H1':>7} {'r_eq':>7} {'pbar_min':>9} {'x_min/b':>14} {'pbar end':>9} "
          f"{'3D published':>12} {'r_c (5.130)':>11}")
    for f in fillets:
        rho = 2.0 * f
        sizes = geometry.MeshSizes(tip=min(0.025, rho / 8), surface=0.1, far=3.0, growth=0.2)
        pm = geometry.cylinder_in_disk(MPI.COMM_WORLD, 2 * r_c, 2.0, rho, 20 * r_c, sizes)
        problem = stokes.StokesProblem(pm)
        sup = stokes.Superposition(problem)
        ext = problem.extremes(sup.surface_pressure(local(math.pi / 4)))
        w = [sup.velocity(local(phi))[2] for phi in (0.0, math.pi / 2)]
        r_eq = math.sqrt(abs(w[0] / w[1]))
        pub = PUBLISHED_CYLINDER_3D.get(f)
        x = ", ".join(f"{v:.2f}" for v in ext["x_min"])
        print(f"{f:7.3f} {r_eq:7.4f} {ext['min']:9.4f} {x:>14} {np.mean(ext['tips']):9.4f} "
              f"{'' if pub is None else f'{pub:.2f}':>12} {fit_5_130(f):11.3f}")
        rows.append({"fillet": f, "r_eq": r_eq, "pbar_min": float(ext["min"]),
                     "x_min": [float(v) for v in ext["x_min"]],
                     "pbar_end_centre": float(np.mean(ext["tips"])), "published_3d": pub,
                     "r_c_5_130": fit_5_130(f)})
    print("ellipse r_e = 6 (spec 05 §3.6): tip −(1 + r_e) = −7.0 at φ = π/4")
    return rows


SECTIONS = {"B.6": section_b6, "cylinder-2d": section_cylinder_2d}


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sections", default=",".join(SECTIONS),
                        help=f"comma-separated, of {', '.join(SECTIONS)}")
    parser.add_argument("--json", default=None, help="write the rows to this JSON file")
    args = parser.parse_args(argv)
    names = [s.strip() for s in args.sections.split(",") if s.strip()]
    unknown = [s for s in names if s not in SECTIONS]
    if unknown:
        parser.error(f"--sections: unknown {unknown}; expected {', '.join(SECTIONS)}")
    doc = {}
    for name in names:
        doc[name] = SECTIONS[name]()
        print()
    if args.json:
        with open(args.json, "w", encoding="utf-8") as f:
            json.dump(doc, f, indent=2)


if __name__ == "__main__":
    main()
