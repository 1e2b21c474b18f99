# SPDX-License-Identifier: MIT
"""Case tables of ``scene = "jeffery"``.

The shared flow, particle, fluid, time and output tables and ``[jeffery]`` (options of the
analytic scene).

Cross-table rules (:func:`check`): Jeffery's solution is Newtonian, so ``[fluid] model`` must be
``newtonian``, and an ellipsoid's (no ``cylinder``); a 2D ellipse must lie in the (X2, X3)
flow plane, and the flow must have shear or strain in that plane (BA and TA have none).
``[jeffery] integral_upper`` is the one key of the case files where ``inf`` is a value (the
exact integrals; 300 reproduces the dissertation's truncation). ``[fluid] viscosity`` keeps
its default (1 Pa s): the summary reports the normalised pressures p̄ = (p − p0)/(μ γ̇_c)
beside the absolute ones.

The orbit is planned as the scene runs it (:func:`plan`, with
:func:`fenicsvoid.jeffery.orbits.orbit` summarising the motion without integrating it), so the
case is refused when the orbit would be: ``method = "closed"`` for a flow without the closed
form, ``t_end = 0`` for a motion without an automatic run length (a stall the orbit's search
does not reach), numbers it cannot evaluate (overflow, e.g. a shear rate of 1e300 1/s). And it
is refused when it asks for more than :data:`MAX_STEPS` output instants (``n_steps``,
``ceil(t_end/dt)``, or the default step 0.01/max(γ̇_c, ω_c)) or, for the closed form, more
sub-intervals of its ψ quadrature (one per :data:`QUADRATURE_STRAIN` of strain over t_end,
whatever dt), each of which costs about :data:`BYTES_PER_STEP`.
"""

import dataclasses
import math

import numpy as np

from fenicsvoid import kinematics
from fenicsvoid.case_tables import (
    FlowTable,
    FluidTable,
    OutputTable,
    ParticleTable,
    TimeTable,
    bytes_text,
    count_text,
)
from fenicsvoid.cases import CaseError, Invalid, field, library_error

__all__ = ["BYTES_PER_STEP", "DEFAULT_STRAIN_PER_STEP", "MAX_STEPS", "QUADRATURE_STRAIN", "TABLES",
           "JefferyTable", "check", "plan", "probe_orbit"]

MAX_STEPS = 1_000_000
"""Output instants (or closed-form quadrature sub-intervals) an orbit may have: ≈ 1.4 GB at
:data:`BYTES_PER_STEP`, and 10⁴ strain units at the default step (260 simple-shear periods of
r_e = 6)."""

BYTES_PER_STEP = 1384
"""Peak bytes per output instant of the scene's computation (orbit, surface pressure at every
instant, history columns; tracemalloc at 1e5 and 4e5 steps, closed form and planar; RK4 584)."""

DEFAULT_STRAIN_PER_STEP = 0.01
"""The orbit's default step in units of 1/max(γ̇_c, ω_c) (:mod:`fenicsvoid.jeffery.orbits`)."""

QUADRATURE_STRAIN = 0.05
"""Strain per sub-interval of the closed form's ψ quadrature (:mod:`fenicsvoid.jeffery.orbits`;
measured 1320 B per sub-interval at its peak, as much as an output step)."""


@dataclasses.dataclass(frozen=True)
class JefferyTable:
    """``[jeffery]``: options of the analytic scene."""

    method: str = "auto"
    integral_upper: float = field(math.inf, unit="b", infinite=True)
    optimise: bool = True
    surface_points: int = field(64, unit="-")

    def __post_init__(self):
        if self.method not in ("auto", "closed", "rk4", "ivp"):
            raise Invalid("method", "one of auto, closed, rk4, ivp", f"'{self.method}'")
        if not self.integral_upper > 0:
            raise Invalid("integral_upper", "a positive bound or inf", self.integral_upper)
        if self.surface_points < 8:
            raise Invalid("surface_points", "an integer ≥ 8", self.surface_points)


TABLES = {"flow": FlowTable, "particle": ParticleTable, "fluid": FluidTable, "time": TimeTable,
          "jeffery": JefferyTable, "output": OutputTable}
"""Tables of the jeffery scene; a table not listed is an error."""


_ORBIT_KEYS = {"t_end": "[time] t_end", "method": "[jeffery] method",
               "stall_tolerance": "[time] stall_tolerance",
               "aspect_ratio": "[particle] aspect_ratio", "angles0": "[particle] orientation",
               "L": "[flow] L"}
"""Argument of :func:`fenicsvoid.jeffery.orbits.orbit` → case key."""


