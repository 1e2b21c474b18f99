# SPDX-License-Identifier: MIT
"""Transients under a time-dependent velocity gradient L(t) (spec 06 §7, Eqs. 6.1/6.12).

``fenicsvoid.orientation.transient`` takes the gradient as a constant array, a callable ``L(t)`` or
a table ``(times, values)``. The physics checks use two facts about the models:

* the Jeffery and Folgar–Tucker rates are homogeneous of degree 1 in L for a positive factor:
  ``F(a, cL) = c F(a, L)`` for c > 0. The hydrodynamic part (Eq. 6.10) is linear in (W, D), and
  FT's diffusion ``2C_Iγ̇(δ − αa)`` (Eq. 6.11) scales with ``γ̇ = √(2D:D)`` (D.3.1). Under
  ``L(t) = γ̇(t) L₀`` with γ̇ > 0, a(t) is therefore the unit-shear solution at the strain
  ``s(t) = ∫₀ᵗ γ̇ dt'`` (the "strain clock");
* the Jeffery rate is odd in L, ``F(a, −L) = −F(a, L)``, so reversing the flow retraces the
  orbit. FT's diffusion is even in L, so FT does not retrace it.
"""

import numpy as np
import pytest

from fenicsvoid.orientation import closures, models, transient
from fenicsvoid.orientation.newton import from_paper_frame

SHEAR = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]])  # v1 = x2: unit shear L₀
A0 = from_paper_frame([[0.35, 0.0, 0.0], [0.0, 0.55, 0.10], [0.0, 0.10, 0.10]])
KAPPA = 0.9  # r_e ≈ 4.4: Jeffery orbits, not a flow-aligned end state
T_END = 6.0
T_CHECK = np.array([1.5, 3.0, 4.5, 6.0])
# fine reference: DOP853 at rtol 1e-13 is ~1e-13 from the exact solution (measured), far below
# the RK4 errors (≥ 1e-10) of the steps used here
REF = {"rtol": 1e-13, "atol": 1e-15, "steady_tol": None}


def _model(name, **params):
    return models.model(name, closures.closure("IBOF"), shape_factor=KAPPA, **params)


def jeffery():
    return _model("Jeffery")


def folgar_tucker():
    return _model("FT", C_I=0.01)


def rate(t):
    """γ̇(t) = 1 + ½ sin t > 0 (dimensionless factor on L₀)."""
    return 1.0 + 0.5 * np.sin(t)


def strain(t):
    """s(t) = ∫₀ᵗ γ̇ = t + ½(1 − cos t)."""
    return t + 0.5 * (1.0 - np.cos(t))


def table_strain(t, times, g):
    """∫₀ᵗ of the piecewise-linear g(times) that is held constant beyond the ends."""
    t = np.asarray(t, dtype=float)
    fine = np.union1d(np.concatenate([[0.0], times]), t)
    fine = fine[fine >= 0.0]
    gf = np.interp(fine, times, g)  # np.interp is also constant beyond the ends
    cum = np.concatenate([[0.0], np.cumsum(0.5 * (gf[1:] + gf[:-1]) * np.diff(fine))])
    return cum[np.searchsorted(fine, t)]  # trapezoids are exact for a piecewise-linear g


def unit_shear_at(model, s):
    """a at strains s (increasing) under the constant unit shear L₀, to ~1e-13."""
    return transient.integrate(model, SHEAR, A0, float(s[-1]), t_eval=s, **REF).a[:, 0]


def rk4_at(model, L, n_steps, times=T_CHECK, t_end=T_END):
    tr = transient.rk4(model, L, A0, t_end, n_steps=n_steps)
    idx = np.rint(np.asarray(times) / (t_end / n_steps)).astype(int)
    np.testing.assert_allclose(tr.t[idx], times, rtol=0, atol=1e-12)
    return tr.a[idx, 0]


def order(coarse, fine):
    return float(np.log2(coarse / fine))


# --------------------------------------------------------------------------- constant path


