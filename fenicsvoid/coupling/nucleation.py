# SPDX-License-Identifier: MIT
r"""The critical pressure p_crit of void nucleation at a fibre tip (spec 07 §8 F5, issue 16).

A fibre tip whose surface pressure p_tip falls below p_crit may nucleate a void; the margin
``p_tip − p_crit`` and the time spent below p_crit are the risk measures of
:mod:`fenicsvoid.coupling.pressure_bounds`. All pressures returned here are in the macro gauge of
spec 07 §1.3 (0 = atmospheric, :data:`ATMOSPHERIC_PRESSURE`), Pa.

Models (:data:`MODELS`, chosen by ``[multiscale] critical_pressure_model``):

* ``"given"``: p_crit is ``[multiscale] critical_pressure`` as given (Pa gauge; default
  −101325 Pa, absolute zero: the melt in tension).
* ``"moisture"``: a void nucleates where the absolute melt pressure falls below the equilibrium
  partial pressure of the moisture dissolved in the melt,

  .. math::  p_w = a_w\, p_\mathrm{sat}(T_m), \qquad
             p_\mathrm{crit} = p_w - \frac{2\sigma}{r_n} - p_\mathrm{atm}  \quad\text{(N1)}

  with a_w the water activity of the dissolved moisture (``moisture_activity``; ideal
  Raoult/Henry solution: partial pressure ∝ activity), p_sat the saturation pressure of pure
  water at the melt temperature T_m (``melt_temperature``) from the IAPWS-IF97 region-4
  saturation equation (:func:`saturation_pressure`, Eq. 30 of IAPWS R7-97(2012)), and the
  optional Laplace term 2σ/r_n of a spherical nucleus of radius r_n (``nucleus_radius``) with
  the melt's surface tension σ (``surface_tension``): a nucleus grows only if the melt pressure
  is below its vapour pressure less the capillary pressure. Without both keys the term is off
  (r_n → ∞).

Limits of the moisture model (N1):

* a_w → 0 (dry melt) gives p_crit → −p_atm, the ``"given"`` default (absolute zero);
  a_w = 1 is melt saturated with liquid water (it boils below p_sat);
* p_crit rises monotonically with T_m (p_sat does) and with a_w, falls with σ/r_n;
* T_m within the validity of the IF97 saturation line, 273.15 K ≤ T ≤ 647.096 K (the
  critical point); ABS deposition temperatures 490–540 K give p_sat = 2.18–5.24 MPa, so at
  513 K an undried melt (a_w = 0.5) has p_crit = +1.57 MPa gauge (it foams in the nozzle) and a
  dried one (a_w = 0.01) −0.068 MPa;
* left out: other dissolved gases (air), the kinetics of nucleation and growth (a time below
  p_crit is reported, not converted into a void size), heterogeneous nucleation energies at the
  fibre surface, the temperature dependence of the solubility between conditioning and melt
  (a_w is the activity *at* T_m, an input), and the tensile strength of the melt.

References:
    IAPWS R7-97(2012), Revised Release on the IAPWS Industrial Formulation 1997 for the
    Thermodynamic Properties of Water and Steam, §8.1 Eq. 30, Table 34 (coefficients) and
    Table 35 (verification values); https://www.iapws.org/relguide/IF97-Rev.html.
    W. Wagner et al., J. Eng. Gas Turbines Power 122 (2000) 150–182,
    doi:10.1115/1.483186.
"""

import math

import numpy as np

__all__ = ["ATMOSPHERIC_PRESSURE", "IF97_TEMPERATURE_RANGE", "MODELS", "critical_pressure",
           "critical_pressure_record", "laplace_pressure", "moisture_critical_pressure",
           "moisture_partial_pressure", "saturation_pressure"]

ATMOSPHERIC_PRESSURE = 101325.0
"""p_atm, Pa: the zero of the macro gauge (spec 07 §1.3)."""

IF97_TEMPERATURE_RANGE = (273.15, 647.096)
"""Validity of the IF97 saturation-pressure equation, K (triple point … critical point)."""

