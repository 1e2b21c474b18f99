# SPDX-License-Identifier: MIT
"""Benchmark of the macro deposition flow: speed against error on mesh ladders (spec 07 §7).

Three ladders, each rung a scaling factor f of the default mesh sizes (f = 1: the defaults of
:class:`fenicsvoid.deposition.geometry.MeshSizes`; smaller is finer):

* ``poiseuille``: planar Poiseuille in a channel (V1/V2), Newtonian and power law n = 0.45:
  max velocity error and pressure-gradient error against the closed forms;
* ``swell``: planar extrudate swell (V5), Newtonian and n = 0.45, FS1: swell ratio, its error
  against the finest rung and (Newtonian) against ≈ 1.19 (Tanner 2000; see
  tests/test_deposition_swell.py for the sources and why no four-digit value is used);
* ``deposition``: the nozzle + gap + bead of spec 07 §9.5 (817 Pa·s; n = 0.45, m = 1.03e4),
  FS1 with two contact-line treatments (``contact``): ``patch``, the scene's 2-cell free-slip
  patch on Γ4 at the contact point (contact cells h_corner/3, β = 0.7, moves to 1e-4 D), and
  ``slip``, Navier slip ℓ_s = D/30 on the whole of Γ4 with the contact vertex a stagnation
  point (contact cells h_corner/9, surface facets 1.25 h_corner: at f = 2 the bundled cases'
  mesh; surface on the flux stream function, β = 0.35, moves to 1e-5 D;
  :mod:`fenicsvoid.deposition.free_surface`).
  Per rung: bead height, pressure drop (and its sections,
  :mod:`fenicsvoid.deposition.pressure`) and swell ratio against the finest rung of the same
  treatment, mass-balance error, free-surface leak, the largest cross-section flux error
  (``section_flux_error``, and per kind: nozzle, bead, front, front_lip;
  :func:`fenicsvoid.deposition.flux.section_fluxes`), the vertex-wise max |u·n|/|u| outside
  D/50 of the lips and the contact point (``kinematic_residual_max_outside_D50``), the
  kinematic residual with and without the D/20 disks, contact point. Newtonian ladder f = 3,
  2, 1.5, 1; power law at f = 3, 2 (the timing target; ``--quick``: Newtonian 3, 2 and power
  law 3).
* ``slip``: the sensitivity of the ``slip`` treatment to its slip length, ℓ_s = D/300, D/100,
  D/30, D/10 (Newtonian, f = 2; ``--quick``: f = 3): bead height, contact x, leak and flux
  errors, pressure drop.
* ``fine``: the ``slip`` treatment on the bundled cases' bulk mesh with refined lips (D/1600
  Newtonian, D/3170 power law), free surface (D/120) and contact (D/2640), Newtonian and
  power law (also with ``--quick``; ≈ 2 min).
  Prints the issue-5 targets (Newtonian < 60 s at a rung within 0.5 % of the finest bead
  height, shear-thinning < 3 min) with wall and CPU seconds.

For every rung: DOFs, wall and CPU time (max over ranks, mesh generation included) and the
machine's steal time over the rung (:mod:`fenicsvoid.clock`), SNES iterations and
free-surface iterations. Writes ``DIR/bench_deposition.json`` and
``DIR/bench_deposition.png`` (error against CPU time per rank), and, from the finest deposition
rungs, ``DIR/bench_deposition_profiles.png`` (Newtonian vs shear-thinning velocity profiles
across the nozzle, spec 07 Fig. 7.1b).

Run from the tree root: ``mpirun -n 2 .venv/bin/python scripts/bench_deposition.py [--out DIR]
[--quick] [--ladders poiseuille swell deposition slip fine]``. ``--quick``: two rungs each
(minutes).
"""

import argparse
import dataclasses
import json
import sys
from pathlib import Path

from mpi4py import MPI

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from fenicsvoid import rheology  # noqa: E402
from fenicsvoid.clock import Clock  # noqa: E402
from fenicsvoid.deposition import (  # noqa: E402
    fields,
    flux,
    free_surface,
    geometry,
    pressure,
    problems,
    scene,
    stokes,
)

COMM = MPI.COMM_WORLD
SWELL_REF = 1.19
LAWS = {"newtonian": lambda: rheology.Newtonian(817.0),
        "power_law": lambda: rheology.PowerLaw(817.0 * 100 ** 0.55, 0.45, 1e-2 * 24 / 5.08)}


