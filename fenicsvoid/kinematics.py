# SPDX-License-Identifier: MIT
"""Flow kinematics and particle frames: the one convention used everywhere (spec 05 §1).

Conventions (normative):

* ``L_ij = ∂v_i/∂x_j`` (5.8); ``Γ = ½(L + Lᵀ)`` (rate of strain), ``Ξ = ½(L − Lᵀ)`` (vorticity
  tensor); half-vorticity vector ``½ curl v = ½(L32 − L23, L13 − L31, L21 − L12)``.
* Rate magnitudes ``γ̇_c = sqrt(2 Γ:Γ)`` and ``ω_c = sqrt(2 Ξ:Ξ)`` (the second with the transpose
  so that it is real).
* Homogeneous flows (spec 05 §1): shear is ``v3 = γ̇ X2`` (``L32 = γ̇``): vorticity axis X1,
  gradient axis X2, flow axis X3. The extension rates sit on the diagonal. This is the
  *dissertation frame*, in which everything is computed; the *field frame* of fiberoripy and most
  of the literature (``v1 = γ̇ x2``) is one rotation away (:data:`FRAMES`, :func:`to_frame`).
* Frames: ``X = Z x`` with ``Z = R1(φ) R3(θ) R1(ψ)`` (active rotations about axes 1, 3, 1), which
  is (5.10)–(5.11). The particle axis is local x1, so ``p = Z e1 = (cos θ, sin θ cos φ,
  sin θ sin φ)``. Local velocity gradient ``L_loc = Zᵀ L Z`` (5.9).
* Planar (2D) problems live in the (X2, X3) plane of this convention, so the in-plane angle is φ,
  measured from the gradient axis X2 towards the flow axis X3.

Choices the spec leaves open:

* For the flow types without shear (UA, BA, TA) the extension rate is still
  ``ε̇ = shear_rate / shear_to_extension``: ``shear_rate`` is the reference rate of the case.
* TA and STA are not trace-free. :func:`velocity_gradient` returns the full L; the physics uses
  its deviatoric part (spec 05 §1: the dissertation's code subtracts tr/3), while the normalising
  rate ``γ̇_c`` of the pressure uses the full Γ. ``velocity_gradient(..., deviatoric=True)``
  removes the trace from the extension pattern before scaling it, so that TA is exactly 0 and
  STA exactly SS (``deviatoric(L)`` leaves a rounding residue of ε̇·2⁻⁵³ for some ε̇).
* A flow is planar (:func:`is_planar`) when it lies in the (X2, X3) plane of the 2D models:
  ``v1 = 0`` and v independent of X1, i.e. the X1 row and column of L vanish. Of the named
  flows only SS is, and STA and TA once made deviatoric (SS and rest); SUA, UA, BA, PST and SBA
  have ε̇1 ≠ 0 (flow into or out of the plane).
"""

import numpy as np

FRAMES = ("dissertation", "field")
"""The frames a case (``[flow] frame``) or a caller gives flows and tensors in.

* ``"dissertation"``: the frame of spec 05 §1, in which everything is computed: simple shear
  ``v3 = γ̇ X2`` (flow axis X3, gradient axis X2, vorticity axis X1).
* ``"field"``: the frame of fiberoripy and most of the literature: ``v1 = γ̇ x2`` (flow axis x1,
  gradient axis x2, vorticity axis x3).

A field-frame point is ``x = R X`` with the proper rotation :data:`FIELD_ROTATION`
(``x1 = X3``, ``x2 = X2``, ``x3 = −X1``): tensors map as ``T_x = R T_X Rᵀ``
(:func:`to_frame`, :func:`from_frame`), and the shear ``L32 = γ̇`` becomes ``L12 = γ̇``. Every
named flow keeps its meaning (flow, gradient and vorticity axes); Euler angles (φ, θ, ψ) are
always those of spec 05 §1 in the dissertation frame.
"""