@pytest.mark.parametrize("make", [jeffery, folgar_tucker], ids=["Jeffery", "FT"])
def test_constant_callable_and_flat_table_give_the_constant_result(make):
    """A callable or table that returns L₀ gives a(t) bit for bit, with RK4 and with DOP853.

    Exact: every path runs the same arithmetic on the unknowns with the same L values. The
    constant array is reused. The callable returns the same numbers. The table
    ``v_k + w(v_{k+1} − v_k)`` with ``v_{k+1} = v_k`` is exactly v_k, and so is the end row
    beyond the table. So the results are asserted equal, which is stronger than the 1e-14 asked
    for. Rounding appears only where the batched DOP853 step sequence differs (the batch test
    below), not here.
    """
    model = make()
    flat = (np.array([0.0, 2.5]), np.array([SHEAR, SHEAR]))  # ends before t_end: held beyond
    ref = transient.rk4(model, SHEAR, A0, 4.0, dt=0.05)
    for L in (lambda t: SHEAR.copy(), flat):
        tr = transient.rk4(model, L, A0, 4.0, dt=0.05)
        assert np.array_equal(tr.t, ref.t)
        np.testing.assert_allclose(tr.a, ref.a, rtol=0, atol=1e-14)
        assert np.array_equal(tr.a, ref.a) and np.array_equal(tr.residual_norm, ref.residual_norm)
        assert tr.n_evaluations == ref.n_evaluations and not tr.steady
    kw = {"steady_tol": None, "t_eval": [1.0, 2.0, 4.0]}
    ref = transient.integrate(model, SHEAR, A0, 4.0, **kw)
    for L in (lambda t: SHEAR.copy(), flat):
        tr = transient.integrate(model, L, A0, 4.0, **kw)
        np.testing.assert_allclose(tr.a, ref.a, rtol=0, atol=1e-14)
        assert np.array_equal(tr.a, ref.a) and tr.n_evaluations == ref.n_evaluations


def test_rk4_samples_the_gradient_at_the_classical_stage_times():
    """Per step: L at t_n (reused from the previous step's end), t_n + h/2 (k2, k3) and t_n + h."""
    seen = []

    def L(t):
        seen.append(t)
        return rate(t) * SHEAR

    transient.rk4(jeffery(), L, A0, 1.0, n_steps=4)  # h = 1/4: every stage time is exact
    assert seen == [k * 0.125 for k in range(9)]  # one call per distinct time, in order


# --------------------------------------------------------------------------- strain clock


def test_jeffery_strain_clock_fourth_order():
    """Jeffery under γ̇(t)L₀ equals unit shear at strain s(t), with an RK4 error of order 4."""
    model = jeffery()
    ref = unit_shear_at(model, strain(T_CHECK))
    L = lambda t: rate(t) * SHEAR  # noqa: E731
    e48 = np.abs(rk4_at(model, L, 48) - ref).max()
    e96 = np.abs(rk4_at(model, L, 96) - ref).max()
    # measured: e48 = 2.6e-8, e96 = 1.6e-9, order 4.01
    assert 3.5 <= order(e48, e96) <= 4.5
    assert e96 < 5e-9
    # the identity is not trivial: a moves by O(0.1), and the wall clock t ≠ s gives another a
    assert np.abs(ref - A0).max() > 0.1
    assert np.abs(unit_shear_at(model, T_CHECK) - ref).max() > 1e-2
    # the adaptive integrator with the same callable agrees (measured 3e-14)
    tr = transient.integrate(model, L, A0, T_END, rtol=1e-12, atol=1e-14, steady_tol=None,
                             t_eval=T_CHECK)
    assert np.abs(tr.a[:, 0] - ref).max() < 1e-11
    assert not tr.steady and tr.t_steady is None


def test_folgar_tucker_strain_clock_with_a_table():
    """FT (diffusion ∝ γ̇ = √(2D:D)) is degree 1 in L too, here with a piecewise-linear table.

    The table starts after 0 and ends before T_END, so it is held constant at both ends. Its
    kinks lie on the RK4 step grid, so each step sees a linear L and the order stays 4.
    """
    model = folgar_tucker()
    times = np.arange(0.75, 5.3, 0.75)  # 0.75 … 5.25: multiples of h = 6/48 and 6/96
    g = rate(times)
    table = (times, g[:, None, None] * SHEAR)
    ref = unit_shear_at(model, table_strain(T_CHECK, times, g))
    e48 = np.abs(rk4_at(model, table, 48) - ref).max()
    e96 = np.abs(rk4_at(model, table, 96) - ref).max()
    # measured: e48 = 2.1e-8, e96 = 1.3e-9, order 4.03
    assert 3.5 <= order(e48, e96) <= 4.5
    assert e96 < 5e-9
    assert np.abs(ref - A0).max() > 0.05
    # the diffusion term does scale with γ̇(t): the same table with C_I = 0 (Jeffery) differs
    assert np.abs(rk4_at(jeffery(), table, 96) - rk4_at(model, table, 96)).max() > 1e-3
    # DOP853 crosses the kinks within its step control (no breakpoints)
    tr = transient.integrate(model, table, A0, T_END, rtol=1e-12, atol=1e-14, steady_tol=None,
                             t_eval=T_CHECK)
    assert np.abs(tr.a[:, 0] - ref).max() < 1e-9


# --------------------------------------------------------------------------- flow reversal