def poiseuille(factors):
    W, L, U = 2.0, 6.0, 1.0
    rows = []
    for model, n, m in (("newtonian", 1.0, 1.0), ("power_law", 0.45, 1.0e4)):
        law = rheology.Newtonian(m) if n == 1 else rheology.PowerLaw(m, n, 1e-3 * 3.0)
        for f in factors:
            clock = Clock(COMM)
            fm = geometry.channel_mesh(COMM, L, W, 0.2 * f)
            flow = problems.channel_flow(fm, law, U)
            flow.solve()
            u, p = flow.split()
            y = np.linspace(-W / 2, W / 2, 41)
            (uv,), _ = fields.evaluate_functions(fm.mesh, [u], np.column_stack([0 * y + L / 2, y]))
            (pp,), _ = fields.evaluate_functions(fm.mesh, [p], np.array([[0.3 * L, 0.0],
                                                                          [0.7 * L, 0.0]]))
            grad = (pp[0, 0] - pp[1, 0]) / (0.4 * L)
            exact = stokes.power_law_pressure_gradient(U, W / 2, n, m)
            rows.append({"ladder": "poiseuille", "model": model, "factor": f, "dofs": flow.dofs,
                         **clock.stop(), "snes_iterations": flow.snes_iterations,
                         "velocity_error": float(np.abs(
                             uv[:, 0] - stokes.power_law_poiseuille(y, U, W / 2, n)).max() / U),
                         "pressure_gradient_error": abs(grad / exact - 1)})
            _print(rows[-1])
    return rows


def swell(factors):
    rows = []
    for model in ("newtonian", "power_law"):
        law = rheology.Newtonian(1.0) if model == "newtonian" else \
            rheology.PowerLaw(1.0, 0.45, 3e-3)
        for f in factors:
            clock = Clock(COMM)
            sizes = geometry.MeshSizes(bulk=1 / 8, corner=1 / 60, surface=1 / 20,
                                       growth=0.25).scaled(f)
            fm = geometry.swell_mesh(COMM, 1.0, 5.0, 10.0, sizes)
            flow = problems.swell_flow(fm, law, 1.0)
            surf, hist = free_surface.iterate(flow, length_scale=1.0, relaxation=0.7,
                                              max_iterations=60)
            rows.append({"ladder": "swell", "model": model, "factor": f, "dofs": flow.dofs,
                         **clock.stop(), "snes_iterations": flow.snes_iterations,
                         "free_surface_iterations": len(hist.residual),
                         "swell_ratio": float(surf[0].points[-1, 1]),
                         "kinematic_residual": hist.residual[-1],
                         "kinematic_residual_max": hist.residual_max[-1]})
            if model == "newtonian":
                rows[-1]["error_vs_literature"] = rows[-1]["swell_ratio"] / SWELL_REF - 1
            _print(rows[-1])
    _against_finest(rows, ("swell_ratio",))
    return rows


CONTACTS = {
    # the scene's contact treatment: a free-slip patch of 2 contact cells (h_corner/3) on Γ4
    "patch": {"flow": lambda sizes, D: {"contact_slip": (2 * sizes.corner / 3, 0.0)},
              "contact_size": 1 / 3, "iterate": {"relaxation": 0.7}},
    # Navier slip ℓ_s = D/30 on the whole of Γ4, the contact vertex a stagnation point,
    # contact cells h_corner/9, surface facets 1.25 h_corner (the bundled cases' ratio: the
    # f = 2 rung is their mesh), β = 0.35, moves to 1e-5 D (free_surface module docstring)
    "slip": {"flow": lambda sizes, D: {"slip_length": D / 30, "contact_stagnation": True},
             "contact_size": 1 / 9, "surface_size": 1.25,
             "iterate": {"relaxation": 0.35, "move_tolerance": 1e-5, "max_iterations": 80,
                         "stream": "flux"}},
}


