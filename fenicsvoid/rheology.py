# SPDX-License-Identifier: MIT
"""Generalised-Newtonian viscosity laws μ(γ̇), as UFL expressions and as numpy (spec 05 §5).

Each law is written once, as a function of the squared scalar rate ``s = γ̇² = 2 D:D`` using
only ``+``, ``*``, ``/`` and ``**``; these operators act the same on numpy arrays and on UFL
expressions, so :meth:`ViscosityModel.viscosity` serves the FEA weak form (5.101) and the numpy
post-processing from one definition.

Laws (μ in Pa·s, γ̇ in 1/s):

* Newtonian: ``μ = μ0``.
* Power law (5.110), regularised: ``μ = m (γ̇² + γ̇_ε²)^((n−1)/2)``.
* Carreau–Yasuda (5.112): ``μ = μ∞ + (μ0 − μ∞) [1 + (λγ̇)^a]^((n−1)/a)`` (Carreau: a = 2).
* Cross (Table 8.1, L5409): ``μ = μ0 α_T [1 + (μ0 α_T γ̇/τ_c)^(1−n)]^(−1)``.

Choices the spec leaves open:

* The dissertation has no regularisation; ours is the spec's [CHOICE] ``γ̇_ε = 1e-3·γ̇_c``
  (the FEA scene passes it; here it is an explicit argument, > 0 for n < 1).
* ``γ̇ = sqrt(2 D:D)`` (spec 05 §5), so a simple shear of rate γ̇ has scalar rate γ̇.
* The registry :data:`LAWS` declares each law once: case-file name (``newtonian``,
  ``power_law``, ``carreau``, ``cross``) → class and its ``[fluid]`` keys with their defaults and
  units (:class:`CaseKey`). The case tables' allowed keys, defaults and :meth:`Law.build` come
  from it; :data:`MODELS` (name → class) is derived from it. Parameters are validated on
  construction (ValueError naming the parameter).
* Whether a law is Newtonian (rate-independent, the linear Stokes problem) is declared by each
  class (:attr:`ViscosityModel.is_newtonian`); a law that does not declare it raises
  ``NotImplementedError`` rather than being taken as Newtonian. The power law, Carreau and Cross
  are Newtonian at n = 1 (Cross: the constant μ0 α_T/2).
* The classes accept n > 1 where their formula does (power law, Carreau); the case files
  refuse it (:mod:`fenicsvoid.case_tables`): the scenes' continuation in n runs from the
  Newtonian solution downwards only, for shear-thinning melts.
"""

import dataclasses
import math

import numpy as np

__all__ = ["LAWS", "MODELS", "CaseKey", "Carreau", "Cross", "Law", "Newtonian", "PowerLaw",
           "ViscosityModel", "model", "scalar_rate_squared", "ufl_viscosity"]


def _positive(name, value):
    if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
        raise ValueError(f"{name}: expected a positive finite number, found {value!r}")


def _non_negative(name, value):
    if not (isinstance(value, int | float) and math.isfinite(value) and value >= 0):
        raise ValueError(f"{name}: expected a non-negative finite number, found {value!r}")


@dataclasses.dataclass(frozen=True)
class ViscosityModel:
    """Base of the viscosity laws; subclasses define :meth:`of_rate_squared`."""

    def of_rate_squared(self, s):
        """Viscosity (Pa·s) as a function of ``s = γ̇²`` (1/s²); numpy array or UFL."""
        raise NotImplementedError

    def viscosity(self, rate):
        """Viscosity μ(γ̇), Pa·s, of a numpy rate γ̇ (1/s), any shape."""
        rate = np.asarray(rate, dtype=float)
        return np.asarray(self.of_rate_squared(rate * rate), dtype=float) * np.ones_like(rate)

    @property
    def is_newtonian(self):
        """True if μ does not depend on the rate (the linear Stokes problem); each law declares it.

        Raises:
            NotImplementedError: the law does not declare it (never assumed).
        """
        raise NotImplementedError(f"{type(self).__name__} does not declare is_newtonian")

    @property
    def newtonian(self):
        """The same as :attr:`is_newtonian` (the name the solvers use)."""
        return self.is_newtonian

    def reference_viscosity(self, rate):
        """μ at the far-field rate γ̇_c (Pa·s): the scale of p̄ = (p − p0)/(μ(γ̇_c) γ̇_c)."""
        return float(self.viscosity(rate))


@dataclasses.dataclass(frozen=True)
class Newtonian(ViscosityModel):
    """Constant viscosity ``μ = μ0``.

    Args:
        viscosity: μ0, Pa·s.
    """

    viscosity_zero: float = 1.0

    def __post_init__(self):
        _positive("viscosity", self.viscosity_zero)

    @property
    def is_newtonian(self):
        """Always: μ = μ0."""
        return True

    def of_rate_squared(self, s):
        """``μ = μ0`` (the rate only sets the shape)."""
        return self.viscosity_zero + 0.0 * s


