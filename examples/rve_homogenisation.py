# %% [markdown]
# # Periodic-RVE homogenisation against exact and Mori–Tanaka values
#
# A voxel RVE of matrix and fibre material (Table 4.1: ABS and T300 carbon) is loaded by a mean
# strain $\hat{\boldsymbol\varepsilon}$ or a mean temperature gradient $\hat{\mathbf G}$ with
# periodic boundary conditions (spec 04 Eqs. 4.1–4.3), written as a periodic fluctuation:
#
# $$\mathbf u = \hat{\boldsymbol\varepsilon}\,\mathbf x + \tilde{\mathbf u}:\quad
#   \int_\Omega \big(\mathbb C:(\hat{\boldsymbol\varepsilon}
#   + \boldsymbol\varepsilon(\tilde{\mathbf u}))\big):\boldsymbol\varepsilon(\mathbf v)
#   \,\mathrm d\Omega = 0,$$
#
# $$T = \hat{\mathbf G}\cdot\mathbf x + \tilde T:\quad
#   \int_\Omega \boldsymbol\kappa\,(\hat{\mathbf G} + \nabla\tilde T)\cdot\nabla w
#   \,\mathrm d\Omega = 0,$$
#
# for all periodic $\mathbf v$ and $w$. Six strains and one temperature change give
# $\mathbb C_{eff}$ (least squares, Eqs. 4.8–4.20) and the CTE (Eqs. 4.22–4.25); three
# gradients give $\boldsymbol\kappa_{eff}$ (Eq. 4.35). The example checks the FE route twice
# (spec 04 §6):
#
# * **V3, a laminate** of layers normal to $x_3$: exact for the FE discretisation. With
#   isotropic layers, $C_{33} = \langle 1/C_{33}\rangle^{-1}$,
#   $C_{44} = C_{55} = \langle 1/C_{44}\rangle^{-1}$, $\kappa_{11} = \langle\kappa\rangle$ and
#   $\kappa_{33} = \langle 1/\kappa\rangle^{-1}$ (the Wiener bounds).
# * **V8/V9, a sphere** at 10 % in a cube: the scene's Mori–Tanaka estimate (Eqs. 4.36–4.37)
#   equals the closed form for spheres, and the FE conductivity lies inside the
#   Hashin–Shtrikman bounds.

# %%
# SPDX-License-Identifier: MIT
import os
from pathlib import Path

from mpi4py import MPI

import numpy as np

import fenicsvoid.homogenization as fh
from fenicsvoid import cases
from fenicsvoid.homogenization import figures, scene

comm = MPI.COMM_WORLD
out = Path(os.environ.get("FENICSVOID_EXAMPLE_OUT", Path("example_output") / "rve_homogenisation"))
FIGURES = ["fe_vs_mori_tanaka.png", "stress_slice.png"]
if comm.rank == 0:
    out.mkdir(parents=True, exist_ok=True)

# %% [markdown]
# ## Voxel RVEs as label files
#
# The `rve` scene reads integer labels from a `.npy` file in axis order x, y, z (what the
# `microct` scene hands over). Here the generator's phantoms are written into the output
# folder by rank 0; every rank then reads the case.

# %%
laminate = fh.laminate((3, 3, 6), [0, 1, 1, 0, 0, 0], axis=2)     # 1/3 fibre
sphere = fh.centred_sphere(12, 0.1)                                # 12³ voxels, ≈ 9 % fibre
if comm.rank == 0:
    np.save(out / "laminate.npy", laminate)
    np.save(out / "sphere.npy", sphere)
comm.Barrier()


def rve_case(labels_file, **microstructure):
    """An rve case on a label file: 0 = matrix, 1 = fibre, Table 4.1 materials (defaults)."""
    return cases.parse_case({
        "scene": "rve", "title": labels_file,
        "microstructure": {"voxels": str((out / labels_file).resolve()),
                           "labels": {"0": "matrix", "1": "fibre"}, **microstructure},
        "solver": {"method": "lu"}, "output": {"figures": True}}, "rve_homogenisation")


# %% [markdown]
# ## V3: the laminate is exact

