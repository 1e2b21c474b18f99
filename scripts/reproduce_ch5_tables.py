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

* ``tables-5.4-5.8``: 3D shear-thinning orbits of the r_e = 6 spheroid from the flow–gradient
  plane (φ0 = 0), power law n = 0.2 … 1: stall times and angles (SUA and PST at γ̇/ε̇ = 1, SUA
  at 10 for n ≤ 0.6) and half periods (the others), by the planar orbit of the fibre scene
  (``[solver] orbit = "planar"``, :mod:`fenicsvoid.fibre.planar`: the torque-free rate at 16+
  angles instead of four solves per RK4 step), on the mesh rung ``--rung``. Beside them the
  published FEA values and Jeffery's (n = 1, exact). ``--powers`` picks the n.
* ``fits-5.131-5.132``: in simple shear, the period ratio τ_n/τ_1 and the minimum-pressure
  ratio P̄min,n/P̄min,1 against the fits (5.131) and (5.132), from the same planar orbits.

Not yet here: the fit (5.133) (n = 0.5 orbits from out of the plane, θ0 > 0: RK4 orbits) and
the 3D cylinder comparison; their rungs are benchmarks (``scripts/bench_fibre.py``).

Usage: ``.venv/bin/python scripts/reproduce_ch5_tables.py [--sections B.6,cylinder-2d]
[--rung coarse|3d-d] [--powers 0.2,0.5,1] [--json out.json]`` (MPI: ``mpirun -n 2``).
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


PUBLISHED_ORBITS = {
    ("SUA", 1.0): {"key": "stall", "tau": (3.922, 3.982, 4.012, 4.032, 4.032),
                   "phi": (1.574, 1.577, 1.579, 1.580, 1.580), "table": "5.4"},
    ("SUA", 10.0): {"key": "mixed", "tau": (31.930, 39.777, 65.146, 59.070, 40.156),
                    "phi": (1.607, 1.644, 1.689, None, None), "table": "5.5"},
    ("PST", 1.0): {"key": "stall", "tau": (13.337, 11.796, 11.026, 10.515, 10.135),
                   "phi": (1.676, 1.644, 1.625, 1.611, 1.600), "table": "5.6"},
    ("PST", 10.0): {"key": "half", "tau": (36.181, 28.045, 24.169, 21.839, 20.280),
                    "table": "5.7"},
    ("SBA", 1.0): {"key": "half", "tau": (9.558, 11.273, 13.266, 15.799, 19.453),
                   "table": "5.8"},
    ("SBA", 10.0): {"key": "half", "tau": (25.265, 22.650, 21.155, 20.138, 19.423),
                    "table": "5.8"},
}
"""Tables 5.4–5.8 (spec 05 §6): τ (stall time or half period, s at γ̇ = 1) and φ_s for
n = 0.2, 0.4, 0.6, 0.8, 1.0."""

TABLE_POWERS = (0.2, 0.4, 0.6, 0.8, 1.0)

RUNGS = {
    "smoke": {"domain_factor": 5.0, "h_tip": 0.25, "h_surface": 0.5, "h_far": 3.0,
              "growth": 0.5},
    "coarse": {"domain_factor": 10.0, "h_tip": 0.125, "h_surface": 0.333, "h_far": 6.0,
               "growth": 0.3},
    "3d-d": {"domain_factor": 10.0, "h_tip": 0.03125, "h_surface": 0.333, "h_far": 6.0,
             "growth": 0.3, "linear": "iterative"},
}
"""3D mesh rungs (units of b) of ``--rung``: 3d-d is the one whose Newtonian tip pressure is
within 1 % (scripts/bench_fibre.py; its LU needs ~13 GB, so it runs MINRES, Newtonian and
shear-thinning); smoke checks the wiring in minutes."""


def _orbit_case(flow, ratio, n, rung):
    fluid = ({"model": "newtonian", "viscosity": 1.0} if n == 1.0 else
             {"model": "power_law", "consistency": 1.0, "power_index": n})
    return {"scene": "fibre", "title": f"{flow} {ratio:g} n = {n:g}",
            "flow": {"type": flow, "shear_rate": 1.0, "shear_to_extension": ratio},
            "particle": {"shape": "spheroid", "aspect_ratio": 6.0, "semi_minor": 10e-6,
                         "orientation": [0.0, -0.5 * math.pi, 0.0]},
            "fluid": fluid,
            "solver": {**RUNGS[rung], "orbit": "planar", "planar_nodes": 16,
                       "planar_tolerance": 1e-4},
            "output": {"figures": False}}


