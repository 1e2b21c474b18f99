# SPDX-License-Identifier: MIT
"""Periodic-RVE steady heat conduction: the three mean-gradient cases (spec 04 §2.9).

T = Ĝ·x + T̃ with T̃ periodic (:mod:`.periodic`), and (§2.3, eq. 4.28 in fluctuation form)

    ∫_Ω κ (Ĝ + ∇T̃) · ∇w dΩ = 0   for all periodic w.

Case k imposes Ĝ = т e_k (eq. 4.26). The heat flux q = −κ∇T (eq. 4.29) and the gradient are
volume-averaged over all cells (eq. 4.32; ⟨q⟩ is linear in T̃: one dot product per component
with a vector assembled once, :class:`.periodic.LinearAverages`); κ̂ = −Q̂ Ĝ⁻¹ (eq. 4.35) is
formed by the caller (:mod:`.effective`), from the columns returned here.

Choices the spec leaves open:

* Each phase's conductivity is a constant 3×3 tensor (``fem.Constant``; isotropic κ I in the
  text). Voids are a soft phase κ_v = r κ_m (option A of §2.4).
* Solver: LU for small RVEs, else CG + GAMG (BoomerAMG is not in every PETSc build; GAMG is);
  conductivities are scaled by the largest phase value so the unit diagonals of slave/pinned
  rows match the physical entries. The CG tolerance follows :mod:`.elasticity` (one CG per
  case, rtol 1e-6: κ_eff changes by 3e-14 against rtol 1e-12 at 16³; block CG, rtol 1e-4:
  3.8e-9 at 24³, 7e-10 on a 12³ three-phase RVE against LU).
* Gradient magnitude т = 100 K/m (L1161); the problem is linear (E20).
"""

import time
from dataclasses import dataclass

import numpy as np

from fenicsvoid.homogenization.periodic import (
    ConstrainedSystem,
    LinearAverages,
    choose_defaults,
    default_rtol,
    periodic_space,
    phase_volumes,
)
from fenicsvoid.homogenization.voxel_mesh import phase_indicators

__all__ = ["ConductionResult", "solve_conduction", "GRADIENT"]

GRADIENT = 100.0
"""Imposed mean temperature gradient magnitude т, K per length unit (L1161)."""


@dataclass
class ConductionResult:
    """Averaged fields of the three conduction solves.

    Attributes:
        flux: Q̂ (3, 3), column k = averaged heat flux of case k, W/m² per (K/m) of т.
        gradient: (3, 3), column k = averaged temperature gradient of case k, K/m.
        energy: ⟨q·∇T⟩ of the three cases (Hill–Mandel: equals ⟨q⟩·⟨∇T⟩).
        dofs: temperature dofs before constraints.
        slaves: slave dofs of the periodic constraint.
        method: "lu" or "cg".
        iterations: KSP iterations per solve (3,).
        times: wall times, s: "constraint", "assembly", "setup", "solves", "averages".
    """

    flux: np.ndarray
    gradient: np.ndarray
    energy: np.ndarray
    dofs: int
    slaves: int
    method: str
    iterations: list
    times: dict