def _numeric_error(case, err):
    """A :class:`CaseError` for numbers the orbit cannot evaluate (overflow, a lost horizon).

    The key is the input farthest from 1 in orders of magnitude among the flow's rates, the
    aspect ratio and the stall tolerance (relative to the rate).
    """
    flow, tm = case.flow, case.time
    rate = float(np.abs(flow.velocity_gradient).max())
    # (key, value shown, its size relative to its natural scale)
    candidates = [("[particle] aspect_ratio", case.particle.aspect_ratio,
                   case.particle.aspect_ratio)]
    if flow.type == "custom":
        candidates.append(("[flow] L", rate, rate))
    else:
        candidates += [("[flow] shear_rate", flow.shear_rate, flow.shear_rate),
                       ("[flow] shear_to_extension", flow.shear_to_extension,
                        flow.shear_to_extension)]
    candidates.append(("[time] stall_tolerance", tm.stall_tolerance,
                       tm.stall_tolerance / 1e-4))   # relative to the default

    def orders(item):
        return abs(math.log10(item[2])) if item[2] > 0 else math.inf

    key = max(candidates, key=orders)[0]
    values = ", ".join(f"{'max |L_ij|' if k == '[flow] L' else k.split()[-1]} = {v:.6g}"
                       for k, v, _ in candidates)
    return CaseError(case.path, key, "numbers the orbit can evaluate in floating point "
                     "(rates, aspect ratio and stall tolerance within some hundred orders of "
                     "magnitude of each other)", f"{values} ({type(err).__name__}: {err})")


def _orbit_error(case, err):
    """The :class:`CaseError` of an argument :func:`fenicsvoid.jeffery.orbits.orbit` refuses."""
    bad = library_error(err)
    key = _ORBIT_KEYS.get(bad.key)
    if bad.key == "t_end" and case.time.t_end == 0:
        return CaseError(case.path, key, "a positive t_end (s): t_end = 0 (one period, or until "
                         "it stalls) has no length for this motion", f"t_end = 0 ({err})")
    if bad.key == "method":
        L = np.round(case.flow.velocity_gradient, 12).tolist()
        return CaseError(case.path, key, "'auto', 'rk4' or 'ivp' for this flow (the closed form "
                         "needs a spheroid and L12 = L13 = L21 = L31 = 0)",
                         f"method = 'closed' with L = {L} 1/s")
    if key == "[particle] orientation" and case.particle.direction is not None:
        key = "[particle] direction"
    if key is None or key == "[time] t_end" or not bad.found:
        return _numeric_error(case, err)  # an internal quantity: the inputs are extreme
    return CaseError(case.path, key, bad.expected, bad.found)


def probe_orbit(case, L, angles, *, planar, method="auto", automatic=False):
    """The scene's orbit summarised, not integrated: one step, as a case error if refused.

    :func:`fenicsvoid.jeffery.orbits.orbit` with ``n_steps = 1`` over the automatic run length
    (``automatic``) or one unit of strain 1/max(γ̇, ω) (the summary, i.e. regime, period and
    stall time, does not depend on the run length; a unit of strain keeps the closed form's
    quadrature short whatever the rate).

    Args:
        case: a jeffery or fibre :class:`fenicsvoid.cases.Case` (particle, flow, time).
        L: the velocity gradient the scene integrates, (3, 3), 1/s.
        angles: initial Euler angles, rad.
        planar: the 2D ellipse.
        method: the orbit's method.
        automatic: integrate over the automatic run length (``t_end = None``).

    Returns:
        :class:`fenicsvoid.jeffery.orbits.Orbit`.

    Raises:
        CaseError: an argument the orbit refuses, or numbers it cannot evaluate.
    """
    from fenicsvoid.jeffery import orbits

    L = np.asarray(L, dtype=float)
    scale = max(kinematics.scalar_rate(L), kinematics.vorticity_rate(L))
    probe = None if automatic else (1.0 / scale if scale > 0 else 1.0)
    try:
        with np.errstate(all="ignore"):
            return orbits.orbit(L, case.particle.aspect_ratio, angles, probe, method=method,
                                planar=planar, stall_tolerance=case.time.stall_tolerance,
                                n_steps=1)
    except ValueError as err:
        raise _orbit_error(case, err) from None
    except (ArithmeticError, MemoryError) as err:
        raise _numeric_error(case, err) from None