def _planar_orbit(flow, ratio, n, rung, folder):
    """summary.json of one planar fibre orbit (collective)."""
    from mpi4py import MPI

    from fenicsvoid import cases, cli

    case = cases.parse_case(_orbit_case(flow, ratio, n, rung))
    name = f"{flow}_{ratio:g}_n{n:g}".replace(".", "p")
    return cli.run_case(case, folder / name, MPI.COMM_WORLD)


def _jeffery_orbit(flow, ratio):
    """Jeffery's stall time and angle (|φ̇| < 1e-4) or half period from φ0 = 0, r_e = 6."""
    from fenicsvoid import kinematics
    from fenicsvoid.fibre import planar
    from fenicsvoid.jeffery import orbits

    L = kinematics.deviatoric(kinematics.velocity_gradient(flow, 1.0, ratio))
    axes = orbits.spheroid_semi_axes(6.0)
    Z0 = kinematics.rotation_matrix(0.0, -0.5 * math.pi, 0.0)
    orb, _ = planar.planar_orbit(lambda Z: (orbits.angular_velocity(L, Z, axes), {}), Z0,
                              stall_tolerance=1e-4, nodes=8, phi0=0.0)
    return orb


def _folder():
    import tempfile
    from pathlib import Path

    from mpi4py import MPI

    comm = MPI.COMM_WORLD
    path = tempfile.mkdtemp(prefix="fenicsvoid-ch5-") if comm.rank == 0 else None
    return Path(comm.bcast(path, root=0))


def section_tables_5_4_to_5_8(rung="coarse", powers=TABLE_POWERS):
    """Tables 5.4–5.8 by planar orbits on one rung (module notes)."""
    import shutil

    from mpi4py import MPI

    folder, rows = _folder(), []
    rank0 = MPI.COMM_WORLD.rank == 0
    try:
        if rank0:
            print(f"Tables 5.4–5.8: r_e = 6 spheroid from φ0 = 0 in the flow–gradient plane, "
                  f"rung {rung} ({RUNGS[rung]})")
            print(f"{'table':>5} {'flow':>4} {'γ̇/ε̇':>5} {'n':>4} {'kind':>6} {'τ ours':>8} "
                  f"{'τ publ':>8} {'diff':>7} {'φs ours':>7} {'φs publ':>7} {'nodes':>5} "
                  f"{'dofs':>7} {'orbit s':>8}")
        for (flow, ratio), pub in PUBLISHED_ORBITS.items():
            jeff = _jeffery_orbit(flow, ratio)
            for n in powers:
                doc = _planar_orbit(flow, ratio, n, rung, folder)
                stalled = doc["stall_time"] is not None
                tau = doc["stall_time"] if stalled else doc["half_period"]
                k = TABLE_POWERS.index(n) if n in TABLE_POWERS else None
                tau_pub = None if k is None else pub["tau"][k]
                phi_pub = None if k is None or "phi" not in pub else pub["phi"][k]
                row = {"table": pub["table"], "flow": flow, "ratio": ratio, "n": n,
                       "kind": "stall" if stalled else "half", "tau": tau,
                       "tau_published": tau_pub, "stall_angle": doc["stall_angle"],
                       "stall_angle_published": phi_pub, "planar_nodes": doc["planar_nodes"],
                       "planar_rate_error": doc["planar_rate_error"], "dofs": doc["dofs"],
                       "orbit_time": doc["orbit_time"], "snes_iterations":
                           doc["snes_iterations"],
                       "jeffery_tau": jeff.stall_time if jeff.stall_time is not None
                       else jeff.half_period}
                rows.append(row)
                if rank0:
                    diff = "" if tau_pub is None else f"{tau / tau_pub - 1:+7.2%}"
                    phi = "" if doc["stall_angle"] is None else f"{doc['stall_angle']:7.3f}"
                    print(f"{pub['table']:>5} {flow:>4} {ratio:5g} {n:4g} {row['kind']:>6} "
                          f"{tau:8.3f} {'' if tau_pub is None else f'{tau_pub:8.3f}':>8} "
                          f"{diff:>7} {phi:>7} {'' if phi_pub is None else phi_pub:>7} "
                          f"{doc['planar_nodes']:5d} {doc['dofs']:7d} "
                          f"{doc['orbit_time']:8.1f}", flush=True)
            if rank0:
                print(f"{'':>5} {flow:>4} {ratio:5g} Jeffery (n = 1, exact): τ = "
                      f"{rows[-1]['jeffery_tau']:.4f}", flush=True)
    finally:
        if rank0:
            shutil.rmtree(folder, ignore_errors=True)
    return rows


