# %% [markdown]
# # A fibre in a centre-gated disk: where its tip pressure is lowest
#
# In injection moulding of a centre-gated disk the melt enters between two plates at the
# gate and spreads radially. Between plates at $z = \pm h$ the lubrication solution is
# (Appendix B.6, Eq. B.30)
#
# $$v_r = \bar u\,\frac{h}{r}\Big(1 - \frac{z^2}{h^2}\Big), \qquad
#   \bar u = \frac{3Q}{8\pi h^2},$$
#
# planar extension on the mid-plane (stretching along the azimuth), simple shear on the
# walls, both in between (Eq. B.31). A fibre much shorter than the gap sees this flow as
# homogeneous, so Jeffery's solution gives its surface pressure (spec 05 §3.3); at the tip it
# is $p_{tip} - p_0 = \mu K\,\mathbf p\cdot\boldsymbol\Gamma\cdot\mathbf p$ with
# $K = -2\beta_0/\beta''_0$. Over all orientations the minimum is at the stretching axis,
#
# $$\bar p_{min} = \frac{p_{min} - p_0}{\mu\dot\gamma_c} = K\,\frac{\lambda_{max}(\boldsymbol
#   \Gamma)}{\dot\gamma_c},$$
#
# which depends only on the *type* of the flow at the fibre: $\lambda_{max}/\dot\gamma_c = 1/2$
# in any planar flow (the mid-plane and the walls) and $1/(2\sqrt3)$ in equibiaxial
# extension, the least a trace-free $\boldsymbol\Gamma$ allows.
#
# This example runs the `gated_disk` scene, checks these limits, and compares the
# dissertation's published values.

# %%
# SPDX-License-Identifier: MIT
import math
import os
from pathlib import Path

from mpi4py import MPI

import numpy as np
from matplotlib.figure import Figure

import fenicsvoid.gated_disk as gd
from fenicsvoid import cases
from fenicsvoid.gated_disk import figures, scene

comm = MPI.COMM_WORLD
out = Path(os.environ.get("FENICSVOID_EXAMPLE_OUT", Path("example_output") / "gated_disk"))
FIGURES = ["map.png", "heights.png"]
if comm.rank == 0:
    out.mkdir(parents=True, exist_ok=True)

# %% [markdown]
# ## The scene on the bundled case
#
# The bundled case `gated_disk.toml` has the dissertation's disk (half gap $h$ = 1.5 mm, inlet
# radius $h$, outlet radius $30h$) and an $r_e = 6$ fibre. The map is the minimum over
# orientations at every (r, z) of the half section.

# %%
case = cases.load_case(cases.bundled_folder() / "gated_disk.toml")
result = scene.run(case, comm)
res = result.results
if comm.rank == 0:
    print("z/h:", res["heights"])
    print("p̄_min at the outlet:", np.round(res["pbar_min_heights"], 4))
    print(f"least negative: {res['pbar_min_least']:.4f} at z/h = {res['height_least']:.4f}")
    figures.map_figure(result.data["map"], result.data["map_shape"], out / "map.png",
                       height_least=res["height_least"])

K = res["tip_coefficient"]
assert math.isclose(res["pbar_min_wall"], K / 2, rel_tol=1e-12)
assert math.isclose(res["pbar_min_centreline"], K / 2, rel_tol=1e-12)
assert math.isclose(res["pbar_min_least"], K / (2 * math.sqrt(3)), rel_tol=1e-9)

# %% [markdown]
# ## The dissertation's numbers
#
# Its L2854 reports about −10.36 on the walls and the centreline and −9.63 at $X_3 = 0.25$
# (from a grid of 100 radii × 96 × 48 orientations). Both are ours divided by 1.5, the half gap
# in millimetres: its Eq. B.36 multiplies the pressure by $h^{-1}$, although $\bar p$ is already
# dimensionless (a fibre's Jeffery pressure does not depend on its size).

# %%
diss = res["dissertation"]
if comm.rank == 0:
    for key, published in diss["published"].items():
        print(f"{key}: published {published}, ours {diss['ours'][key]:.4f}, "
              f"ours / h[mm] {diss['ours_divided_by_h_mm'][key]:.4f}")
for key, published in diss["published"].items():
    assert abs(diss["ours_divided_by_h_mm"][key] - published) < 0.005

# %% [markdown]
# ## Across the gap, with the library
#
# The same minimum from the library, at the outlet, over the height; the flow-type ratio
# $\lambda_{max}/\dot\gamma_c$ shows where the flow is planar and where it is equibiaxial.

# %%
disk = case.disk
r1, r2 = disk.radii
zeta = np.linspace(0.0, 1.0, 401)
axes = (case.particle.semi_major, case.particle.semi_minor, case.particle.semi_minor)
pmap = gd.minimum_map(r2, zeta * disk.half_gap, axes, flow_rate=disk.flow_rate,
                      half_gap=disk.half_gap)
if comm.rank == 0:
    fig = Figure(figsize=(7.0, 4.0), layout="constrained")
    ax = fig.add_subplot()
    ax.plot(zeta, pmap.pbar, label=r"$\bar p_{min}$")
    ax.axhline(K / 2, color="k", ls=":", lw=0.8, label="planar flow, K/2")
    ax.axhline(K / (2 * math.sqrt(3)), color="k", ls="--", lw=0.8,
               label=r"equibiaxial, $K/(2\sqrt{3})$")
    ax.set_xlabel("z/h at the outlet radius")
    ax.set_ylabel(r"$\min_{\mathbf{p}}(p - p_0)/(\mu\dot\gamma_c)$")
    ax.legend(loc="center right")
    ax.grid(alpha=0.3)
    fig.savefig(out / "heights.png", dpi=110)
assert np.all(pmap.pbar >= K / 2 - 1e-12) and np.all(pmap.pbar <= K / (2 * math.sqrt(3)) + 1e-12)
