# %% [markdown]
# # Measuring voids and fibres in a synthetic micro-CT volume
#
# A micro-CT scan of a printed bead is a grey volume: voids dark, matrix grey, carbon fibres
# bright. The pipeline of spec 03 §3 segments it into three phases (S3), separates the fibres
# and finds their axes from their skeletons (S4–S6), marks their tips (S7), classifies the
# voids by what they touch (S8) and reports the metrics of spec 03 §4:
#
# * phase fractions $\vartheta_p = V_p/V$ (Eq. 3.1) and the contact fractions
#   $\vartheta_{vf} = V_{vf}/V_v$ (Eq. 3.2);
# * the equivalent diameter $d_v = (6V_v/\pi)^{1/3}$ (Eq. 3.3) and sphericity
#   $\Phi = (36\pi V_v^2)^{1/3}/A_v$ (Eq. 3.4) of each void;
# * the length-weighted orientation tensor of the fibre segments (Eqs. 3.5–3.6)
#
# $$a_{ij} = \frac{\sum_k l_k\,p_i^k p_j^k}{\sum_k l_k}.$$
#
# A real scan has no ground truth. A synthetic bead does: `synthetic_bead` places fibres and
# tip-biased voids with known labels and axes, then renders a noisy grey volume (spec 03 §7).
# The example measures the grey volume and compares with the same metrics on the exact labels
# and fibres.

# %%
# SPDX-License-Identifier: MIT
import os
from pathlib import Path

from mpi4py import MPI

import numpy as np

import fenicsvoid.microct as fm
from fenicsvoid.microct import figures

comm = MPI.COMM_WORLD
out = Path(os.environ.get("FENICSVOID_EXAMPLE_OUT",
                          Path("example_output") / "microct_synthetic_bead"))
FIGURES = ["slices.png", "histograms.png"]
if comm.rank == 0:
    out.mkdir(parents=True, exist_ok=True)

# %% [markdown]
# ## A synthetic bead and its measurement
#
# A 96³ ROI of 1.4 µm voxels with 7 % fibres (7 µm diameter, Weibull aspect ratios) mostly
# along the print axis z, 11 % voids and grey noise $\sigma_n = 0.02$ between levels
# 0.2/0.5/0.8. The image analysis is numpy and scikit-image: it runs on rank 0 and the
# numbers are broadcast.

# %%
H = 1.4e-6                                           # voxel size, m
if comm.rank == 0:
    bead = fm.synthetic_bead(size=96, voxel_size=H, seed=1, noise=0.02,
                             orientation=[[0.25, 0, 0], [0, 0.15, 0], [0, 0, 0.60]])
    segmentation = fm.segment_phases(bead.grey)      # S3: thresholds from the histogram
    measured = fm.characterise(segmentation.labels, spacing=H)          # S4–S10
    truth = fm.characterise(bead.labels, spacing=H, fibres=bead.truth)  # exact labels, axes
    shared = (measured.metrics, truth.metrics, bead.orientation_tensor)
else:
    shared = None
got, ref, a_placed = comm.bcast(shared, root=0)

# %% [markdown]
# ## Against the truth
#
# The grey levels are 15 σ apart, so the segmentation is exact and so are the fractions and
# counts. The orientation tensor carries the skeleton's direction error (spec 03 V6) and a
# one-voxel length bias on fibres cut by the faces; a tip void whose contact with a tip region
# is marginal may change class when the detected end moves by a voxel.

# %%
a_got = np.asarray(got["orientation_tensor"])
if comm.rank == 0:
    for key in ("matrix", "fibre", "void"):
        print(f"ϑ_{key}: measured {got['volume_fractions'][key]:.5f}, "
              f"truth {ref['volume_fractions'][key]:.5f}")
    print(f"voids {got['void_count']} (truth {ref['void_count']}), fibres "
          f"{got['fibre_count']} (truth {ref['fibre_count']})")
    print(f"void volume at fibre tips: {got['fraction_void_volume_at_fibre_tips']:.4f} "
          f"(truth {ref['fraction_void_volume_at_fibre_tips']:.4f})")
    print(f"a_ij: measured diagonal {np.diag(a_got).round(4)}, placed "
          f"{np.diag(a_placed).round(4)}; largest difference "
          f"{np.abs(a_got - a_placed).max():.4f}")
assert got["volume_fractions"] == ref["volume_fractions"]
assert got["void_count"] == ref["void_count"] and got["fibre_count"] == ref["fibre_count"]
assert np.abs(a_got - a_placed).max() < 0.02
assert abs(got["fraction_void_volume_at_fibre_tips"]
           - ref["fraction_void_volume_at_fibre_tips"]) < 0.03
assert np.isclose(np.trace(a_got), 1.0) and got["theta_vt"] <= got["theta_vf"]

# %% [markdown]
# ## Figures
#
# Three mid-planes with the fibres and the three void classes overlaid, and the
# distributions of void size, sphericity, fibre aspect ratio and orientation with their fits
# (spec 03 §4.5).

# %%
if comm.rank == 0:
    figures.slices_figure(bead.grey, measured.category_volume(), out / "slices.png",
                          spacing=H, axes=measured.axes, title="synthetic bead, 96³ voxels")
    figures.histograms_figure(measured.tables, measured.metrics, out / "histograms.png",
                              title="synthetic bead, measured")
