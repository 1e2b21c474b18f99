# %% [markdown]
# # Melt flow through the nozzle onto the table, with a computed free surface
#
# A planar section of the large-area printer's nozzle: the melt enters at $U_{in}$ through
# an inlet of width $W_{in}$, contracts into the capillary of width $D$, leaves it a gap
# $H_g$ above the table, turns and is laid down as a bead carried away at the print speed
# $V_s$. It is a creeping, isothermal, incompressible Stokes flow (spec 07 §1.1, Eqs.
# 5.86–5.89)
#
# $$\nabla\cdot\mathbf u = 0,\qquad \nabla\cdot\boldsymbol\sigma = 0,\qquad
#   \boldsymbol\sigma = 2\mu(\dot\gamma)\,\mathbf D - p\,\mathbf I,$$
#
# with no slip on the nozzle walls, the table moving at $V_s$ (Navier slip near the contact
# line), and on the free surface $\mathbf u\cdot\mathbf n = 0$ with zero traction (spec 07
# §1.3). The surface is not known in advance: a kinematic iteration moves it until no melt
# crosses it (§1.4). Mass conservation fixes the far-downstream bead thickness (§1.2)
#
# $$h_b = \frac{U_{in} W_{in}}{V_s},$$
#
# 1.20 mm for the bundled geometry, and away from the contraction the capillary carries the
# developed Poiseuille profile $u = \tfrac32 U\,(1 - (2s/D)^2)$ (spec 07 §7, V1/V3).
# This example solves the Newtonian flow on a coarse mesh and checks both.

# %%
# SPDX-License-Identifier: MIT
import math
import os
from pathlib import Path

from mpi4py import MPI

import numpy as np

from fenicsvoid import cases
from fenicsvoid.deposition import figures, scene, stokes

comm = MPI.COMM_WORLD
out = Path(os.environ.get("FENICSVOID_EXAMPLE_OUT",
                          Path("example_output") / "deposition_free_surface"))
FIGURES = ["velocity.png", "velocity_profiles.png"]
if comm.rank == 0:
    out.mkdir(parents=True, exist_ok=True)

# %% [markdown]
# ## The case
#
# We take the bundled `deposition_newtonian.toml` (spec 07 §9.5 preset, 817 Pa·s) and replace
# its fine mesh by a coarse one, about 2·10⁴ degrees of freedom: the bulk cell 0.24 mm,
# refined to 48 µm at the lips and 5 µm at the contact point. A larger relaxation of the
# surface moves converges in fewer iterations on this mesh.

# %%
document = cases.read_document(cases.bundled_folder() / "deposition_newtonian.toml")
document["solver"] = {"h_bulk": 2.4e-4, "h_corner": 4.8e-5, "h_surface": 1.2e-4,
                      "h_contact": 4.8e-5 / 9}
document["free_surface"].update(relaxation=0.35, max_iterations=80)
document["output"] = {"figures": True, "fields": False}  # figure data gathered on rank 0
case = cases.parse_case(document, "deposition_free_surface")
result = scene.run(case, comm)        # collective: Stokes solves distributed over the ranks
res = result.results

# %% [markdown]
# ## Mass balance and the developed profile

# %%
g = case.geometry
h_b = g.inlet_speed * g.inlet_width / g.print_speed
if comm.rank == 0:
    print(f"{res['dofs']} dofs; free surface converged in {res['free_surface_iterations']} "
          f"iterations, kinematic residual outside the corners "
          f"{res['kinematic_residual_outside_corners']:.1e}")
    print(f"bead height: computed {res['bead_height'] * 1e3:.5f} mm, mass balance "
          f"{h_b * 1e3:.5f} mm (error {res['mass_balance_error']:.1e})")
    print(f"pressure drop {res['pressure_drop'] / 1e3:.1f} kPa; capillary "
          f"{res['pressure_drop_capillary'] / 1e3:.1f} kPa against the lubrication estimate "
          f"{res['pressure_drop_capillary_lubrication'] / 1e3:.1f} kPa")
# the contact line leaks O(h_contact) of the flux (measured 1e-4 on this mesh)
assert math.isclose(res["bead_height"], h_b, rel_tol=3e-4)
for kind in ("nozzle", "bead", "front"):
    assert res[f"section_flux_error_{kind}"] < 3e-4, kind

# %% [markdown]
# The cross-section half-way down the capillary, one width below its entrance, against the
# developed Newtonian profile with the same flux. The figure data live on rank 0.

# %%
if comm.rank == 0:
    data = result.data["figure"]
    x, v = data["sections"]["capillary middle"]               # mm, mm/s
    half, centre = 0.5 * (x[-1] - x[0]), 0.5 * (x[-1] + x[0])
    flux = data["inlet_speed"] * data["nozzle"]["inlet_width"]
    developed = stokes.power_law_poiseuille(x - centre, flux / (2 * half), half, 1.0)
    deviation = np.abs(v - developed).max() / developed.max()
    print(f"capillary middle: largest deviation from the developed profile {deviation:.2%}")
else:
    deviation = None
deviation = comm.bcast(deviation, root=0)
assert deviation < 0.01

# %% [markdown]
# ## Figures
#
# The speed with streamlines and the computed free surface, and the axial velocity across
# four sections with the developed Newtonian and power-law profiles.

# %%
if comm.rank == 0:
    speed, _, _ = figures.field_figures(data)       # |u|, shear rate and pressure figures
    speed.savefig(out / "velocity.png", dpi=130)
    figures.profile_figure(data, out / "velocity_profiles.png")
