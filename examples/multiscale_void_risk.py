# %% [markdown]
# # Where fibre tips pull the melt below the nucleation pressure
#
# The multiscale chain of spec 07 (one-way coupled):
#
# 1. the **macro flow** of the melt through the nozzle onto the table (the `deposition`
#    scene);
# 2. **streamlines** seeded on the inlet at equal flux fractions (§2.1), along which the
#    velocity gradient $\mathbf L_\psi(t)$ and pressure $p_\psi(t)$ are sampled (§2.3);
# 3. on each streamline a **rigid fibre** (2D ellipse, $r_e = 6$, $a = 42$ µm) in a disk of
#    fluid of radius $R = m\,a/2$ driven by the far field
#    $\mathbf u = \mathbf R^T\mathbf u_\psi + (\mathbf R^T\mathbf L_\psi\mathbf R)\,\Delta\mathbf X$
#    and $p = p_\psi$ (Eqs. 5.90–5.94), its rotation free of torque; the surface pressure
#    $p_{tip}(t)$ is recorded for several initial angles (§2.4–2.6);
# 4. the **margin** $p_{tip} - p_{crit}$ to the pressure at which voids nucleate.
#
# The finite disk stands for the neighbouring fibres: its size factor $m$ is chosen so that
# the fibre stalls in shear at the steady Folgar–Tucker angle for Bay's interaction
# coefficient (§3),
#
# $$C_I = 0.0184\,e^{-0.7148\,\vartheta_f r_e}\ \text{(D.56)},\qquad
#   m = -1.4285 + \sqrt{45.89 - 1.48\cdot10^{3}C_I + 2.38\cdot10^{4}C_I^2
#       - 2.30\cdot10^{5}C_I^3 + 8.68\cdot10^{5}C_I^4}\ \text{(7.9)},$$
#
# $C_I = 0.0128$ and $m \approx 4.08$ for $\vartheta_f = 8.4$ % and $r_e = 6$. This example runs
# the chain on a coarse macro mesh with four streamlines and three initial angles, checks $C_I$
# and $m$, and compares the confined fibre with Jeffery's dilute one.

# %%
# SPDX-License-Identifier: MIT
import math
import os
from pathlib import Path

from mpi4py import MPI

from fenicsvoid import cases
from fenicsvoid.coupling import figures, scene

comm = MPI.COMM_WORLD
out = Path(os.environ.get("FENICSVOID_EXAMPLE_OUT",
                          Path("example_output") / "multiscale_void_risk"))
FIGURES = ["streamlines.png", "pressure_bounds.png"]
if comm.rank == 0:
    out.mkdir(parents=True, exist_ok=True)

# %% [markdown]
# ## The case
#
# The main job `lsam_multiscale.toml` runs 22 streamlines × 13 angles on the fine mesh with a
# computed free surface (about 3 minutes on 2 cores). Here the macro mesh is coarse, the bead
# keeps its prescribed level shape (`mode = "fixed"`, FS0) and the ensemble is small; $m$ is
# still computed by the effective-domain chain (`domain_factor = 0`).

# %%
document = cases.read_document(cases.bundled_folder() / "lsam_multiscale.toml")
document["solver"] = {"h_bulk": 2.4e-4, "h_corner": 4.8e-5, "h_surface": 1.2e-4}
document["free_surface"] = {"mode": "fixed"}
document["multiscale"].update(n_streamlines=4, initial_angles=3)
del document["multiscale"]["compare_with"]          # no sibling run to report beside it
case = cases.parse_case(document, "multiscale_void_risk")
result = scene.run(case, comm)     # collective: macro flow, streamlines, fibres on the ranks
res = result.results

# %% [markdown]
# ## The effective fluid domain

# %%
ms = case.multiscale
C_I = 0.0184 * math.exp(-0.7148 * ms.volume_fraction * ms.aspect_ratio)       # D.56
if comm.rank == 0:
    print(f"C_I = {res['C_I']:.6f} (Bay, D.56: {C_I:.6f})")
    print(f"Folgar–Tucker angle {res['theta_FT']:.4f} rad; the FEA stalls there at "
          f"m = {res['domain_factor']:.3f} (fit 7.9: {res['domain_factor_fit']:.3f})")
assert math.isclose(res["C_I"], C_I, rel_tol=1e-12)
assert math.isclose(res["domain_factor_fit"], 4.08, abs_tol=0.005)    # spec 07 §3: 4.08
# m matched by this run's FEA stall angles against the dissertation's fit (7.9)
assert math.isclose(res["domain_factor"], res["domain_factor_fit"], rel_tol=0.03)

# %% [markdown]
# ## Tip pressure along the streamlines
#
# On every streamline the most negative surface pressure sits at a fibre tip (spec 07 §4),
# and the confined fibre feels a stronger suction than Jeffery's fibre in unbounded fluid.
# The bundled critical pressure is −101 325 Pa gauge, absolute zero: below it the melt is
# in tension, and a negative margin marks a fibre tip that may nucleate a void.

# %%
rows = res["streamlines"]
if comm.rank == 0:
    print(f"critical pressure {res['critical_pressure'] / 1e3:.1f} kPa (gauge)")
    for r in rows:
        print(f"{r['label']:>6}: p_tip min {r['p_fibre_min'] / 1e6:+.3f} MPa in the "
              f"{r['zone_at_min']} (Jeffery {r['jeffery_p_fibre_min'] / 1e6:+.3f} MPa), "
              f"margin {r['margin_min'] / 1e6:+.3f} MPa, residence {r['residence_time']:.3f} s")
for r in rows:
    assert r["min_at_tips"] and r["p_fibre_min"] < r["jeffery_p_fibre_min"] < 0, r["label"]
assert res["global_p_fibre_min"] == min(r["p_fibre_min"] for r in rows)

# %% [markdown]
# ## Figures
#
# The streamlines coloured by the macro pressure, and the bounds of the tip-pressure
# difference $\Delta P = p_{tip} - p_\psi$ over the initial angles on the feature
# streamlines, against arc length (as Figs. 7.8–7.12).

# %%
if comm.rank == 0:
    data = result.data["figure"]
    figures.streamlines_figure(data["lines"], corners=res["corner_points"]).savefig(
        out / "streamlines.png", dpi=120)
    figures.pressure_bounds_figure(data).savefig(out / "pressure_bounds.png", dpi=120)