def section_fits_5_131_5_132(rung="coarse", powers=TABLE_POWERS):
    """(5.131) τ_n/τ_1 and (5.132) P̄min,n/P̄min,1 in simple shear, from planar orbits."""
    import shutil

    from mpi4py import MPI

    folder, docs = _folder(), {}
    try:
        for n in sorted(set(powers) | {1.0}):
            docs[n] = _planar_orbit("SS", 1.0, n, rung, folder)
    finally:
        if MPI.COMM_WORLD.rank == 0:
            shutil.rmtree(folder, ignore_errors=True)
    one = docs[1.0]
    rows = []
    if MPI.COMM_WORLD.rank == 0:
        print(f"fits (5.131)–(5.132), SS, r_e = 6, rung {rung}")
        print(f"{'n':>4} {'τn/τ1':>8} {'(5.131)':>8} {'P̄n/P̄1':>8} {'(5.132)':>8}")
    for n, doc in docs.items():
        tau = doc["period"] / one["period"]
        pbar = doc["pbar_surface_min"] / one["pbar_surface_min"]
        fit_tau = 0.9135 + 1.4724 * math.exp(-2.7645 * n)
        fit_p = 0.28 + 0.42 * n + 0.30 * n ** 2
        rows.append({"n": n, "tau_ratio": tau, "fit_5_131": fit_tau, "pbar_min_ratio": pbar,
                     "fit_5_132": fit_p, "period": doc["period"],
                     "pbar_surface_min": doc["pbar_surface_min"]})
        if MPI.COMM_WORLD.rank == 0:
            print(f"{n:4g} {tau:8.4f} {fit_tau:8.4f} {pbar:8.4f} {fit_p:8.4f}", flush=True)
    return rows


SECTIONS = {"B.6": section_b6, "cylinder-2d": section_cylinder_2d,
            "tables-5.4-5.8": section_tables_5_4_to_5_8,
            "fits-5.131-5.132": section_fits_5_131_5_132}
ORBIT_SECTIONS = ("tables-5.4-5.8", "fits-5.131-5.132")


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sections", default=",".join(SECTIONS),
                        help=f"comma-separated, of {', '.join(SECTIONS)}")
    parser.add_argument("--json", default=None, help="write the rows to this JSON file")
    parser.add_argument("--rung", default="coarse", choices=sorted(RUNGS),
                        help="3D mesh rung of the orbit sections")
    parser.add_argument("--powers", default=",".join(map(str, TABLE_POWERS)),
                        help="power indices n of the orbit sections")
    args = parser.parse_args(argv)
    try:
        powers = tuple(float(p) for p in args.powers.split(","))
    except ValueError:
        parser.error(f"--powers: expected comma-separated numbers, found {args.powers!r}")
    if not all(0 < p <= 1 for p in powers):
        parser.error(f"--powers: expected 0 < n ≤ 1, found {powers}")
    names = [s.strip() for s in args.sections.split(",") if s.strip()]
    unknown = [s for s in names if s not in SECTIONS]
    if unknown:
        parser.error(f"--sections: unknown {unknown}; expected {', '.join(SECTIONS)}")
    doc = {}
    for name in names:
        doc[name] = (SECTIONS[name](args.rung, powers) if name in ORBIT_SECTIONS
                     else SECTIONS[name]())
        print()
    from mpi4py import MPI

    if args.json and MPI.COMM_WORLD.rank == 0:
        with open(args.json, "w", encoding="utf-8") as f:
            json.dump(doc, f, indent=2)


if __name__ == "__main__":
    main()
