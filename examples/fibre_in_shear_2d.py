# %% [markdown]
# # A rigid fibre in shear by finite elements (2D)
#
# One rigid ellipse of aspect ratio $r_e = a/b$ turns in a Newtonian simple shear inside a
# disk of fluid of radius $R = m\,a$. The fluid obeys steady Stokes flow (spec 05
# Eqs. 5.86–5.89)
#
# $$\nabla\cdot\boldsymbol\sigma = 0,\quad \nabla\cdot\mathbf u = 0,\quad
#   \boldsymbol\sigma = 2\mu\,\mathbf D(\mathbf u) - p\,\mathbf I,$$
#
# with the far field $\mathbf u = \mathbf L\,\mathbf x$ on the outer circle (Eq. 5.90) and a
# rigid rotation $\mathbf u = \dot\phi\,\mathbf e_3\times\mathbf x$ on the particle (Eq. 5.93).
# The unknown rate $\dot\phi$ makes the hydrodynamic torque vanish (Eqs. 5.113–5.117); RK4
# advances the angle (Eqs. 5.124–5.125). The problem is linear, so the scene factorises one
# Taylor–Hood ($P_2/P_1$) matrix and superposes unit solutions: every step costs microseconds.
#
# Jeffery's 2D solution is the reference (spec 05 §2.2 and §3.6): the same period
# $2\pi(r_e + 1/r_e)/\dot\gamma$ as in 3D, and in simple shear the tip pressure
# $\bar p_{min} = -(1 + r_e)$ with $\bar p = (p - p_0)/(\mu\dot\gamma)$ (Eq. 5.126) at
# $\phi = \pi/4$. The example runs one orbit of the bundled case and compares.

# %%
# SPDX-License-Identifier: MIT
import math
import os
from pathlib import Path

from mpi4py import MPI

import fenicsvoid.jeffery as fj
from fenicsvoid import cases
from fenicsvoid.fibre import figures, scene

comm = MPI.COMM_WORLD
out = Path(os.environ.get("FENICSVOID_EXAMPLE_OUT", Path("example_output") / "fibre_in_shear_2d"))
FIGURES = ["history.png", "pressure.png"]
if comm.rank == 0:
    out.mkdir(parents=True, exist_ok=True)

# %% [markdown]
# ## The case
#
# `fibre_ellipse_2d.toml`: $r_e = 6$, $b = 10$ µm, $\mu = 1$ Pa·s, $\dot\gamma = 1$ s⁻¹ and
# a disk of $R = 40a$ (in 2D the confinement decays only as $(a/R)^2$). `t_end = 0` (the
# default) runs one full period at $\Delta t = 0.1/\dot\gamma$. The scene can also estimate the
# discretisation error of the tip pressure on two tip-refined meshes; we switch that off to
# keep the example to a few seconds.

# %%
document = cases.read_document(cases.bundled_folder() / "fibre_ellipse_2d.toml")
document["solver"]["tip_error_estimate"] = False
case = cases.parse_case(document, "fibre_in_shear_2d")
result = scene.run(case, comm)          # collective: the mesh is distributed over the ranks
res = result.results

# %% [markdown]
# ## Against Jeffery
#
# The scene evaluates Jeffery's rate and tip pressure at the FEA's own orientations; the
# differences are relative to their amplitudes over the orbit.

# %%
r_e = case.particle.aspect_ratio
period = fj.tumbling_period(r_e)                      # 2π(r_e + 1/r_e)/γ̇, Eq. 5.68
if comm.rank == 0:
    print(f"{res['dofs']} dofs on {comm.size} rank(s), {res['steps']} RK4 steps")
    print(f"period: FEA {res['period']:.4f} s, Jeffery {period:.4f} s "
          f"({res['jeffery_period_difference']:+.2%})")
    print(f"rotation rate: largest difference from Jeffery {res['jeffery_rate_difference']:.1e}")
    print(f"tip pressure: FEA {res['pbar_tip_min']:.4f}, Jeffery 2D -(1 + r_e) = {-(1 + r_e):.4f}")
# R = 40a slows the slow phase of the orbit by about 0.25 %; the tip pressure is sampled
# every Δt = 0.1 near φ = π/4 on a mesh with h_tip = b/40
assert math.isclose(res["period"], period, rel_tol=5e-3)
assert res["jeffery_rate_difference"] < 2e-3
assert math.isclose(res["pbar_tip_min"], -(1 + r_e), rel_tol=5e-3)

# %% [markdown]
# ## Figures
#
# The orbit against Jeffery's, and the pressure around the particle at the instant of the
# surface minimum (gathered on rank 0).

# %%
if comm.rank == 0:
    figures.history_figure(result.data["history"], out / "history.png")
    figures.pressure_figure(result.data["figure"], out / "pressure.png")
