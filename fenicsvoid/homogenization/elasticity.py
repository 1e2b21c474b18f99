# SPDX-License-Identifier: MIT
"""Periodic-RVE elasticity: the six mechanical load cases and the thermal-expansion case.

Spec 04 §2.3–2.8. The displacement is split ``u = ε̂·x + ũ`` with ũ periodic
(:mod:`.periodic`), and ũ solves (§2.3, fluctuation form of eqs. 4.1–4.3)

    ∫_Ω C : (ε̂ + ε(ũ) − α ΔT) : ε(v) dΩ = 0   for all periodic v,

with ε̂ = ε·e_j (Voigt, engineering shear; eq. 4.4 symmetrised, E5) and ΔT = 0 in the six
mechanical cases, ε̂ = 0 and ΔT = 65 K in the expansion case (eqs. 4.22–4.25). The volume averages
``σ̂ = (1/|Ω|)∫σ dΩ`` and ``ε̂ = (1/|Ω|)∫ε dΩ`` (eq. 4.6) are taken over all cells including voids;
σ̂ is linear in ũ, so it is one dot product per component with a vector assembled once
(:class:`.periodic.LinearAverages`), not a volume integral per case. One matrix serves all seven
right-hand sides (§2.13).

Choices the spec leaves open:

* **Notation.** Forms use Mandel vectors (√2 on shears), so any anisotropic phase stiffness enters
  as a constant 6×6 matrix: σ_M = Σ_p χ_p M_p (ε_M(ũ) + ε̂_M − ΔT α_M,p), with χ_p the DG0 phase
  indicators and M_p = ``voigt_to_mandel(C_p)`` held in ``fem.Constant`` (one compiled kernel per
  number of phases, whatever the materials). Results are returned in Voigt.
* **Voids** are a soft phase (option A of §2.4: E_v = r E_m, ν_v = ν_m, α_v = α_m); the caller
  builds that phase (:func:`soft_void`). Averages divide by the full ``|Ω|``.
* **Solver.** LU (MUMPS) for small RVEs, else CG + GAMG with the six rigid-body modes as the
  near-null space (§7). **CG tolerance, one CG per case: rtol = 1e-6** (block CG: 1e-4, next
  item): the averaged stress is a linear
  functional of ũ, so its error falls like the energy-norm error, and the measured change of
  C_eff against rtol = 1e-12 (``scripts/bench_rve.py --rtol-study 16``, sphere c = 0.1, contrast
  90) is 9e-6 at rtol 1e-4 (14 iterations), 3.7e-8 at 1e-6 (21), 4.6e-10 at 1e-8 (29) and 3.7e-12
  at 1e-10 (36), relative to max|C|. The voxel discretisation error is O(h): +5.6 %, +3.5 %,
  +2.8 % in G at 16³, 24³, 32³ (against the dilute-sphere closed form; about +1.6 % at 64³,
  spec §7), so 1e-6 keeps the solver error five orders below it at 28 % fewer iterations than
  1e-8. At 24³ (same RVE, 2 ranks; largest change of the nine orthotropic entries, each
  against itself, and of α_eff): rtol 1e-6 → 5.8e-8, α 1.0e-7 (28 iterations); 3e-6 → 7.6e-8,
  3.2e-7 (26); 1e-5 → 2.5e-7, 1.7e-6 (24); 3e-5 → 1.1e-6, 6.5e-6 (21); 1e-4 → 7.7e-6, 1.9e-5
  (17.5). So rtol 1e-5 would still hold ``|ΔC_ij|/|C_ij| < 1e-6`` for 14 % fewer iterations.
  Tests that need "exact" use LU or rtol ≤ 1e-10 (spec V1).
* **Block CG over the seven right-hand sides** (default ``block=True``; :func:`.periodic.block_cg`):
  all seven loads are assembled first and solved together with the same GAMG preconditioner
  and the same per-case stopping test as the single-RHS CG (preconditioned residual ≤ rtol ×
  that of the load). The block Krylov space converges in 19–21 instead of 26–29 iterations
  (16³ … 64³, sphere c = 0.1), the matrix is read once per iteration for all columns
  (``MatMatMult``, 2.1× faster than seven ``MatMult`` at 48³), and the expansion load, which
  for two isotropic phases is a combination of the three normal loads (Levin, V4), is
  deflated at no cost. Measured CPU for the seven solves at rtol 1e-6, summed over 2 ranks:
  24³ 21.2 → 12.3 s, 48³ 91.7 → 60.1 s (−34 %); the whole elastic part at 64³ 294.6 → 228.4 s
  (−22 %, machine loaded 4×, 22–26 % steal); solutions agree with the per-case CG to ≈ rtol
  (max|Δũ|/max|ũ| ≤ 7e-6), C_eff to 9.6e-8 entrywise at 64³. **The block default is rtol
  1e-4**: the C_ij, α and κ errors of block CG are quadratic in the solver error
  (:func:`.periodic.block_cg`), so at 24³ (block, against rtol 1e-12) rtol 1e-4 changes C_ij
  by 2.0e-8 of itself, α by 4e-11, κ by 3.8e-9 (14 iterations), rtol 1e-6 by 3e-12 (19). On
  three-phase RVEs with soft voids (r = 1e-4) against LU: ≤ 3.3e-8 (C_ij), 4.6e-7 (α) at block
  1e-4, as accurate as per-case CG at 1e-6 (2.6e-7, 4.5e-7). **Accuracy held: |ΔC_ij| ≤ 1e-6
  |C_ij| and |Δα| ≤ 1e-6 |α|** from the solver, four orders below the O(h) voxel error.
  ``PCMatApply`` of GAMG (block grid transfers, smoothers still per column) measured no gain
  (48³: 63.9 s), so the preconditioner is applied per column.
  Block CG keeps about nine dense n×7 blocks (≈ 0.5 kB per dof; peak RSS per rank at 64³
  1976 MB, 1777 MB in an earlier run one case at a time).
* Strain magnitude ε = 0.25 and ΔT = 65 K as in the text (L1060, L1145); the problem is linear
  (E19), so they cancel in C_eff and α_eff.
"""

