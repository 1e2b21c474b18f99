# %% [markdown]
# # Steady fibre-orientation tensor by Newton's method
#
# The second-order orientation tensor $\mathbf a = \langle\mathbf p\mathbf p\rangle$ of a
# short-fibre suspension evolves by the Folgar–Tucker model (spec 06 Eqs. 6.9–6.16, §2.2)
#
# $$\dot{\mathbf a} = \mathbf W\mathbf a - \mathbf a\mathbf W
#   + \kappa\big(\mathbf D\mathbf a + \mathbf a\mathbf D - 2\,\mathbb A:\mathbf D\big)
#   + 2C_I\dot\gamma\,(\mathbf I - \alpha\,\mathbf a),$$
#
# with $\kappa = (r_e^2-1)/(r_e^2+1)$ (Eq. 6.5), $\dot\gamma = \sqrt{2\mathbf D:\mathbf D}$,
# $\alpha = 3$ in 3D, and the fourth-order tensor $\mathbb A$ from a closure of $\mathbf a$
# (spec 06 §3). Instead of integrating to the long-time state, the steady state
# $\mathbf F(\mathbf a) = \dot{\mathbf a} = 0$ is found directly by Newton–Raphson
# $\mathbf x^+ = \mathbf x - \mathbf J^{-1}\mathbf R$ (Eq. 6.3) on the five independent
# components (Eq. 6.17), with the exact Jacobian of model and closure.
#
# This example runs the `orientation` scene with its transient beside Newton, then solves nine
# homogeneous flows in one batched Newton call and checks every root against a long DOP853
# integration (spec 06 §10, item 6).

# %%
# SPDX-License-Identifier: MIT
import os
from pathlib import Path

from mpi4py import MPI

import numpy as np
from matplotlib.figure import Figure

import fenicsvoid.orientation as fo
from fenicsvoid import cases, kinematics
from fenicsvoid.orientation import scene

comm = MPI.COMM_WORLD
out = Path(os.environ.get("FENICSVOID_EXAMPLE_OUT",
                          Path("example_output") / "orientation_steady_state"))
FIGURES = ["transient.png", "flows.png"]
if comm.rank == 0:
    out.mkdir(parents=True, exist_ok=True)

# %% [markdown]
# ## Simple shear: Newton and the transient
#
# The bundled case `orientation_ft_shear_transient.toml` is the Chapter 7 material point:
# Folgar–Tucker with the VST closure, $C_I = 0.0128$ (Bay), $r_e = 6$, simple shear, starting
# isotropic. With `transient = true` the scene also integrates $\mathbf a(t)$ until
# $\|\dot{\mathbf a}\| < 10^{-8}\dot\gamma$.

# %%
case = cases.load_case(cases.bundled_folder() / "orientation_ft_shear_transient.toml")
result = scene.run(case, comm)
res = result.results
if comm.rank == 0:
    print(f"Newton: {res['newton_iterations']} iterations, |R| = {res['residual_norm']:.1e} 1/s")
    print(f"transient: steady at t = {res['transient_t_steady']:.1f} s, largest difference "
          f"from Newton {res['transient_max_difference']:.1e}")
    print(f"principal direction at {res['angle_in_plane']:.4f} rad from the flow axis")
    scene.history_figure(result.data["history"], out / "transient.png")
# the transient stops at |R| < 1e-8 γ̇; its distance to the root is of that order
assert res["converged"] and res["transient_max_difference"] < 1e-6

# %% [markdown]
# ## Nine flows in one Newton call
#
# Simple shear (SS), uniaxial (UA) and biaxial (BA) elongation, and shear combined with
# uniaxial (SUA), planar (PST) and biaxial (SBA) elongation at $\dot\gamma/\dot\varepsilon = 1$
# and 10 (spec 05 §1). The model, the closure and the solver work on stacks of tensors
# `(N, 3, 3)`: one call solves all flows, and one call integrates them in time.

# %%
model = fo.model("FT", fo.closure("IBOF"), C_I=0.01, aspect_ratio=6.0)
flows = [("SS", 1.0), ("UA", 1.0), ("BA", 1.0)] + [
    (kind, ratio) for kind in ("SUA", "PST", "SBA") for ratio in (1.0, 10.0)]
names = [kind if kind in ("SS", "UA", "BA") else f"{kind} {ratio:g}" for kind, ratio in flows]
L = np.array([kinematics.velocity_gradient(kind, 1.0, ratio) for kind, ratio in flows])
a0 = np.broadcast_to(np.eye(3) / 3, L.shape).copy()


def newton_and_transient():
    steady = fo.steady_state(model, L, a0).raise_on_failure()
    history = fo.integrate(model, L, a0, t_end=1e4, steady_tol=1e-10)
    return steady.a, steady.iterations, history.a[-1], history.t_steady


# numpy only: rank 0 computes, every rank receives the numbers
a_newton, iterations, a_transient, t_steady = comm.bcast(
    newton_and_transient() if comm.rank == 0 else None, root=0)
difference = np.abs(a_newton - a_transient).max(axis=(1, 2))
if comm.rank == 0:
    print(f"Newton iterations per flow: {dict(zip(names, iterations.tolist(), strict=True))}")
    print(f"transient steady after t = {t_steady:.0f} s; largest |a_Newton - a_transient| = "
          f"{difference.max():.1e} ({names[int(difference.argmax())]})")
assert difference.max() < 1e-7

# %%
if comm.rank == 0:
    fig = Figure(figsize=(8, 4), layout="constrained")
    ax = fig.subplots()
    x = np.arange(len(names))
    for k in range(3):
        ax.bar(x + (k - 1) * 0.27, a_newton[:, k, k], 0.27, label=f"$a_{{{k + 1}{k + 1}}}$ Newton")
        ax.plot(x + (k - 1) * 0.27, a_transient[:, k, k], "k.", ms=4)
    ax.plot([], [], "k.", label="long transient")
    ax.set_xticks(x, names, rotation=30)
    ax.set_ylim(0.0, 1.12)
    ax.set_ylabel("steady orientation tensor component")
    ax.set_title("Folgar–Tucker + IBOF, $C_I$ = 0.01, $r_e$ = 6")
    ax.legend(ncol=4, fontsize=8)
    fig.savefig(out / "flows.png", dpi=120)