def test_flow_reversal_retraces_the_jeffery_orbit():
    """L = +L₀ up to T, then −L₀: Jeffery returns to a0 at 2T, and FT does not.

    A table cannot jump, so the step is a ramp of half-width 0.25 around T. The ramp is odd about
    T, so the strain is back to 0 at 2T, and its kinks lie on the step grid.
    """
    T, half = 3.0, 0.25
    table = (np.array([0.0, T - half, T + half, 2 * T]), np.array([SHEAR, SHEAR, -SHEAR, -SHEAR]))
    model = jeffery()
    runs = {n: transient.rk4(model, table, A0, 2 * T, n_steps=n) for n in (48, 96)}
    e48, e96 = (np.abs(runs[n].a[-1, 0] - A0).max() for n in (48, 96))
    # measured: e48 = 2.6e-9, e96 = 8.4e-11. The order is ≈ 5, not 4: the leading h⁴ errors of
    # the forward and the reversed half cancel
    assert e96 < 1e-9 and order(e48, e96) >= 3.5
    assert np.abs(runs[96].a[48, 0] - A0).max() > 0.1  # a real excursion at t = T
    tr = transient.integrate(model, table, A0, 2 * T, rtol=1e-12, atol=1e-14, steady_tol=None)
    assert np.abs(tr.a[-1, 0] - A0).max() < 1e-10
    # a true jump (callable) on a step boundary: DOP853 is still exact to its tolerance, and RK4
    # drops to first order in that step, as the module documents
    jump = lambda t: SHEAR if t < T else -SHEAR  # noqa: E731
    tr = transient.integrate(model, jump, A0, 2 * T, rtol=1e-12, atol=1e-14, steady_tol=None)
    assert np.abs(tr.a[-1, 0] - A0).max() < 1e-10
    j48, j96 = (np.abs(transient.rk4(model, jump, A0, 2 * T, n_steps=n).a[-1, 0] - A0).max()
                for n in (48, 96))
    assert 0.8 <= order(j48, j96) <= 1.2  # measured 1.00 (2.7e-3 → 1.3e-3)
    # FT's diffusion is even in L: it does not retrace
    ft = transient.rk4(folgar_tucker(), table, A0, 2 * T, n_steps=96)
    assert np.abs(ft.a[-1, 0] - A0).max() > 1e-2


# --------------------------------------------------------------------------- batch


def test_batch_table_equals_single_integrations():
    """N = 5 tensors with a (K, N, d, d) table: each equals its own (K, d, d) integration."""
    rng = np.random.default_rng(3)
    N = 5
    Q = np.linalg.qr(rng.normal(size=(N, 3, 3)))[0]
    L0 = Q @ SHEAR @ np.swapaxes(Q, -1, -2) + 0.3 * np.diag([1.0, -0.5, -0.5])
    a0 = Q @ A0 @ np.swapaxes(Q, -1, -2)
    times = np.linspace(0.0, 4.0, 9)
    g = 1.0 + 0.5 * np.sin(times[:, None] + np.arange(N))  # (K, N): a different history each
    values = g[:, :, None, None] * L0[None]  # (K, N, 3, 3)
    model = folgar_tucker()
    batch = transient.rk4(model, (times, values), a0, 4.0, n_steps=64)
    t_eval = [1.0, 2.5, 4.0]
    kw = {"rtol": 1e-12, "atol": 1e-14, "steady_tol": None, "t_eval": t_eval}
    batch_ivp = transient.integrate(model, (times, values), a0, 4.0, **kw)
    per_point = lambda t: np.stack([np.interp(t, times, g[:, n]) * L0[n] for n in range(N)])  # noqa: E731
    batch_fn = transient.rk4(model, per_point, a0, 4.0, n_steps=64)
    for n in range(N):
        one = transient.rk4(model, (times, values[:, n]), a0[n], 4.0, n_steps=64)
        # rounding only: the batched closure/eigen arithmetic (measured ≤ 8e-16)
        np.testing.assert_allclose(batch.a[:, n], one.a[:, 0], rtol=0, atol=1e-14)
        np.testing.assert_allclose(batch_fn.a[:, n], one.a[:, 0], rtol=0, atol=1e-13)
        assert np.abs(one.a[-1, 0] - a0[n]).max() > 0.1
        # DOP853: one adaptive step for all points, so agreement is to the tolerance only
        one_ivp = transient.integrate(model, (times, values[:, n]), a0[n], 4.0, **kw)
        np.testing.assert_allclose(batch_ivp.a[:, n], one_ivp.a[:, 0], rtol=0, atol=1e-10)