import math
import time
from dataclasses import dataclass, field

import numpy as np

from fenicsvoid.homogenization import tensors
from fenicsvoid.homogenization.periodic import (
    ConstrainedSystem,
    LinearAverages,
    choose_defaults,
    default_rtol,
    periodic_space,
    phase_volumes,
)
from fenicsvoid.homogenization.voxel_mesh import phase_indicators

__all__ = ["ElasticPhase", "MechanicalResult", "soft_void", "solve_mechanics",
           "rigid_body_modes", "STRAIN", "DELTA_T"]

STRAIN = 0.25
"""Applied macroscopic strain of each mechanical case (L1060)."""

DELTA_T = 65.0
"""Uniform temperature change of the expansion case, K (L1145)."""

_SQ2 = math.sqrt(2.0)
_MANDEL_SHEAR = np.array([1.0, 1.0, 1.0, _SQ2, _SQ2, _SQ2])


@dataclass(frozen=True)
class ElasticPhase:
    """Thermo-elastic properties of one phase.

    Attributes:
        stiffness: Voigt stiffness (6, 6), Pa (engineering shear).
        cte: thermal expansion tensor (3, 3), 1/K.
    """

    stiffness: np.ndarray
    cte: np.ndarray

    @classmethod
    def isotropic(cls, E, nu, alpha):
        """An isotropic phase from E (Pa), ν (-) and α (1/K)."""
        return cls(tensors.isotropic_stiffness(E, nu), alpha * np.eye(3))


def soft_void(matrix, ratio):
    """Option A void phase (§2.4): E_v = r·E_m, ν_v = ν_m, α_v = α_m, i.e. C_v = r·C_m.

    Args:
        matrix: the matrix :class:`ElasticPhase`.
        ratio: r, e.g. 1e-4 (§2.4 requires < 0.5 % change between 1e-4 and 1e-6).
    """
    return ElasticPhase(ratio * np.asarray(matrix.stiffness), np.asarray(matrix.cte))