FIELD_ROTATION = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])
"""R with ``x = R X``: dissertation frame X → field frame x (:data:`FRAMES`); det R = 1."""


def _frame_rotation(frame):
    if frame == "dissertation":
        return np.eye(3)
    if frame == "field":
        return FIELD_ROTATION
    raise ValueError(f"frame: expected one of {', '.join(FRAMES)}, found {frame!r}")


def rotate(R, values, *, order=2):
    """Vectors (…, 3), tensors (…, 3, 3) or (…, 3, 3, 3, 3) in the frame ``x = R X``.

    Args:
        R: (3, 3) orthogonal matrix.
        values: the array in the old frame.
        order: tensor order, 1, 2 or 4.

    Returns:
        ``R v``, ``R T Rᵀ`` or the order-4 analogue.
    """
    v = np.asarray(values, dtype=float)
    if order == 1:
        return np.einsum("ki,...i->...k", R, v)
    if order == 2:
        return np.einsum("ki,lj,...ij->...kl", R, R, v)
    if order == 4:
        return np.einsum("ai,bj,ck,dl,...ijkl->...abcd", R, R, R, R, v)
    raise ValueError(f"order: expected 1, 2 or 4, found {order!r}")


def to_frame(values, frame, *, order=2):
    """Vectors (…, 3) or tensors (…, 3, 3) of the dissertation frame, in ``frame`` (exact).

    Args:
        values: array (…, 3) with ``order=1``, or (…, 3, 3) with ``order=2``.
        frame: one of :data:`FRAMES`.
        order: 1 (vectors) or 2 (second-order tensors).

    Returns:
        The array in ``frame``: ``R v`` or ``R T Rᵀ`` (entries permuted and signed, no
        rounding).
    """
    return rotate(_frame_rotation(frame), values, order=order)


def from_frame(values, frame, *, order=2):
    """Inverse of :func:`to_frame`: values given in ``frame``, in the dissertation frame."""
    return rotate(_frame_rotation(frame).T, values, order=order)


FLOW_TYPES = ("SS", "SUA", "UA", "BA", "PST", "SBA", "TA", "STA")
"""The homogeneous flow types of spec 05 §1 (L2133–2151)."""

# (diagonal extension pattern in units of ε̇, has shear)
_FLOW_TABLE = {
    "SS": ((0.0, 0.0, 0.0), True),
    "SUA": ((-1.0, -1.0, 2.0), True),
    "UA": ((-1.0, -1.0, 2.0), False),
    "BA": ((-2.0, 1.0, 1.0), False),
    "PST": ((-1.0, 0.0, 1.0), True),
    "SBA": ((-2.0, 1.0, 1.0), True),
    "TA": ((1.0, 1.0, 1.0), False),
    "STA": ((1.0, 1.0, 1.0), True),
}


def velocity_gradient(flow_type, shear_rate=1.0, shear_to_extension=1.0, *, deviatoric=False,
                      frame="dissertation"):
    """Velocity gradient of one of the homogeneous flows of spec 05 §1.

    Shear is ``L32 = γ̇`` (5.70); the diagonal is ``(ε̇1, ε̇2, ε̇3)`` in units of
    ``ε̇ = γ̇ / (γ̇/ε̇)``, e.g. SUA = shear + (−ε̇, −ε̇, 2ε̇).

    Args:
        flow_type: one of :data:`FLOW_TYPES` (case-insensitive).
        shear_rate: γ̇ (1/s), > 0.
        shear_to_extension: the ratio γ̇/ε̇ (dimensionless), > 0.
        deviatoric: remove the mean of the extension pattern before scaling it: exact for the
            integer patterns (TA → 0, STA → SS), unlike :func:`deviatoric` of the full L.
        frame: the frame of the returned L (:data:`FRAMES`): ``"field"`` gives simple shear
            as ``L12 = γ̇`` (v1 = γ̇ x2) and the extension along the flow axis x1.

    Returns:
        L, shape (3, 3), 1/s. Not deviatoric for TA and STA unless ``deviatoric``.

    Raises:
        ValueError: unknown flow type or non-positive rates.
    """
    key = str(flow_type).upper()
    if key not in _FLOW_TABLE:
        raise ValueError(f"flow type: expected one of {', '.join(FLOW_TYPES)}, found {flow_type!r}")
    if not shear_rate > 0:
        raise ValueError(f"shear_rate: expected a positive rate (1/s), found {shear_rate!r}")
    if not shear_to_extension > 0:
        raise ValueError(
            f"shear_to_extension: expected a positive ratio, found {shear_to_extension!r}"
        )
    pattern, sheared = _FLOW_TABLE[key]
    extension_rate = shear_rate / shear_to_extension
    pattern = np.asarray(pattern)
    if deviatoric:
        pattern = pattern - pattern.mean()
    L = np.diag(pattern * extension_rate)
    if sheared:
        L[2, 1] = shear_rate
    return L if frame == "dissertation" else to_frame(L, frame)