def test_planar_table_and_a_tuple_constant():
    """2-D: a (K, 2, 2) table works; a tuple of two rows is still a constant 2×2 L."""
    model = models.model("Jeffery", closures.closure("QDR", dim=2), shape_factor=KAPPA, dim=2)
    L2 = ((0.0, 1.0), (0.0, 0.0))
    a0 = np.array([[0.6, 0.1], [0.1, 0.4]])
    ref = transient.rk4(model, np.array(L2), a0, 2.0, n_steps=20)
    assert np.array_equal(transient.rk4(model, L2, a0, 2.0, n_steps=20).a, ref.a)
    table = (np.array([0.0, 1.0]), np.array([L2, L2]))
    assert np.array_equal(transient.rk4(model, table, a0, 2.0, n_steps=20).a, ref.a)


# --------------------------------------------------------------------------- bad inputs

T2 = np.array([0.0, 1.0])
BAD_TABLES = [
    ((np.zeros((2, 1)), np.array([SHEAR, SHEAR])), r"L: table times: expected shape \(K,\)"),
    ((np.array([0.0, 1.0, 2.0]), np.array([SHEAR, SHEAR])),
     r"L: table values: expected shape \(3, 3, 3\) or \(3, 1, 3, 3\) for 3 times, "
     r"found \(2, 3, 3\)"),
    ((T2, np.zeros((2, 4, 3, 3))), r"L: table values: .*found \(2, 4, 3, 3\)"),
    ((T2, np.zeros((2, 2, 2))), r"L: table values: .*found \(2, 2, 2\)"),
    ((np.array([0.0, 1.0, 1.0]), np.array([SHEAR] * 3)),
     r"L: table times: expected strictly increasing times, found times\[1\] = 1 ≥ times\[2\] = 1"),
    ((np.array([1.0, 0.0]), np.array([SHEAR] * 2)), r"L: table times: expected strictly"),
    ((np.array([0.0, np.nan]), np.array([SHEAR] * 2)), r"L: table times: expected finite"),
    ((T2, np.array([SHEAR, np.full((3, 3), np.inf)])), r"L: table values: expected finite"),
    (([1.0, 2.0], [3.0]), r"L: expected an array \(3, 3\) or \(1, 3, 3\), a callable"),
    (np.eye(2), r"L: expected shape \(3, 3\) or \(1, 3, 3\), found \(2, 2\)"),
]


@pytest.mark.parametrize(("L", "match"), BAD_TABLES)
def test_bad_gradients_raise_naming_L(L, match):
    for run in (lambda: transient.rk4(jeffery(), L, A0, 1.0, n_steps=2),
                lambda: transient.integrate(jeffery(), L, A0, 1.0, steady_tol=None)):
        with pytest.raises(ValueError, match=match):
            run()


@pytest.mark.parametrize(("value", "match"), [
    (np.eye(2), r"L: the callable L\(t\) returned shape \(2, 2\) at t = 0 s, expected \(3, 3\) "
                r"or \(1, 3, 3\)"),
    (np.zeros((4, 3, 3)), r"L: the callable L\(t\) returned shape \(4, 3, 3\) at t = 0 s"),
    (SHEAR * np.nan, r"L: the callable L\(t\) returned NaN or inf at t = 0 s"),
])
def test_a_bad_callable_is_caught_at_its_first_call(value, match):
    calls = []

    def L(t):
        calls.append(t)
        return value

    with pytest.raises(ValueError, match=match):
        transient.rk4(jeffery(), L, A0, 1.0, n_steps=2)
    assert calls == [0.0]  # before any step


def test_a_callable_that_goes_bad_later_is_a_value_error_not_an_unstable_step():
    L = lambda t: SHEAR if t < 0.5 else np.eye(2)  # noqa: E731
    with pytest.raises(ValueError, match=r"L: the callable L\(t\) returned shape \(2, 2\) at "
                                         r"t = 0.5 s"):
        transient.rk4(jeffery(), L, A0, 1.0, n_steps=4)
    with pytest.raises(ValueError, match=r"L: the callable L\(t\) returned shape \(2, 2\)"):
        transient.integrate(jeffery(), L, A0, 1.0, steady_tol=None)


def test_steady_state_logic_refuses_a_time_dependent_gradient():
    L = lambda t: rate(t) * SHEAR  # noqa: E731
    table = (T2, np.array([SHEAR, 2 * SHEAR]))
    with pytest.raises(ValueError, match=r"steady_tol: rk4 with a time-dependent L \(a callable\)"
                                         r" runs to t_end.*give steady_tol=None"):
        transient.rk4(jeffery(), L, A0, 1.0, n_steps=2, steady_tol=1e-8)
    with pytest.raises(ValueError, match=r"steady_tol: integrate with a time-dependent L "
                                         r"\(a table\)"):
        transient.integrate(jeffery(), table, A0, 1.0)  # the default steady_tol = 1e-8
    for arg, kind in ((L, "callable"), (table, "table")):
        with pytest.raises(ValueError, match=rf"L: long_time_state needs a constant velocity "
                                             rf"gradient, found a {kind}"):
            transient.long_time_state(jeffery(), arg, A0, 10.0)