@dataclass
class MechanicalResult:
    """Averaged fields of the seven elastic solves.

    Attributes:
        stress: Ψ (6, 6), column j = Voigt volume-averaged stress of case j, Pa.
        strain: Ξ (6, 6), column j = Voigt (engineering) averaged total strain of case j.
        thermal_stress: Voigt averaged stress of the expansion case (6,), Pa.
        thermal_strain: Voigt averaged total strain of the expansion case (6,) (zero).
        delta_T: ΔT of the expansion case, K.
        energy: ⟨σ:ε⟩ of the seven cases (6 mechanical, then expansion), Pa (Hill–Mandel,
            eqs. 4.5/4.31: equals ⟨σ⟩·⟨ε⟩ for periodic fluctuations).
        dofs: displacement dofs before constraints.
        slaves: slave dofs of the periodic constraint.
        method: "lu" or "cg".
        iterations: KSP iterations per solve (7,).
        times: wall times, s: "constraint", "assembly", "setup", "solves", "averages".
        fields: (name → Function) of the last solve, for figures, if kept.
    """

    stress: np.ndarray
    strain: np.ndarray
    thermal_stress: np.ndarray
    thermal_strain: np.ndarray
    delta_T: float
    energy: np.ndarray
    dofs: int
    slaves: int
    method: str
    iterations: list
    times: dict
    fields: dict = field(default_factory=dict)


def _eps_mandel(u):
    import ufl

    e = ufl.sym(ufl.grad(u))
    return ufl.as_vector([e[0, 0], e[1, 1], e[2, 2], _SQ2 * e[1, 2], _SQ2 * e[0, 2],
                          _SQ2 * e[0, 1]])


def rigid_body_modes(V, A):
    """The six rigid-body modes on the owned dofs of V, orthonormalised (GAMG near-null space).

    Built from the original space's owned dof coordinates (spec 04 §7); vectors are laid out
    like ``A`` (whose row map is the constrained space's: same owned dofs, more ghosts).

    Args:
        V: vector Lagrange space (block size 3).
        A: the assembled constrained matrix.

    Returns:
        list of 6 PETSc vectors.
    """
    n_owned = V.dofmap.index_map.size_local
    x = V.tabulate_dof_coordinates()[:n_owned]
    vecs = [A.createVecLeft() for _ in range(6)]
    arrays = [np.zeros((n_owned, 3)) for _ in range(6)]
    for k in range(3):
        arrays[k][:, k] = 1.0
    c = x - x.mean(axis=0) if n_owned else x
    arrays[3][:, 0], arrays[3][:, 1] = -c[:, 1], c[:, 0]
    arrays[4][:, 1], arrays[4][:, 2] = -c[:, 2], c[:, 1]
    arrays[5][:, 0], arrays[5][:, 2] = c[:, 2], -c[:, 0]
    for vec, arr in zip(vecs, arrays, strict=True):
        vec.setArray(arr.ravel())
    # modified Gram–Schmidt with global dot products
    for i, vi in enumerate(vecs):
        for vj in vecs[:i]:
            vi.axpy(-vi.dot(vj), vj)
        vi.scale(1.0 / vi.norm())
    for v in vecs:
        v.assemble()
    return vecs