def _deposition_row(model, f, contact, g, Q, profiles=None, final=False, sizes=None,
                    **flow_kwargs):
    clock = Clock(COMM)
    treatment = CONTACTS[contact.split()[0]]
    if sizes is None:
        sizes = geometry.MeshSizes().scaled(f)
        sizes = dataclasses.replace(sizes, contact=sizes.corner * treatment["contact_size"])
        if "surface_size" in treatment:
            sizes = dataclasses.replace(sizes, surface=sizes.corner * treatment["surface_size"])
    fm = geometry.deposition_mesh(COMM, g, sizes)
    kwargs = treatment["flow"](sizes, g.capillary_width)
    kwargs.update(flow_kwargs)
    flow = problems.deposition_flow(fm, LAWS[model](), 24.0, 101.6, **kwargs)
    surf, hist = free_surface.iterate(flow, length_scale=g.capillary_width,
                                      **{"max_iterations": 60, **treatment["iterate"]})
    times = clock.stop()
    sol = scene.Solution(fm, flow, g, surf, hist, 24.0, 101.6)
    h = float(surf[0].points[-1, 1])
    p_in = flow.integrate(flow.pressure() * flow.ds(geometry.INLET)) / g.inlet_width
    budget = pressure.budget(flow, g, flow.law, Q)
    sections = flux.section_fluxes(flow, g, surf, Q)
    kin50, _ = flux.kinematic_outside(flow, fm, surf, g.capillary_width / 50)
    row = {"ladder": "deposition", "model": model, "contact": contact, "factor": f,
           "dofs": flow.dofs, **times,
           "continuations": flow.continuations,
           "free_surface_leak": flow.boundary_flux(geometry.FREE) / Q,
           "section_flux_error": sections["max_error"],
           **{f"section_flux_error_{k}": sections[f"max_error_{k}"]
              for k in ("nozzle", "bead", "front", "front_lip")},
           "kinematic_residual_max_outside_D50": kin50,
           "kinematic_residual_outside_corners": hist.residual_outside[-1],
           "kinematic_residual_max_outside_corners": hist.residual_max_outside[-1],
           **{f"pressure_drop_{k}": v[0] for k, v in budget.items()},
           "snes_iterations": flow.snes_iterations,
           "free_surface_iterations": len(hist.residual),
           "bead_height": h, "pressure_drop": p_in,
           "swell_ratio": float(surf[0].points[:, 1].max()) / g.bead_height,
           "mass_balance_error": abs(101.6 * h - Q) / Q,
           "contact_x": float(surf[1].points[-1, 0]),
           "kinematic_residual": hist.residual[-1],
           "kinematic_residual_max": hist.residual_max[-1]}
    if "slip_length" in kwargs:
        row["slip_length"] = kwargs["slip_length"]
    _print(row)
    if final and profiles is not None:
        profiles[model] = scene._sections(sol)
    flow.destroy()
    return row


def deposition(ladders, profiles):
    rows = []
    g = geometry.NozzleGeometry()
    Q = 24.0 * g.inlet_width
    for model, factors in ladders.items():
        for contact in CONTACTS:
            for f in factors:
                rows.append(_deposition_row(model, f, contact, g, Q, profiles,
                                            final=f == min(factors) and contact == "slip"))
    for model in {r["model"] for r in rows}:
        for contact in CONTACTS:
            _against_finest([r for r in rows if r["contact"] == contact
                             and r["model"] == model],
                            ("bead_height", "pressure_drop", "swell_ratio"))
    _print_targets([r for r in rows if r["contact"] == "slip"])
    return rows


FINE = {
    # the bundled cases' mesh (h_bulk D/20) with the lips at D/1600 (Newtonian; at D/3170 the
    # iteration did not converge in 80 steps) or D/3170 (power law), h_surface D/120 and
    # h_contact D/2640: where the kinematic and flux targets are met (free_surface
    # module docstring)
    "newtonian": geometry.MeshSizes(bulk=0.1585, corner=0.002, surface=0.0264, contact=0.0012),
    "power_law": geometry.MeshSizes(bulk=0.1585, corner=0.001, surface=0.0264, contact=0.0012),
}


def fine(models):
    """The ``slip`` treatment on the refined lips, surface and contact of :data:`FINE`."""
    g = geometry.NozzleGeometry()
    Q = 24.0 * g.inlet_width
    rows = []
    for model in models:
        row = _deposition_row(model, 0.0, "slip fine", g, Q, sizes=FINE[model])
        row["ladder"] = "fine"
        rows.append(row)
    return rows


def slip_sensitivity(factor, lengths):
    """Bead height, contact x, leak, pressure drop against the slip length ℓ_s (Newtonian)."""
    g = geometry.NozzleGeometry()
    Q = 24.0 * g.inlet_width
    rows = []
    for k in lengths:
        row = _deposition_row("newtonian", factor, f"slip D/{k:g}", g, Q,
                              slip_length=g.capillary_width / k)
        row["ladder"] = "slip_sensitivity"
        rows.append(row)
    return rows