# %%
case = rve_case("laminate.npy")
lam = scene.run(case, comm).results
matrix, fibre = case.materials.matrix, case.materials.fibre
c = np.array([4, 2]) / 6                                   # matrix, fibre layers
C = [fh.isotropic_stiffness(p.E, p.nu) for p in (matrix, fibre)]


def harmonic(values):
    """The series average ⟨1/x⟩⁻¹ over the layers."""
    return 1.0 / (c @ (1.0 / np.asarray(values)))


exact = {"C33": harmonic([Ci[2, 2] for Ci in C]), "C44": harmonic([Ci[3, 3] for Ci in C]),
         "kappa11": c @ [matrix.conductivity, fibre.conductivity],
         "kappa33": harmonic([matrix.conductivity, fibre.conductivity])}
C_eff, kappa = np.array(lam["C_eff"]), np.array(lam["conductivity"])
fe = {"C33": C_eff[2, 2], "C44": C_eff[3, 3], "kappa11": kappa[0, 0], "kappa33": kappa[2, 2]}
error = max(abs(fe[k] / exact[k] - 1) for k in exact)
if comm.rank == 0:
    for key in exact:
        print(f"laminate {key}: FE {fe[key]:.6g}, exact {exact[key]:.6g}")
assert error < 1e-9   # LU: exact up to rounding

# %% [markdown]
# ## V8/V9: a sphere against Mori–Tanaka and the Hashin–Shtrikman bounds
#
# Mori–Tanaka needs the fibres' orientation tensor and aspect ratio; an aspect ratio of 1 is a
# sphere (its orientation does not matter). For spheres the estimate is the lower
# Hashin–Shtrikman bound; a cubic array of voxelated spheres is a little stiffer.

# %%
result = scene.run(rve_case("sphere.npy", orientation=(np.eye(3) / 3).tolist(), aspect_ratio=1.0),
                   comm)
res, mt = result.results, result.results["mori_tanaka"]
theta = res["volume_fractions"]["fibre"]
K_m, G_m = fh.isotropic_moduli(C[0])[:2]
K_f, G_f = fh.isotropic_moduli(C[1])[:2]
K_mt, G_mt = fh.dilute_spheres(K_m, G_m, K_f, G_f, theta)
k_lo, k_hi = fh.hashin_shtrikman_conductivity([1 - theta, theta],
                                              [matrix.conductivity, fibre.conductivity])
fe_k, mt_k = res["magnitudes"]["kappa"], mt["magnitudes"]["kappa"]
if comm.rank == 0:
    print(f"sphere θ_f = {theta:.4f}: K FE {res['magnitudes']['K'] / 1e9:.4f} GPa, "
          f"MT {mt['magnitudes']['K'] / 1e9:.4f} GPa (closed form {K_mt / 1e9:.4f})")
    print(f"  G FE {res['magnitudes']['G'] / 1e9:.4f} GPa, MT {mt['magnitudes']['G'] / 1e9:.4f} "
          f"GPa; κ FE {fe_k:.4f} W/m/K in the HS bounds [{k_lo:.4f}, {k_hi:.4f}]")
assert np.isclose(mt["magnitudes"]["K"], K_mt, rtol=1e-12)
assert np.isclose(mt["magnitudes"]["G"], G_mt, rtol=1e-12)
assert k_lo <= fe_k <= k_hi
# 12³ voxels (a radius of 3.4 voxels): FE above MT by 2–6 % (spec 04 V9: 2 % needs ≥ 8
# voxels per radius)
for key in ("K", "G", "kappa"):
    assert 0.0 < res["magnitudes"][key] / mt["magnitudes"][key] - 1 < 0.07, key

# %% [markdown]
# ## Figures
#
# Matrix-normalised FE and Mori–Tanaka values, and the von Mises stress of the load case
# $\hat\varepsilon_{11}$ on the mid-plane (both on rank 0, where the scene gathers the fields).

# %%
if comm.rank == 0:
    figures.comparison_figure(res["normalised"], mt["normalised"], out / "fe_vs_mori_tanaka.png")
    fig = result.data["figure"]
    figures.stress_slice_figure(fig["von_mises_11"], fig["phases"], out / "stress_slice.png")