def rate_of_strain(L):
    """Rate-of-strain tensor ``Γ = ½(L + Lᵀ)`` (spec 05 §1), shape (..., 3, 3)."""
    L = np.asarray(L, dtype=float)
    return 0.5 * (L + np.swapaxes(L, -1, -2))


def vorticity(L):
    """Vorticity tensor ``Ξ = ½(L − Lᵀ)`` (spec 05 §1), shape (..., 3, 3)."""
    L = np.asarray(L, dtype=float)
    return 0.5 * (L - np.swapaxes(L, -1, -2))


def half_vorticity_vector(L):
    """Half-vorticity vector ``½ curl v = ½(L32 − L23, L13 − L31, L21 − L12)``, shape (..., 3).

    It is the angular velocity of a sphere (and of the fluid) in the flow; 1/s.
    """
    L = np.asarray(L, dtype=float)
    return 0.5 * np.stack(
        [L[..., 2, 1] - L[..., 1, 2], L[..., 0, 2] - L[..., 2, 0], L[..., 1, 0] - L[..., 0, 1]],
        axis=-1,
    )


def deviatoric(L):
    """Trace-free part ``L − (tr L / d) I`` of a (..., d, d) velocity gradient."""
    L = np.asarray(L, dtype=float)
    d = L.shape[-1]
    return L - np.trace(L, axis1=-2, axis2=-1)[..., None, None] / d * np.eye(d)


PLANAR_TOLERANCE = 1e-10
"""Relative size (to ``max |L_ij|``) below which an X1 component of L counts as zero (as the trace
tolerance of a custom L in the case files)."""


def is_planar(L, *, rtol=PLANAR_TOLERANCE):
    """True where a flow lies in the (X2, X3) plane of the 2D models (spec 05 §9).

    Planar means ``v1 = 0`` and v independent of X1: the X1 row and column of L vanish,
    ``L1j = Lj1 = 0``. Pass the deviatoric L (TA and STA are planar only once made trace-free);
    a trace-free planar L then has a trace-free (X2, X3) block, so a 2D model sees the whole flow
    (:func:`in_plane_gradient` changes nothing but rounding).

    Args:
        L: velocity gradient, shape (..., 3, 3), 1/s.
        rtol: components up to ``rtol·max|L_ij|`` count as zero; L = 0 is planar.

    Returns:
        bool array, shape (...).
    """
    L = np.asarray(L, dtype=float)
    scale = np.abs(L).max(axis=(-2, -1))
    off = np.maximum(np.abs(L[..., 0, :]).max(axis=-1), np.abs(L[..., :, 0]).max(axis=-1))
    return off <= rtol * scale


def scalar_rate(L):
    """Scalar strain rate ``γ̇_c = sqrt(2 Γ:Γ)`` of a (..., d, d) gradient (1/s)."""
    G = rate_of_strain(L)
    return np.sqrt(2.0 * np.einsum("...ij,...ij->...", G, G))


