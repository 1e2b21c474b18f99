# SPDX-License-Identifier: MIT
"""Fibre-orientation tensors: closures, evolution models and the exact-Jacobian Newton solver.

Spec 06 (steady-state orientation tensor by Newton–Raphson). Modules:

* ``closures`` — closure approximations ``A4(a)`` with exact directional derivatives ``dA4[E]``
  (spec §3–§5), and the closure registry;
* ``eigen`` — sorted eigen-decomposition of ``a`` and its exact derivatives (spec §4, App. C.1);
* ``models`` — orientation models ``F(a) = Da/Dt`` and their directional derivatives (spec §2);
* ``newton`` — batched Newton–Raphson for the steady state ``F(a) = 0`` (spec §6);
* ``reduced`` — the fast residual and exact Jacobian of Jeffery/FT/SRF and RSC in the Newton
  unknowns (flow part built once per point, closure only contracted: ``Closure.contract``);
* ``transient`` — time integration of the same models, the reference for Newton (spec §7);
* ``interaction`` — fibre-interaction coefficient and preferred-angle relations (spec §8, Ch. 7);
* ``scene`` — the ``scene = "orientation"`` driver.

Tensors are numpy arrays ``(..., 3, 3)`` (or ``(..., 2, 2)`` for planar closures) that broadcast
over leading axes.
"""