def solve_conduction(vm, conductivities, *, degree=1, method="auto", rtol=None, options=None,
                     gradient=GRADIENT, diagnostics=False, block=True, scene="rve"):
    """The three mean-gradient cases on a voxel RVE (§2.9).

    Args:
        vm: :class:`fenicsvoid.homogenization.voxel_mesh.VoxelMesh`.
        conductivities: one (3, 3) tensor (or scalar) per phase index, W/m/K.
        degree: Lagrange degree.
        method: "auto" (LU up to 12k dofs), "lu" or "cg".
        rtol: CG relative tolerance; None: 1e-4 with block CG, 1e-6 without.
        options: PETSc options (prefix ``fenicsvoid_<scene>_conduction_``).
        gradient: т, K/m.
        diagnostics: also integrate ⟨∇T⟩ and ⟨q·∇T⟩ (V2); otherwise ⟨∇T⟩ is the imposed Ĝ
            (exact by periodicity) and ``energy`` is NaN.
        block: solve the three cases together by block CG (CG only,
            :func:`.periodic.block_cg`); False solves them one after the other.
        scene: scene name for the options prefix.

    Returns:
        :class:`ConductionResult`.

    Raises:
        ValueError: wrong number of phases.
        fenicsvoid.solvers.SolverError: a solve that did not converge.
    """
    from mpi4py import MPI
    from petsc4py import PETSc

    import ufl
    from dolfinx import fem

    from fenicsvoid import compat, solvers

    if len(conductivities) != vm.n_phases:
        raise ValueError(f"conductivities: expected {vm.n_phases} values, found "
                         f"{len(conductivities)}")
    kappas = [np.asarray(k, float) * np.eye(3) if np.ndim(k) == 0 else np.asarray(k, float)
              for k in conductivities]
    scale = max(float(np.max(np.diag(k))) for k in kappas)
    domain, comm = vm.mesh, vm.mesh.comm
    t0 = time.perf_counter()
    V = compat.function_space(domain, degree)
    space = periodic_space(V, vm.lengths, vm.shape)
    t_constraint = time.perf_counter() - t0
    chi = phase_indicators(vm)
    K = [fem.Constant(domain, PETSc.ScalarType(1.0) * k / scale) for k in kappas]
    G = fem.Constant(domain, np.zeros(3, dtype=PETSc.ScalarType))
    T, w = ufl.TrialFunction(V), ufl.TestFunction(V)
    dx = ufl.dx(domain)
    a = sum(c * ufl.inner(ufl.dot(Kp, ufl.grad(T)), ufl.grad(w)) * dx
            for c, Kp in zip(chi, K, strict=True))
    L = -sum(c * ufl.inner(ufl.dot(Kp, G), ufl.grad(w)) * dx for c, Kp in zip(chi, K, strict=True))
    dofs = V.dofmap.index_map.size_global
    chosen, defaults = choose_defaults(method, dofs, default_rtol(rtol, block),
                                       elasticity=False)
    system = ConstrainedSystem(space, a, L, options_prefix=solvers.prefix(scene, "conduction"),
                               defaults=defaults, options=options)
    Th = fem.Function(space.mpc.function_space)
    grad_total = ufl.grad(Th) + G
    q = -sum(c * ufl.dot(Kp, grad_total) for c, Kp in zip(chi, K, strict=True))
    t1 = time.perf_counter()
    # ⟨q⟩ = −(1/|Ω|)(Σ_p K_p ∫χ_p ∇T̃ + Σ_p |Ω_p| K_p Ĝ): one assembled vector per component
    q_lin = LinearAverages(V, [-sum(c * ufl.dot(Kp, ufl.grad(w))[i]
                                    for c, Kp in zip(chi, K, strict=True)) * dx
                               for i in range(3)])
    vol_p = phase_volumes(chi, comm)
    t_avg_setup = time.perf_counter() - t1

    def flux_average(fluct):
        const = -sum(v_p * (Kp.value @ G.value) for v_p, Kp in zip(vol_p, K, strict=True))
        return (q_lin(fluct) + const) / vm.volume

    g_forms = [fem.form(grad_total[i] * dx) for i in range(3)]
    e_form = [fem.form(ufl.inner(q, grad_total) * dx)]

    def average(forms):
        local = np.array([fem.assemble_scalar(f) for f in forms])
        return comm.allreduce(local, op=MPI.SUM) / vm.volume

    flux, grad, energy = np.zeros((3, 3)), np.zeros((3, 3)), np.zeros(3)
    t_avg = t_avg_setup

    def set_case(k):
        G.value[:] = gradient * np.eye(3)[k]

    solutions = [Th] + [fem.Function(space.mpc.function_space) for _ in range(2)]
    system.solve_all([lambda k=k: set_case(k) for k in range(3)], solutions, block=block)
    for k, sol in enumerate(solutions):
        set_case(k)
        t1 = time.perf_counter()
        if sol is not Th:  # the forms above are compiled with Th
            Th.x.array[:] = sol.x.array
        flux[:, k] = scale * flux_average(Th)
        if diagnostics:
            grad[:, k] = average(g_forms)
            energy[k] = scale * average(e_form)[0]
        else:
            grad[:, k] = G.value
            energy[k] = np.nan
        t_avg += time.perf_counter() - t1
    times = {"constraint": comm.allreduce(t_constraint, op=MPI.MAX),
             "assembly": system.assembly_time, "setup": system.setup_time,
             "solves": float(sum(system.solve_times)),
             "averages": comm.allreduce(t_avg, op=MPI.MAX)}
    result = ConductionResult(flux, grad, energy, system.dofs, space.slaves, chosen,
                              list(system.iterations), times)
    system.destroy()
    return result