def _print_targets(rows):
    """The issue-5 targets: Newtonian < 60 s at a rung within 0.5 % (bead height) of the
    finest; shear-thinning < 3 min (wall on 2 ranks; CPU next to it)."""
    for model, limit, need in (("newtonian", 60.0, 5e-3), ("power_law", 180.0, None)):
        mine = [r for r in rows if r["model"] == model]
        ok = [r for r in mine if need is None or (r["bead_height_error"] < need
                                                  and r["factor"] != min(
                                                      q["factor"] for q in mine))]
        if COMM.rank == 0 and ok:
            best = min(ok, key=lambda r: r["wall_time"])
            print(f"target {model}: fastest qualifying rung f = {best['factor']}: wall "
                  f"{best['wall_time']:.1f} s (cpu {best['cpu_time']:.1f} s) against "
                  f"{limit:.0f} s; bead-height error {best['bead_height_error']:.2e}",
                  flush=True)


def _against_finest(rows, keys):
    if not rows:
        return
    for model in {r["model"] for r in rows}:
        mine = [r for r in rows if r["model"] == model]
        finest = min(mine, key=lambda r: r["factor"])
        for r in mine:
            for k in keys:
                r[f"{k}_error"] = abs(r[k] / finest[k] - 1)


def _print(row):
    if COMM.rank == 0:
        print("  ".join(f"{k}={v:.6g}" if isinstance(v, float) else f"{k}={v}"
                        for k, v in row.items()), flush=True)


def _figures(rows, profiles, out):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    panels = [(ladder, keys) for ladder, keys in (
        ("poiseuille", ("velocity_error", "pressure_gradient_error")),
        ("swell", ("swell_ratio_error", "error_vs_literature")),
        ("deposition", ("bead_height_error", "pressure_drop_error", "mass_balance_error",
                        "section_flux_error")))
        if any(r["ladder"] == ladder for r in rows)]
    if not panels:        # only ladders without an error-against-time panel (slip, fine)
        return
    fig, axes = plt.subplots(1, len(panels), figsize=(4.7 * len(panels), 4), squeeze=False)
    for ax, (ladder, keys) in zip(axes[0], panels, strict=True):
        for model in ("newtonian", "power_law"):
            mine = [r for r in rows if r["ladder"] == ladder and r["model"] == model
                    and r.get("contact", "slip") == "slip"]
            for k in keys:
                pts = [(r["cpu_time"], abs(r[k])) for r in mine if k in r and r[k] > 0]
                if pts:
                    t, e = zip(*pts, strict=True)
                    ax.loglog(t, e, "o-", label=f"{model}: {k}")
        ax.set_title(ladder)
        # CPU seconds per rank: reproducible where the wall time carries the machine's load
        ax.set_xlabel("CPU time per rank (s, 2 ranks)")
        ax.set_ylabel("relative error")
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=6)
    fig.tight_layout()
    fig.savefig(out / "bench_deposition.png", dpi=130)
    plt.close(fig)
    if len(profiles) == 2:
        from fenicsvoid.deposition import figures

        g = geometry.NozzleGeometry()
        data = {"sections": profiles["power_law"], "nozzle": dataclasses.asdict(g),
                "inlet_speed": 24.0, "model": "power law n = 0.45"}
        figures.profile_figure(data, out / "bench_deposition_profiles.png",
                               others=[("Newtonian", profiles["newtonian"])])


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="results/bench_deposition")
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--ladders", nargs="+",
                        default=["poiseuille", "swell", "deposition", "slip", "fine"])
    args = parser.parse_args()
    out = Path(args.out)
    if COMM.rank == 0:
        out.mkdir(parents=True, exist_ok=True)
    ladders = {"poiseuille": [2.0, 1.0] if args.quick else [2.0, 1.0, 0.5, 0.25],
               "swell": [2.0, 1.5] if args.quick else [2.0, 1.5, 1.0, 0.7],
               "deposition": {"newtonian": [3.0, 2.0] if args.quick
                              else [3.0, 2.0, 1.5, 1.0],
                              "power_law": [3.0] if args.quick else [3.0, 2.0]}}
    rows, profiles = [], {}
    for name in args.ladders:
        if name == "poiseuille":
            rows += poiseuille(ladders[name])
        elif name == "swell":
            rows += swell(ladders[name])
        elif name == "deposition":
            rows += deposition(ladders[name], profiles)
        elif name == "slip":
            rows += slip_sensitivity(3.0 if args.quick else 2.0, (300, 100, 30, 10))
        elif name == "fine":
            rows += fine(["newtonian", "power_law"])
    if COMM.rank == 0:
        (out / "bench_deposition.json").write_text(json.dumps(rows, indent=2) + "\n")
        _figures(rows, profiles, out)
        print(f"bench_deposition: wrote {out}/bench_deposition.json and figures", flush=True)


if __name__ == "__main__":
    main()