def solve_mechanics(vm, phases, *, degree=1, method="auto", rtol=None, options=None,
                    strain=STRAIN, delta_T=DELTA_T, keep_fields=False, diagnostics=False,
                    block=True, scene="rve"):
    """The six mechanical load cases and the expansion case on a voxel RVE (§2.5, §2.8).

    Args:
        vm: :class:`fenicsvoid.homogenization.voxel_mesh.VoxelMesh`.
        phases: one :class:`ElasticPhase` per phase index (length ``vm.n_phases``).
        degree: Lagrange degree (1 = Q1 bricks as C3D8, or P1 on tetrahedra).
        method: "auto" (LU up to 12k dofs, else CG), "lu" or "cg".
        rtol: CG relative tolerance; None: 1e-4 with block CG, 1e-6 without (module
            docstring).
        options: PETSc options overriding the defaults (prefix ``fenicsvoid_<scene>_elastic_``).
        strain: ε of the mechanical cases (-).
        delta_T: ΔT of the expansion case, K.
        keep_fields: keep the fluctuation of the 11 case and its stress for figures.
        diagnostics: also integrate ⟨ε⟩ and ⟨σ:ε⟩ (V2 checks). Otherwise ⟨ε⟩ is the imposed
            ε̂, which periodicity makes exact (tested to 1e-10), and ``energy`` is NaN; this
            saves 7 of the 13 volume integrals per case.
        block: solve the seven right-hand sides together by block CG (CG only; module
            docstring); False solves them one after the other with the KSP.
        scene: scene name for the options prefix.

    Returns:
        :class:`MechanicalResult`.

    Raises:
        ValueError: wrong number of phases.
        fenicsvoid.solvers.SolverError: a solve that did not converge.
    """
    from mpi4py import MPI
    from petsc4py import PETSc

    import ufl
    from dolfinx import fem

    from fenicsvoid import compat

    if len(phases) != vm.n_phases:
        raise ValueError(f"phases: expected {vm.n_phases} phase properties, found {len(phases)}")
    domain = vm.mesh
    comm = domain.comm
    t0 = time.perf_counter()
    V = compat.function_space(domain, degree, shape=(3,))
    space = periodic_space(V, vm.lengths, vm.shape)
    t_constraint = time.perf_counter() - t0
    chi = phase_indicators(vm)
    # non-dimensional stiffness: the constrained matrix has unit diagonals on slave and pinned
    # rows, so O(1) physical entries keep LU accurate and AMG smoothers well scaled
    scale = max(float(np.max(np.diag(np.asarray(p.stiffness, float)))) for p in phases)
    M = [fem.Constant(domain, PETSc.ScalarType(1.0) * tensors.voigt_to_mandel(
        np.asarray(p.stiffness, float)) / scale) for p in phases]
    alpha = [fem.Constant(domain, PETSc.ScalarType(1.0) * tensors.tensor2_to_mandel(
        np.asarray(p.cte, float))) for p in phases]
    E_hat = fem.Constant(domain, np.zeros(6, dtype=PETSc.ScalarType))
    dT = fem.Constant(domain, PETSc.ScalarType(0.0))
    u_t, v = ufl.TrialFunction(V), ufl.TestFunction(V)
    dx = ufl.dx(domain)
    a = sum(c * ufl.inner(ufl.dot(Mp, _eps_mandel(u_t)), _eps_mandel(v)) * dx
            for c, Mp in zip(chi, M, strict=True))
    L = -sum(c * ufl.inner(ufl.dot(Mp, E_hat - dT * ap), _eps_mandel(v)) * dx
             for c, Mp, ap in zip(chi, M, alpha, strict=True))
    probe = _probe_system(space, a, L, method, default_rtol(rtol, block), options, scene)
    system = probe
    u = fem.Function(space.mpc.function_space)
    total = _eps_mandel(u) + E_hat
    sigma = sum(c * ufl.dot(Mp, total - dT * ap) for c, Mp, ap in zip(chi, M, alpha, strict=True))
    volume = vm.volume
    t1 = time.perf_counter()
    # ⟨σ⟩ = (1/|Ω|)(Σ_p M_p ∫χ_p ε(ũ) + Σ_p |Ω_p| M_p (ε̂ − ΔT α_p)): one vector per component
    sig_lin = LinearAverages(V, [sum(c * ufl.dot(Mp, _eps_mandel(v))[i]
                                     for c, Mp in zip(chi, M, strict=True)) * dx
                                 for i in range(6)])
    vol_p = phase_volumes(chi, comm)
    t_avg_setup = time.perf_counter() - t1

    def stress_average(fluct):
        const = sum(w * (Mp.value @ (E_hat.value - float(dT.value) * ap.value))
                    for w, Mp, ap in zip(vol_p, M, alpha, strict=True))
        return (sig_lin(fluct) + const) / volume

    eps_forms = [fem.form(total[i] * dx) for i in range(6)]
    # σ:ε with the mechanical strain ε − αΔT would not be Hill–Mandel's; use the total strain
    energy_form = [fem.form(ufl.inner(sigma, total) * dx)]

    def average(forms):
        local = np.array([fem.assemble_scalar(f) for f in forms])
        return comm.allreduce(local, op=MPI.SUM) / volume

    stress, strain_avg, energy = np.zeros((6, 6)), np.zeros((6, 6)), np.zeros(7)
    t_avg = t_avg_setup
    fields = {}
    cases = [(strain * np.eye(6)[j], 0.0) for j in range(6)] + [(np.zeros(6), delta_T)]
    th_stress = th_strain = None

    def set_case(j):
        e_voigt, d_t = cases[j]
        E_hat.value[:] = e_voigt / _MANDEL_SHEAR  # engineering Voigt → Mandel
        dT.value = d_t

    solutions = [u] + [fem.Function(space.mpc.function_space) for _ in cases[1:]]
    system.solve_all([lambda j=j: set_case(j) for j in range(len(cases))], solutions,
                     block=block)
    for j, sol in enumerate(solutions):
        set_case(j)
        t1 = time.perf_counter()
        if sol is not u:  # the forms above are compiled with u
            u.x.array[:] = sol.x.array
        s_m = stress_average(u)
        if diagnostics:
            e_m = average(eps_forms)
            energy[j] = scale * average(energy_form)[0]
        else:
            e_m = E_hat.value.copy()
            energy[j] = np.nan
        t_avg += time.perf_counter() - t1
        s_v, e_v = scale * s_m / _MANDEL_SHEAR, e_m * _MANDEL_SHEAR
        if j < 6:
            stress[:, j], strain_avg[:, j] = s_v, e_v
        else:
            th_stress, th_strain = s_v, e_v
        if keep_fields and j == 0:
            fields["fluctuation_11"] = u.copy()
            fields["von_mises_11"] = _von_mises(vm, chi, M, alpha, E_hat, dT, u)
            fields["von_mises_11"].x.array[:] *= scale
    times = {"constraint": _max(comm, t_constraint), "assembly": system.assembly_time,
             "setup": system.setup_time, "solves": float(sum(system.solve_times)),
             "averages": _max(comm, t_avg)}
    result = MechanicalResult(stress, strain_avg, th_stress, th_strain, float(delta_T), energy,
                              system.dofs, space.slaves, system.method, list(system.iterations),
                              times, fields)
    system.destroy()
    return result


