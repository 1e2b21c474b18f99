# SPDX-License-Identifier: MIT
"""The flows the fibre scene can run, from its ``[flow]`` table (spec 05 §1, §9).

Plain numpy on the case table, without dolfinx, so that the case check (``fenicsvoid check``,
before any computation) and the scene (as a second line of defence) apply the same rules with
the same message.

Choices the spec leaves open (recorded here):

* The FEA sees the deviatoric L (spec 05 §1: ∮u·n = tr(L)·Vol otherwise). For the named types
  it is formed from the extension pattern (:func:`fenicsvoid.kinematics.velocity_gradient` with
  ``deviatoric=True``), so TA is exactly 0 and STA exactly SS; a custom L is trace-free to
  1e-10 already and loses that residue. γ̇_c = sqrt(2Γ:Γ) is that of the full L (Table 5.3).
* A rigid rotation (Γ = 0) has no γ̇_c, the scene's unit of time and stress: refused.
* The 2D ellipse lies in the (X2, X3) plane of the flow (the mesh's (y1, y2)). A flow with a
  component along X1 (``L1j`` or ``Lj1`` ≠ 0 in the deviatoric L, beyond 1e-10·max|L_ij|:
  :func:`fenicsvoid.kinematics.is_planar`) pushes fluid through that plane, which a planar
  model cannot carry: refused, rather than replaced by its in-plane deviator (spec 05 §9 notes
  that this keeps φ̇ but not the pressure). Of the named types SS, STA (its deviator is SS) and
  TA (0) are planar; SUA, UA, BA, PST and SBA have ε̇1 ≠ 0. The in-plane deviator can still be
  given as a custom L on purpose.
"""

import numpy as np

from fenicsvoid import kinematics

__all__ = ["check_flow", "flow_gradients"]


def flow_gradients(flow):
    """The full and the deviatoric velocity gradient of a ``[flow]`` table (spec 05 §1).

    Args:
        flow: the ``[flow]`` table (:class:`fenicsvoid.case_tables.FlowTable`).

    Returns:
        ``(L_full, L_dev)``, each (3, 3), 1/s. For the named types the deviator is exact
        (TA is 0, STA is SS).
    """
    L_full = np.array(flow.velocity_gradient, dtype=float)
    if flow.type == "custom":
        return L_full, kinematics.deviatoric(L_full)
    return L_full, kinematics.velocity_gradient(flow.type, flow.shear_rate,
                                                flow.shear_to_extension, deviatoric=True)


def _components(L, pairs):
    return ", ".join(f"L{i + 1}{j + 1} = {L[i, j]:.6g}" for i, j in pairs)


def check_flow(flow, dim):
    """Refuse a flow the fibre scene cannot run (module docstring); return its gradients.

    Args:
        flow: the ``[flow]`` table (:class:`fenicsvoid.case_tables.FlowTable`).
        dim: 2 (ellipse in the (X2, X3) plane) or 3 (spheroid).

    Returns:
        ``(L_full, L_dev)`` as :func:`flow_gradients`.

    Raises:
        ValueError: ``"[flow] type: expected ..., found ..."`` (or ``[flow] L`` for a custom
            L): a rigid rotation (Γ = 0, no γ̇_c), or in 2D a flow with X1 components.
    """
    L_full, L_dev = flow_gradients(flow)
    key = "[flow] L" if flow.type == "custom" else "[flow] type"
    given = "custom L" if flow.type == "custom" else f"type = '{flow.type}'"
    if not kinematics.scalar_rate(L_full) > 0:
        raise ValueError(f"{key}: expected a flow with a rate of strain (the fibre scene scales "
                         "time and stress by gamma_c = sqrt(2 Gamma:Gamma); a rigid rotation "
                         f"turns the particle with the fluid), found {given} with Gamma = 0")
    if dim == 2 and not kinematics.is_planar(L_dev):
        tol = kinematics.PLANAR_TOLERANCE * np.abs(L_dev).max()
        pairs = sorted({(i, j) for i in range(3) for j in range(3)
                        if (i == 0 or j == 0) and abs(L_dev[i, j]) > tol})
        raise ValueError(f"{key}: expected a flow in the (X2, X3) plane of the 2D ellipse "
                         "(L1j = Lj1 = 0: the named types SS, STA and TA, or a custom L "
                         "without X1 components) or [particle] shape = 'spheroid' for a 3D "
                         f"flow, found {given} with {_components(L_dev, pairs)} 1/s")
    return L_full, L_dev