def vorticity_rate(L):
    """Vorticity magnitude ``ω_c = sqrt(2 Ξ:Ξᵀ)`` of a (..., d, d) gradient (1/s)."""
    W = vorticity(L)
    return np.sqrt(2.0 * np.einsum("...ij,...ij->...", W, W))


def flow_type_number(L):
    """Flow-type number ``ν̄ = (γ̇_c − ω_c)/(γ̇_c + ω_c)`` (B.16).

    ν̄ = 1 for pure extension, 0 for simple shear, −1 for solid rotation. Table 5.1 uses the
    full Γ (not the deviator) for STA; pass the full L to reproduce it.

    Args:
        L: velocity gradient, shape (..., 3, 3), 1/s.

    Returns:
        ν̄, shape (...); dimensionless.

    Raises:
        ValueError: if L = 0 somewhere (ν̄ undefined).
    """
    g, w = scalar_rate(L), vorticity_rate(L)
    if np.any(g + w == 0.0):
        raise ValueError("L: the flow-type number is undefined for a flow at rest (L = 0)")
    return (g - w) / (g + w)


def principal_directions(L):
    """Principal strain-rate directions: eigenvalues and eigenvectors of Γ (B.5).

    Args:
        L: velocity gradient, shape (..., 3, 3), 1/s.

    Returns:
        ``(rates, directions)``: eigenvalues (..., 3) in ascending order (1/s) and unit
        eigenvectors as columns (..., 3, 3). The last column is the stretching direction, where
        the orbital tip-pressure minimum occurs (L2830, B.28).
    """
    return np.linalg.eigh(rate_of_strain(L))


def _axis_rotation(angle, axis):
    """Active rotation by ``angle`` (rad, shape (...)) about coordinate ``axis`` (0 or 2)."""
    angle = np.asarray(angle, dtype=float)
    c, s = np.cos(angle), np.sin(angle)
    R = np.zeros(angle.shape + (3, 3))
    i, j = (1, 2) if axis == 0 else (0, 1)
    R[..., axis, axis] = 1.0
    R[..., i, i] = c
    R[..., j, j] = c
    R[..., i, j] = -s
    R[..., j, i] = s
    return R


def rotation_matrix(phi, theta, psi=0.0):
    """Rotation ``Z = R1(φ) R3(θ) R1(ψ)`` from particle-local to global axes (5.10)–(5.11).

    Args:
        phi: first rotation, about X1 (rad), shape broadcastable with the others.
        theta: second rotation, about the rotated x3 (rad).
        psi: third rotation, about the particle axis x1 (rad).

    Returns:
        Z, shape (..., 3, 3), with ``X = Z x`` and particle axis ``p = Z e1``.
    """
    phi, theta, psi = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in (phi, theta, psi)))
    return _axis_rotation(phi, 0) @ _axis_rotation(theta, 2) @ _axis_rotation(psi, 0)


def direction(phi, theta):
    """Particle axis ``p = Z e1 = (cos θ, sin θ cos φ, sin θ sin φ)`` (spec 05 §1), (..., 3)."""
    phi, theta = np.broadcast_arrays(np.asarray(phi, float), np.asarray(theta, float))
    st = np.sin(theta)
    return np.stack([np.cos(theta), st * np.cos(phi), st * np.sin(phi)], axis=-1)


def angles_from_direction(p):
    """Euler angles (φ, θ) of a particle axis p, with θ ∈ [0, π] and φ ∈ (−π, π].

    ``φ = atan2(p3, p2)``, ``θ = acos p1`` (spec 05 §2.1). At p = ±e1 (gimbal lock) φ = 0.

    Args:
        p: axis, shape (..., 3); normalised here.

    Returns:
        ``(phi, theta)``, each shape (...), rad.

    Raises:
        ValueError: if p has zero length or is not finite.
    """
    p = np.asarray(p, dtype=float)
    norm = np.linalg.norm(p, axis=-1)
    if not np.all(np.isfinite(norm)) or np.any(norm == 0.0):
        raise ValueError(f"direction: expected a non-zero finite 3-vector, found {p.tolist()}")
    p = p / norm[..., None]
    return np.arctan2(p[..., 2], p[..., 1]), np.arccos(np.clip(p[..., 0], -1.0, 1.0))