@dataclasses.dataclass(frozen=True)
class PowerLaw(ViscosityModel):
    """Regularised power law ``μ = m (γ̇² + γ̇_ε²)^((n−1)/2)`` (5.110), spec 05 §5 [CHOICE].

    Args:
        consistency: m, Pa·sⁿ.
        power_index: n, > 0 (n < 1 shear-thinning).
        regularisation_rate: γ̇_ε, 1/s; must be > 0 when n < 1.
    """

    consistency: float = 1.0
    power_index: float = 1.0
    regularisation_rate: float = 0.0

    def __post_init__(self):
        _positive("consistency", self.consistency)
        _positive("power_index", self.power_index)
        _non_negative("regularisation_rate", self.regularisation_rate)
        if self.power_index < 1 and self.regularisation_rate == 0:
            raise ValueError("regularisation_rate: expected a positive rate for a shear-thinning "
                             f"power law (n = {self.power_index} < 1), found 0")

    @property
    def is_newtonian(self):
        """At n = 1 (μ = m)."""
        return self.power_index == 1.0

    def of_rate_squared(self, s):
        """``m (s + γ̇_ε²)^((n−1)/2)``."""
        eps2 = self.regularisation_rate ** 2
        return self.consistency * (s + eps2) ** (0.5 * (self.power_index - 1.0))


@dataclasses.dataclass(frozen=True)
class Carreau(ViscosityModel):
    """Carreau–Yasuda ``μ = μ∞ + (μ0 − μ∞)[1 + (λγ̇)^a]^((n−1)/a)`` (5.112).

    Args:
        viscosity_zero: μ0, Pa·s.
        viscosity_infinity: μ∞ ∈ [0, μ0), Pa·s.
        relaxation_time: λ, s.
        power_index: n > 0.
        yasuda_exponent: a > 0 (2 = Carreau).
    """

    viscosity_zero: float = 1.0
    viscosity_infinity: float = 0.0
    relaxation_time: float = 1.0
    power_index: float = 1.0
    yasuda_exponent: float = 2.0

    def __post_init__(self):
        _positive("viscosity", self.viscosity_zero)
        _non_negative("viscosity_infinity", self.viscosity_infinity)
        if not self.viscosity_infinity < self.viscosity_zero:
            raise ValueError("viscosity_infinity: expected less than the zero-rate viscosity "
                             f"{self.viscosity_zero}, found {self.viscosity_infinity}")
        _positive("relaxation_time", self.relaxation_time)
        _positive("power_index", self.power_index)
        _positive("yasuda_exponent", self.yasuda_exponent)

    @property
    def is_newtonian(self):
        """At n = 1 (μ = μ0)."""
        return self.power_index == 1.0

    def of_rate_squared(self, s):
        """``μ∞ + (μ0 − μ∞)[1 + (λ² s)^(a/2)]^((n−1)/a)``."""
        a, lam2 = self.yasuda_exponent, self.relaxation_time ** 2
        bracket = 1.0 + (lam2 * s) ** (0.5 * a)
        return (self.viscosity_infinity + (self.viscosity_zero - self.viscosity_infinity)
                * bracket ** ((self.power_index - 1.0) / a))


@dataclasses.dataclass(frozen=True)
class Cross(ViscosityModel):
    """Cross law ``μ = μ0 α_T [1 + (μ0 α_T γ̇/τ_c)^(1−n)]^(−1)`` (Table 8.1, L5409).

    Args:
        viscosity_zero: μ0, Pa·s.
        critical_stress: τ_c, Pa.
        power_index: n ∈ (0, 1].
        shift_factor: α_T (temperature shift), > 0.
    """

    viscosity_zero: float = 1.0
    critical_stress: float = 1.0
    power_index: float = 1.0
    shift_factor: float = 1.0

    def __post_init__(self):
        _positive("viscosity", self.viscosity_zero)
        _positive("critical_stress", self.critical_stress)
        _positive("power_index", self.power_index)
        if self.power_index > 1:
            raise ValueError(f"power_index: expected n ≤ 1 for the Cross law, found "
                             f"{self.power_index}")
        _positive("shift_factor", self.shift_factor)

    @property
    def is_newtonian(self):
        """At n = 1 (μ = μ0 α_T/2)."""
        return self.power_index == 1.0

    def of_rate_squared(self, s):
        """``μ0 α_T / (1 + ((μ0 α_T/τ_c)² s)^((1−n)/2))``."""
        eta = self.viscosity_zero * self.shift_factor
        c2 = (eta / self.critical_stress) ** 2
        return eta / (1.0 + (c2 * s) ** (0.5 * (1.0 - self.power_index)))