_IF97_N = (0.11670521452767e4, -0.72421316703206e6, -0.17073846940092e2, 0.12020824702470e5,
           -0.32325550322333e7, 0.14915108613530e2, -0.48232657361591e4, 0.40511340542057e6,
           -0.23855557567849, 0.65017534844798e3)
"""n1…n10 of IAPWS R7-97(2012) Table 34 (T* = 1 K, p* = 1 MPa)."""

MODELS = ("given", "moisture")
"""The p_crit models of ``[multiscale] critical_pressure_model`` (module docstring)."""


def saturation_pressure(temperature):
    r"""Saturation pressure of pure water, IAPWS-IF97 region 4 (R7-97(2012) Eq. 30).

    .. math::  \vartheta = T + \frac{n_9}{T - n_{10}},\quad
               A = \vartheta^2 + n_1\vartheta + n_2,\quad
               B = n_3\vartheta^2 + n_4\vartheta + n_5,\quad
               C = n_6\vartheta^2 + n_7\vartheta + n_8,

    .. math::  p_\mathrm{sat} = p^*\left[\frac{2C}{-B + (B^2 - 4AC)^{1/2}}\right]^4,
               \qquad p^* = 1\ \mathrm{MPa},\ T\ \text{in K}.

    Args:
        temperature: T (...,), K, within :data:`IF97_TEMPERATURE_RANGE`.

    Returns:
        p_sat (...,) (a float for a scalar T), Pa, absolute.

    Raises:
        ValueError: a temperature outside the validity range, or not finite.
    """
    T = np.asarray(temperature, dtype=float)
    lo, hi = IF97_TEMPERATURE_RANGE
    if not (np.all(np.isfinite(T)) and np.all((T >= lo) & (T <= hi))):
        raise ValueError(f"melt_temperature: expected a temperature in [{lo}, {hi}] K (the "
                         f"IAPWS-IF97 saturation line), found {temperature!r}")
    n1, n2, n3, n4, n5, n6, n7, n8, n9, n10 = _IF97_N
    v = T + n9 / (T - n10)
    A = v * v + n1 * v + n2
    B = n3 * v * v + n4 * v + n5
    C = n6 * v * v + n7 * v + n8
    p = 1e6 * (2.0 * C / (-B + np.sqrt(B * B - 4.0 * A * C))) ** 4
    return float(p) if p.ndim == 0 else p


def moisture_partial_pressure(temperature, activity):
    """Equilibrium partial pressure of the dissolved moisture, p_w = a_w p_sat(T) (Eq. N1).

    Args:
        temperature: melt temperature T_m, K.
        activity: water activity a_w of the dissolved moisture in [0, 1] (ideal solution).

    Returns:
        p_w, Pa, absolute.

    Raises:
        ValueError: T outside the IF97 range, a_w outside [0, 1] or not finite.
    """
    a = float(activity)
    if not (math.isfinite(a) and 0.0 <= a <= 1.0):
        raise ValueError(f"moisture_activity: expected a water activity in [0, 1], found "
                         f"{activity!r}")
    return a * saturation_pressure(float(temperature))


def laplace_pressure(surface_tension, radius):
    """Capillary pressure 2σ/r of a spherical nucleus (Young–Laplace), Pa.

    Args:
        surface_tension: σ, N/m, ≥ 0.
        radius: nucleus radius r_n, m, > 0 (``math.inf``: no capillary term).

    Raises:
        ValueError: σ < 0, r_n ≤ 0, or NaN.
    """
    s, r = float(surface_tension), float(radius)
    if not (math.isfinite(s) and s >= 0.0):
        raise ValueError(f"surface_tension: expected σ ≥ 0 (N/m), found {surface_tension!r}")
    if not (r > 0.0):
        raise ValueError(f"nucleus_radius: expected a radius > 0 (m), found {radius!r}")
    return 2.0 * s / r