def _probe_system(space, a, L, method, rtol, options, scene):
    """Build the :class:`ConstrainedSystem` with the chosen solver (and GAMG's near-null space)."""
    from fenicsvoid import solvers

    dofs = space.V.dofmap.index_map.size_global * 3
    chosen, defaults = choose_defaults(method, dofs, rtol, elasticity=True)
    modes = (lambda A: rigid_body_modes(space.V, A)) if chosen == "cg" else None
    system = ConstrainedSystem(space, a, L, options_prefix=solvers.prefix(scene, "elastic"),
                               defaults=defaults, options=options, near_nullspace=modes)
    system.method = chosen
    return system


def _von_mises(vm, chi, M, alpha, E_hat, dT, u):
    """Cell-averaged (DG0) von Mises stress of the current solve, Pa, for the slice figure."""
    import ufl
    from dolfinx import fem

    from fenicsvoid import compat

    Q = compat.function_space(vm.mesh, 0, family="DG")
    total = _eps_mandel(u) + E_hat
    s = sum(c * ufl.dot(Mp, total - dT * ap) for c, Mp, ap in zip(chi, M, alpha, strict=True))
    s11, s22, s33 = s[0], s[1], s[2]
    s23, s13, s12 = s[3] / _SQ2, s[4] / _SQ2, s[5] / _SQ2
    vm_expr = ufl.sqrt(0.5 * ((s11 - s22) ** 2 + (s22 - s33) ** 2 + (s33 - s11) ** 2)
                       + 3.0 * (s23 ** 2 + s13 ** 2 + s12 ** 2))
    w = ufl.TestFunction(Q)
    cell_vol = fem.assemble_vector(fem.form(w * ufl.dx(vm.mesh))).array
    integral = fem.assemble_vector(fem.form(vm_expr * w * ufl.dx(vm.mesh))).array
    out = fem.Function(Q)
    n = min(len(integral), len(out.x.array))
    out.x.array[:n] = np.divide(integral[:n], cell_vol[:n], out=np.zeros(n),
                                where=cell_vol[:n] > 0)
    out.x.scatter_forward()
    return out


def _max(comm, value):
    from mpi4py import MPI

    return comm.allreduce(value, op=MPI.MAX)