@dataclasses.dataclass(frozen=True)
class CaseKey:
    """A ``[fluid]`` key of a viscosity law.

    Attributes:
        name: the case-file key.
        parameter: the law class's field it sets.
        default: its value when the key is left out, in ``unit``.
        unit: the key's unit.
        per_rate: the key is in units of the far-field rate γ̇_c (the parameter is
            ``value·γ̇_c``: the regularisation γ̇_ε = 1e-3·γ̇_c of spec 05 §5).
    """

    name: str
    parameter: str
    default: float
    unit: str
    per_rate: bool = False


@dataclasses.dataclass(frozen=True)
class Law:
    """A registered viscosity law: its class and its ``[fluid]`` keys.

    Attributes:
        cls: the :class:`ViscosityModel` subclass.
        keys: its :class:`CaseKey` entries, in case-file order.
    """

    cls: type
    keys: tuple

    @property
    def key_names(self):
        """The case-file keys, in order."""
        return tuple(k.name for k in self.keys)

    @property
    def has_power_index(self):
        """True if the law has a power index n (key ``power_index``)."""
        return "power_index" in self.key_names

    def case_key(self, name):
        """The case-file key of a class field or key name (for error messages)."""
        return next((k.name for k in self.keys if name in (k.name, k.parameter)), name)

    def build(self, values=None, shear_rate=1.0):
        """The law from case-file values.

        Args:
            values: {case key: value or None}; None or a missing key takes the default.
            shear_rate: γ̇_c, 1/s (scales the ``per_rate`` keys).

        Returns:
            The :class:`ViscosityModel`.

        Raises:
            ValueError: an unknown key, or an invalid value, naming the case-file key.
        """
        values = dict(values or {})
        for name in values:
            if name not in self.key_names:
                raise ValueError(f"{name}: expected one of {', '.join(self.key_names)}, found "
                                 f"an unknown key")
        params = {}
        for key in self.keys:
            value = values.get(key.name)
            value = key.default if value is None else value
            params[key.parameter] = value * shear_rate if key.per_rate else value
        try:
            return self.cls(**params)
        except ValueError as err:
            name, sep, rest = str(err).partition(":")
            if not sep:
                raise
            raise ValueError(f"{self.case_key(name)}:{rest}") from None


LAWS = {
    "newtonian": Law(Newtonian, (CaseKey("viscosity", "viscosity_zero", 1.0, "Pa s"),)),
    "power_law": Law(PowerLaw, (
        CaseKey("consistency", "consistency", 1.0, "Pa s^n"),
        CaseKey("power_index", "power_index", 1.0, "-"),
        CaseKey("regularisation", "regularisation_rate", 1e-3, "-", per_rate=True))),
    "carreau": Law(Carreau, (
        CaseKey("viscosity", "viscosity_zero", 1.0, "Pa s"),
        CaseKey("viscosity_infinity", "viscosity_infinity", 0.0, "Pa s"),
        CaseKey("relaxation_time", "relaxation_time", 1.0, "s"),
        CaseKey("power_index", "power_index", 1.0, "-"),
        CaseKey("yasuda_exponent", "yasuda_exponent", 2.0, "-"))),
    "cross": Law(Cross, (
        CaseKey("viscosity", "viscosity_zero", 1.0, "Pa s"),
        CaseKey("critical_stress", "critical_stress", 1.0, "Pa"),
        CaseKey("power_index", "power_index", 1.0, "-"),
        CaseKey("shift_factor", "shift_factor", 1.0, "-"))),
}
"""Case-file model name → :class:`Law` (class, ``[fluid]`` keys, defaults, units)."""

MODELS = {name: law.cls for name, law in LAWS.items()}
"""Case-file model name → viscosity class (derived from :data:`LAWS`)."""


def model(name, **parameters):
    """A viscosity law from the registry :data:`MODELS`.

    Args:
        name: ``newtonian``, ``power_law``, ``carreau`` or ``cross``.
        **parameters: the class's fields (see each class).

    Returns:
        The :class:`ViscosityModel`.

    Raises:
        ValueError: unknown model or invalid parameter.
    """
    if name not in MODELS:
        raise ValueError(f"model: expected one of {', '.join(MODELS)}, found {name!r}")
    return MODELS[name](**parameters)


def scalar_rate_squared(u):
    """UFL ``γ̇² = 2 D:D`` of a velocity field u, ``D = sym ∇u`` (spec 05 §5), 1/s²."""
    import ufl

    D = ufl.sym(ufl.grad(u))
    return 2.0 * ufl.inner(D, D)


def ufl_viscosity(law, u):
    """UFL viscosity μ(γ̇(u)) of a law for the weak form (5.101), Pa·s."""
    return law.of_rate_squared(scalar_rate_squared(u))