def moisture_critical_pressure(temperature, activity, *, surface_tension=0.0,
                               nucleus_radius=math.inf):
    """Gauge p_crit of the moisture model: a_w p_sat(T_m) − 2σ/r_n − p_atm (Eq. N1).

    Args:
        temperature: melt temperature T_m, K (IF97 range).
        activity: water activity a_w in [0, 1].
        surface_tension: σ of the melt, N/m (0: no capillary term).
        nucleus_radius: r_n, m (inf: no capillary term).

    Returns:
        p_crit, Pa, macro gauge (−p_atm for a_w = 0 without the capillary term).
    """
    return (moisture_partial_pressure(temperature, activity)
            - laplace_pressure(surface_tension, nucleus_radius) - ATMOSPHERIC_PRESSURE)


def _capillary_inputs(multiscale):
    sigma = getattr(multiscale, "surface_tension", None)
    radius = getattr(multiscale, "nucleus_radius", None)
    if sigma is None and radius is None:
        return 0.0, math.inf
    if sigma is None or radius is None:
        raise ValueError(f"surface_tension, nucleus_radius: expected both (the Laplace term) or "
                         f"neither, found surface_tension = {sigma!r}, nucleus_radius = "
                         f"{radius!r}")
    return sigma, radius


def critical_pressure(multiscale):
    """p_crit of a ``[multiscale]`` table (or any object with its keys), Pa gauge.

    Args:
        multiscale: :class:`fenicsvoid.coupling.case.MultiscaleTable`: ``critical_pressure_model``
            ``"given"`` (``critical_pressure``, Pa gauge) or ``"moisture"``
            (``melt_temperature``, ``moisture_activity`` and optionally ``surface_tension``
            with ``nucleus_radius``; Eq. N1).

    Returns:
        p_crit, Pa, macro gauge.

    Raises:
        ValueError: an unknown model or a missing/invalid input of the model.
    """
    model = getattr(multiscale, "critical_pressure_model", "given")
    if model == "given":
        p = multiscale.critical_pressure
        if p is None or not math.isfinite(p):
            raise ValueError(f"critical_pressure: expected a finite gauge pressure (Pa) for "
                             f"critical_pressure_model = 'given', found {p!r}")
        return float(p)
    if model == "moisture":
        T, a = multiscale.melt_temperature, multiscale.moisture_activity
        if T is None or a is None:
            raise ValueError(f"melt_temperature, moisture_activity: expected both for "
                             f"critical_pressure_model = 'moisture', found melt_temperature = "
                             f"{T!r}, moisture_activity = {a!r}")
        sigma, radius = _capillary_inputs(multiscale)
        return moisture_critical_pressure(T, a, surface_tension=sigma, nucleus_radius=radius)
    raise ValueError(f"critical_pressure_model: expected one of {', '.join(MODELS)}, found "
                     f"{model!r}")


def critical_pressure_record(multiscale):
    """The p_crit model, its inputs and its terms, for ``summary.json``.

    Returns:
        ``(values, units)``: dicts with ``critical_pressure_model``, ``critical_pressure`` (Pa
        gauge) and, for ``"moisture"``, ``melt_temperature`` (K), ``moisture_activity``,
        ``saturation_pressure`` and ``moisture_partial_pressure`` (Pa absolute),
        ``laplace_pressure`` (Pa) and ``atmospheric_pressure`` (Pa).
    """
    model = getattr(multiscale, "critical_pressure_model", "given")
    values = {"critical_pressure_model": model,
              "critical_pressure": critical_pressure(multiscale)}
    units = {"critical_pressure_model": "", "critical_pressure": "Pa"}
    if model == "moisture":
        sigma, radius = _capillary_inputs(multiscale)
        T, a = multiscale.melt_temperature, multiscale.moisture_activity
        values.update({"melt_temperature": float(T), "moisture_activity": float(a),
                       "saturation_pressure": saturation_pressure(T),
                       "moisture_partial_pressure": moisture_partial_pressure(T, a),
                       "laplace_pressure": laplace_pressure(sigma, radius),
                       "atmospheric_pressure": ATMOSPHERIC_PRESSURE})
        units.update({"melt_temperature": "K", "moisture_activity": "",
                      "saturation_pressure": "Pa", "moisture_partial_pressure": "Pa",
                      "laplace_pressure": "Pa", "atmospheric_pressure": "Pa"})
    return values, units
