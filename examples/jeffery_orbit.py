# %% [markdown]
# # Jeffery orbit of a rigid fibre in simple shear
#
# A rigid prolate spheroid of aspect ratio $r_e = a/b$ sits in a Newtonian simple shear
# $v_3 = \dot\gamma X_2$ (vorticity axis $X_1$, gradient $X_2$, flow $X_3$; spec 05 §1). Its axis
# $\mathbf p$ turns by Jeffery's equation (spec 05 Eq. 5.13, in vector form §2.1)
#
# $$\dot{\mathbf p} = \boldsymbol\Xi\,\mathbf p + \kappa\big(\boldsymbol\Gamma\mathbf p
#   - (\mathbf p\cdot\boldsymbol\Gamma\mathbf p)\,\mathbf p\big),
#   \qquad \kappa = \frac{r_e^2 - 1}{r_e^2 + 1},$$
#
# which in simple shear is $\dot\phi = \tfrac{\dot\gamma}{2}(1 + \kappa\cos 2\phi)$ (Eq. 5.65):
# the fibre tumbles with the period (Eq. 5.68)
#
# $$\tau_1 = \frac{4\pi}{\dot\gamma\sqrt{1-\kappa^2}}
#          = \frac{2\pi}{\dot\gamma}\Big(r_e + \frac{1}{r_e}\Big),$$
#
# the same on every orbit. The fluid pressure on its surface follows from Jeffery's field; at
# the tips it is $p_{tip} - p_0 = -2\mu(\beta_0/\beta''_0)\,\mathbf p\cdot\boldsymbol\Gamma
# \cdot\mathbf p$ (spec 05 §3.3), most negative when $\mathbf p$ lies along the stretching axis,
# where $\bar p = (p - p_0)/(\mu\dot\gamma_c)$ (Eq. 5.126) is $-15.5337$ for $r_e = 6$.
#
# This example runs the `jeffery` scene over one orbit, checks the period and the tip
# suction against these closed forms, and then measures the period on the ODE for several
# aspect ratios and two initial orientations.

# %%
# SPDX-License-Identifier: MIT
import math
import os
from pathlib import Path

from mpi4py import MPI

import numpy as np
from matplotlib.figure import Figure

import fenicsvoid.jeffery as fj
from fenicsvoid import cases, kinematics
from fenicsvoid.jeffery import figures, scene

comm = MPI.COMM_WORLD
out = Path(os.environ.get("FENICSVOID_EXAMPLE_OUT", Path("example_output") / "jeffery_orbit"))
FIGURES = ["orbit.png", "periods.png"]
if comm.rank == 0:
    out.mkdir(parents=True, exist_ok=True)

# %% [markdown]
# ## One orbit with the scene
#
# We start from the bundled case `jeffery_shear.toml` ($r_e = 6$, $\dot\gamma = 1$ s⁻¹,
# $\mu = 1$ Pa·s, fibre along $X_2$) and keep its single period; only the output step is
# made coarser. `run(case, comm)` computes on rank 0 and broadcasts the result to every rank.

# %%
document = cases.read_document(cases.bundled_folder() / "jeffery_shear.toml")
document["time"]["dt"] = 0.05
case = cases.parse_case(document, "jeffery_orbit")
result = scene.run(case, comm)
res = result.results

r_e, rate = case.particle.aspect_ratio, case.flow.shear_rate
period_exact = 2 * math.pi / rate * (r_e + 1 / r_e)          # Eq. 5.68
if comm.rank == 0:
    print(f"period: scene {res['period']:.6f} s, Eq. 5.68 {period_exact:.6f} s")
    print(f"tip pressure: min over the orbit {res['pbar_tip_min']:.4f}, optimum "
          f"{res['pbar_opt_min']:.5f}, exact -15.5337 (spec 05 §3.3)")
assert math.isclose(res["period"], period_exact, rel_tol=1e-10)
# the optimum is exact; the orbit's samples (Δφ ≈ 0.03 near φ = π/4) are within Δφ² of it
assert math.isclose(res["pbar_opt_min"], -15.5337, rel_tol=1e-5)
assert math.isclose(res["pbar_tip_min"], -15.5337, rel_tol=2e-3)

# %% [markdown]
# The scene's history holds the Euler angles and the normalised surface-pressure extremes at
# every output step; the package's figure function draws them.

# %%
if comm.rank == 0:
    figures.history_figure(result.data["history"], out / "orbit.png")

# %% [markdown]
# ## The period on the ODE, for several aspect ratios
#
# `measured_period` integrates Jeffery's equation and times the crossings of a plane through
# the rotation axis, without the closed form. Starting in the flow–gradient plane or out of
# it gives the same period: every Jeffery orbit of a spheroid has the period (5.68).

# %%
L = kinematics.velocity_gradient("SS", shear_rate=rate)
ratios = np.array([1.5, 2.0, 4.0, 6.0, 10.0, 20.0])
starts = {"in plane": (0.0, -0.5 * math.pi, 0.0), "out of plane": (0.3, 1.0, 0.0)}
measured = {name: np.array([fj.measured_period(L, r, angles) for r in ratios])
            for name, angles in starts.items()} if comm.rank == 0 else None
measured = comm.bcast(measured, root=0)
closed = fj.tumbling_period(ratios, rate)
worst = max(np.abs(m / closed - 1).max() for m in measured.values())
if comm.rank == 0:
    print(f"measured against Eq. 5.68 for r_e = {ratios.tolist()}: largest relative "
          f"difference {worst:.1e}")
assert worst < 1e-9

# %%
if comm.rank == 0:
    fig = Figure(figsize=(6, 4), layout="constrained")
    ax = fig.subplots()
    fine = np.linspace(1.0, 21.0, 200)
    ax.plot(fine, fj.tumbling_period(fine, rate), "k-", lw=1, label="Eq. 5.68")
    for (name, values), marker in zip(measured.items(), "os", strict=True):
        ax.plot(ratios, values, marker, mfc="none", label=f"ODE, start {name}")
    ax.set_xlabel("aspect ratio $r_e$")
    ax.set_ylabel(r"period $\tau_1$ (s) at $\dot\gamma$ = 1 s$^{-1}$")
    ax.legend()
    ax.grid(alpha=0.3)
    fig.savefig(out / "periods.png", dpi=120)