def plan(case):
    """The run length and cost of the scene's orbit, refused as the orbit would be.

    Args:
        case: a jeffery :class:`fenicsvoid.cases.Case`.

    Returns:
        ``(t_end, steps, units, how)``: end time (s; the automatic one for ``t_end = 0``),
        output steps, the work units (the steps, or for the closed form its ψ quadrature's
        sub-intervals: each step cut into pieces of at most :data:`QUADRATURE_STRAIN` of
        strain), and how they follow from the case (for messages).

    Raises:
        CaseError: an argument the orbit refuses (its key named).
    """
    flow, particle, tm, opts = case.flow, case.particle, case.time, case.jeffery
    orb = probe_orbit(case, flow.velocity_gradient, particle.angles_in(flow.frame),
                      planar=particle.shape == "ellipse", method=opts.method,
                      automatic=tm.t_end == 0)
    t_end = tm.t_end or float(orb.t[-1])
    span = (f"t_end = {t_end:.6g} s" if tm.t_end else
            f"the automatic t_end = {t_end:.6g} s (regime '{orb.regime}')")
    scale = max(kinematics.scalar_rate(orb.L), kinematics.vorticity_rate(orb.L))
    if tm.n_steps:
        steps, how = tm.n_steps, f"n_steps = {tm.n_steps} over {span}"
    else:
        if tm.dt:
            dt, given = tm.dt, f"dt = {tm.dt:.6g} s"
        else:
            dt = DEFAULT_STRAIN_PER_STEP / scale if scale > 0 else t_end
            given = f"the default dt = {DEFAULT_STRAIN_PER_STEP:g}/max(γ̇_c, ω_c) = {dt:.6g} s"
        steps = _ceil(t_end / dt)
        how = f"{given} gives {count_text(steps)} steps over {span}"
    units = steps
    if orb.method == "closed" and math.isfinite(steps):
        # each output step is cut into sub-intervals of QUADRATURE_STRAIN of strain at most
        pieces = steps * _ceil(t_end / steps * scale / QUADRATURE_STRAIN)
        if pieces > steps:
            units = pieces
            how = (f"{how}; at max(γ̇_c, ω_c) = {scale:.6g} 1/s that is {t_end * scale:.3g} "
                   f"units of strain, and the closed form's ψ quadrature takes about "
                   f"{count_text(pieces)} sub-intervals of at most {QUADRATURE_STRAIN:g}")
    return t_end, steps, units, how


def _ceil(ratio):
    return max(1, math.ceil(ratio - 1e-9)) if math.isfinite(ratio) else math.inf


def check(case):
    """Cross-table rules of the jeffery scene (module docstring).

    Raises:
        CaseError: a non-Newtonian fluid, an ellipse out of the flow plane, a flow without
            in-plane deviator for the ellipse (BA, TA), an orbit the scene cannot plan, or more
            output steps than :data:`MAX_STEPS`.
    """
    if case.fluid.model != "newtonian":
        raise CaseError(case.path, "[fluid] model", "'newtonian' (Jeffery's solution is "
                        "Newtonian; shear-thinning needs scene = 'fibre')", f"'{case.fluid.model}'")
    if case.particle.shape == "cylinder":
        raise CaseError(case.path, "[particle] shape", "'spheroid' or 'ellipse' (Jeffery's "
                        "solution is an ellipsoid's; a cylinder runs as scene = 'fibre')",
                        "'cylinder'")
    if case.particle.shape == "ellipse":
        theta = case.particle.angles_in(case.flow.frame)[1]
        if abs(math.cos(theta)) > 1e-12:
            key = "direction" if case.particle.direction is not None else "orientation"
            plane = ("(x1, x2) flow plane for the 2D ellipse (p3 = 0 in the field frame)"
                     if case.flow.frame == "field" and key == "direction" else
                     "(X2, X3) flow plane for the 2D ellipse (theta = ±pi/2, i.e. p1 = 0)")
            raise CaseError(case.path, f"[particle] {key}", f"an axis in the {plane}",
                            f"theta = {theta:.6g} rad")
        if not np.any(kinematics.in_plane_gradient(case.flow.velocity_gradient)):
            raise CaseError(case.path, "[flow] type", "a flow with shear or strain in the "
                            "(X2, X3) plane for the 2D ellipse (it sees only the in-plane "
                            "deviator of L, spec 05 §9)", f"'{case.flow.type}' (in-plane "
                            "deviator 0)")
    _, steps, units, how = plan(case)
    if units > MAX_STEPS:
        tm = case.time
        key = ("[time] t_end" if units > steps else "[time] n_steps" if tm.n_steps else
               "[time] dt" if tm.dt else "[time] t_end")
        limit = bytes_text(MAX_STEPS * BYTES_PER_STEP)
        raise CaseError(case.path, key, f"at most {MAX_STEPS} steps or closed-form quadrature "
                        f"sub-intervals ({limit} at {BYTES_PER_STEP} B each)",
                        f"{how} (≈ {bytes_text(units * BYTES_PER_STEP)})")