def euler_angles(Z):
    """Euler angles (φ, θ, ψ) of a rotation ``Z = R1(φ) R3(θ) R1(ψ)``, with θ ∈ [0, π].

    The inverse of :func:`rotation_matrix` up to the equivalence (φ, θ, ψ) ~ (φ + π, −θ, ψ + π).
    At sin θ = 0 (gimbal lock, det Z_Θ = 0) φ is set to 0 and ψ carries the rotation.

    Args:
        Z: rotations, shape (..., 3, 3).

    Returns:
        ``(phi, theta, psi)``, each shape (...), rad.
    """
    Z = np.asarray(Z, dtype=float)
    phi, theta = angles_from_direction(Z[..., :, 0])
    # R1(ψ) = R3(θ)ᵀ R1(φ)ᵀ Z
    M = np.swapaxes(_axis_rotation(theta, 2), -1, -2) @ np.swapaxes(_axis_rotation(phi, 0), -1, -2)
    M = M @ Z
    return phi, theta, np.arctan2(M[..., 2, 1], M[..., 1, 1])


def euler_rate_matrix(theta, psi):
    """Matrix ``Z_Θ`` with ``Ψ̇ = Z_Θ Θ̇`` (5.15)–(5.16); Ψ̇ is the local angular velocity.

    ``Z_Θ = [[cos θ, 0, 1], [−sin θ cos ψ, sin ψ, 0], [sin θ sin ψ, cos ψ, 0]]``, Θ̇ = (φ̇, θ̇, ψ̇);
    det Z_Θ = −sin θ (gimbal lock at p ∥ X1).

    Args:
        theta: second Euler angle (rad), shape broadcastable with psi.
        psi: third Euler angle (rad).

    Returns:
        Z_Θ, shape (..., 3, 3).
    """
    theta, psi = np.broadcast_arrays(np.asarray(theta, float), np.asarray(psi, float))
    ct, st, cp, sp = np.cos(theta), np.sin(theta), np.cos(psi), np.sin(psi)
    zero, one = np.zeros_like(ct), np.ones_like(ct)
    return np.stack(
        [
            np.stack([ct, zero, one], axis=-1),
            np.stack([-st * cp, sp, zero], axis=-1),
            np.stack([st * sp, cp, zero], axis=-1),
        ],
        axis=-2,
    )


def local_gradient(L, Z):
    """Velocity gradient in the particle frame, ``L_loc = Zᵀ L Z`` (5.9).

    Args:
        L: global velocity gradient, shape (..., 3, 3), 1/s.
        Z: rotation local → global, shape (..., 3, 3).

    Returns:
        L_loc, shape (..., 3, 3), 1/s.
    """
    Z = np.asarray(Z, dtype=float)
    return np.swapaxes(Z, -1, -2) @ np.asarray(L, dtype=float) @ Z


def in_plane_gradient(L):
    """In-plane (X2, X3) velocity gradient of a 3D flow, made trace-free in the plane (spec 05 §9).

    A planar model sees a 3D flow only through the in-plane deviator: the 2×2 block
    ``[[L22, L23], [L32, L33]]`` minus half its trace. This keeps D = (ε̇2 − ε̇3)/γ̇, hence
    the in-plane rotation rate and stall angle, but not the 3D pressure.

    Args:
        L: velocity gradient, shape (..., 3, 3), 1/s.

    Returns:
        shape (..., 2, 2), 1/s, in the 2D coordinates (y1, y2) = (X2, X3).
    """
    return deviatoric(np.asarray(L, dtype=float)[..., 1:, 1:])
