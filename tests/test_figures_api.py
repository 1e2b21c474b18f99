# SPDX-License-Identifier: MIT
"""The figure functions' common contract (fenicsvoid.figures): Figure, no pyplot, caller Axes.

Every public figure function, on small synthetic input of the structure its scene passes:
returns a :class:`matplotlib.figure.Figure`; neither switches the backend nor imports pyplot;
writes a valid PNG when given a path; draws on the caller's Axes when given them; and labels
both axes (3D: all three) of every panel. No display is needed: nothing here chooses a backend.
"""

import dataclasses
import sys

import matplotlib
import numpy as np
import pytest
from matplotlib.figure import Figure

from fenicsvoid import figures as common
from fenicsvoid import viz
from fenicsvoid.deposition import figures as dfig
from fenicsvoid.fibre import figures as ffig
from fenicsvoid.homogenization import figures as hfig
from fenicsvoid.jeffery import figures as jfig
from fenicsvoid.microct import figures as mfig
from fenicsvoid.microct import maps, metrics, wholebead
from fenicsvoid.orientation import figures as ofig

PNG = b"\x89PNG\r\n\x1a\n"
H = 1.4e-6


# ----------------------------------------------------------------------------- inputs


def _jeffery_history(n=25):
    t = np.linspace(0.0, 2.0, n)
    return {"t": t, "phi": np.sin(t), "theta": 0.5 + 0 * t, "psi": 0.1 * t,
            "pbar_tip": np.cos(t), "pbar_min": np.cos(t) - 1.0, "pbar_max": np.cos(t) + 1.0}


def _snapshot(planar):
    L = np.zeros((2, 2) if planar else (3, 3))
    L[0, 1] = 1.0
    L[1, 0] = 0.2
    axes = np.array([4.0, 1.0] if planar else [4.0, 1.0, 1.0]) * 1e-6
    return {"L_loc": L, "t": 0.7, "axes": axes, "viscosity": 2.0, "p0": 0.0,
            "planar": planar, "integral_upper": np.inf, "scale": 2.0}


def _fibre_history(n=25):
    h = _jeffery_history(n)
    h.update({"phi_rate": np.cos(h["t"]), "jeffery_phi_rate": np.cos(h["t"]) + 0.01,
              "jeffery_pbar_tip": h["pbar_tip"] + 0.05})
    return h


def _fibre_field():
    a, b = 4e-6, 1e-6
    rng = np.random.default_rng(0)
    x = rng.uniform(-1.9 * a, 1.9 * a, (600, 2))
    x = x[(x[:, 0] / a) ** 2 + (x[:, 1] / b) ** 2 > 1.0]
    p = 1e3 * x[:, 0] * x[:, 1] / (a * b)
    return {"field": (x, p), "scale": 1e3, "axes": (a, b), "t": 0.3, "b": b}


def _fibre_surface():
    a, b = 4e-6, 1e-6
    u, v = np.meshgrid(np.linspace(-np.pi, np.pi, 24, endpoint=False),
                       np.linspace(0.05, np.pi - 0.05, 15))
    x = np.stack([a * np.cos(v), b * np.sin(v) * np.cos(u), b * np.sin(v) * np.sin(u)],
                 axis=-1).reshape(-1, 3)
    return {"surface": (x, 1e3 * x[:, 0] / a), "scale": 1e3, "axes": (a, b), "t": 0.3, "b": b}


def _orientation_points(n=12):
    """A field of steady states: mostly stable, one unstable, two failed points."""
    lam = np.sort(np.random.default_rng(2).dirichlet([4, 2, 1], n), axis=1)[:, ::-1]
    rate = -np.linspace(0.5, 3.0, n)
    rate[3] = 0.2
    code = np.zeros(n)
    code[[5, 9]] = [2, 1]  # maxiter, nonphysical
    rate[9] = np.nan
    return {"point": np.arange(n), "lambda1": lam[:, 0], "lambda2": lam[:, 1],
            "lambda3": lam[:, 2], "growth_rate": rate, "status_code": code}


def _orientation_history(n=30):
    t = np.linspace(0.0, 5.0, n)
    an = np.diag([0.2, 0.3, 0.5])
    an[1, 2] = an[2, 1] = 0.1
    h = {"t": t, "_newton": an}
    for i, j in ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2)):
        start = 1.0 / 3.0 if i == j else 0.0
        h[f"a{i + 1}{j + 1}"] = an[i, j] + (start - an[i, j]) * np.exp(-t)
    return h


def _phases():
    p = np.zeros((8, 8, 8), dtype=np.uint8)
    p[2:6, 3:5, :] = 1
    p[1, 1, 1:3] = 2
    return p


def _normalised(shift):
    return {"C_eff": list(np.linspace(1.0, 3.0, 9) + shift), "E_eff": 2.0 + shift,
            "alpha_eff": 0.8 + shift, "kappa_eff": 1.5 + shift}


def _deposition():
    xs, ys = np.linspace(-3.0, 8.0, 23), np.linspace(0.0, 7.0, 15)
    X, Y = np.meshgrid(xs, ys)
    pts = np.column_stack([X.ravel(), Y.ravel()])
    nx = len(xs)
    tri = [(j * nx + i, j * nx + i + 1, (j + 1) * nx + i) for j in range(len(ys) - 1)
           for i in range(nx - 1)]
    tri += [(j * nx + i + 1, (j + 1) * nx + i + 1, (j + 1) * nx + i)
            for j in range(len(ys) - 1) for i in range(nx - 1)]
    u = np.column_stack([1.0 + 0 * pts[:, 0], -0.5 - 0.1 * pts[:, 1]])
    nozzle = {"capillary_width": 3.17, "gap": 1.2, "inlet_width": 5.08, "capillary_length": 6.34,
              "bead_length": 5.0}
    sections = {}
    for k, name in enumerate(("inlet", "capillary entrance", "capillary middle", "exit plane")):
        half = 2.54 if k == 0 else 1.585
        x = np.linspace(-half, half, 21)
        sections[name] = (x, 1.5 * (1.0 - (x / half) ** 2) * 24.0 * 5.08 / (2 * half))
    return {"x": pts, "u": u, "p": 1e6 * (7.0 - pts[:, 1]), "rate": 1.0 + pts[:, 0] ** 2,
            "tri": np.array(tri), "sections": sections,
            "grid": (xs, ys, np.ones_like(X), -0.5 * np.ones_like(X)),
            "surfaces": [np.column_stack([np.linspace(1.6, 8.0, 9), np.full(9, 1.2)])],
            "nozzle": nozzle, "law": "newtonian", "inlet_speed": 24.0, "model": "newtonian"}


def _microct_volume():
    rng = np.random.default_rng(1)
    shape = (8, 10, 12)
    cat = np.zeros(shape, dtype=np.uint8)
    cat[:, 4:6, 2:10] = 1
    cat[3, 4, 1] = 2
    cat[5, 6, 5] = 3
    cat[1, 1, 1] = 4
    return rng.random(shape), cat


def _microct_tables():
    rng = np.random.default_rng(2)
    n = 40
    cat = rng.integers(0, 4, n)
    d = rng.gamma(3.0, 2e-6, n)
    sph = rng.uniform(0.4, 0.9, n)
    direction = rng.standard_normal((30, 3))
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    tables = {"voids": {"category": cat, "equivalent_diameter": d, "sphericity": sph},
              "segments": {"direction": direction, "length": rng.uniform(5e-6, 5e-5, 30)}}
    a = np.diag([0.2, 0.3, 0.5])
    results = {"d_vf_fits": metrics.best_fit(d[cat > 0] * 1e6),
               "phi_vf_fit": metrics.fit_distribution(sph[cat > 0], "weibull"),
               "aspect_ratio_distribution": {"r": np.array([10.0, 20.0, 30.0]),
                                             "w": np.array([0.2, 0.5, 0.3])},
               "orientation_tensor": a}
    return tables, results


def _block_maps():
    shape = (16, 24, 32)
    rng = np.random.default_rng(6)
    lab = rng.choice(3, size=shape, p=(0.8, 0.12, 0.08)).astype(np.uint8)
    n = 40
    volume = rng.integers(1, 30, n) * H ** 3
    voids = {"centroid": rng.random((n, 3)) * (np.array(shape) - 1), "volume": volume,
             "equivalent_diameter": metrics.equivalent_diameter(volume),
             "sphericity": rng.uniform(0.5, 0.8, n), "category": rng.integers(0, 3, n)}
    d = rng.standard_normal((50, 3))
    segments = {"midpoint": rng.random((50, 3)) * (np.array(shape) - 1),
                "direction": d / np.linalg.norm(d, axis=1, keepdims=True),
                "length": rng.uniform(5, 50, 50) * H}
    return maps.block_maps(lab, block=8, spacing=H, voids=voids, segments=segments)


def _representative():
    return maps.RepresentativeSize(sizes=(4, 8, 16), maps=[],
                                   noise={"void_fraction": np.array([0.4, 0.15, 0.05]),
                                          "fibre_fraction": np.array([0.3, 0.08, np.nan])},
                                   size=8, tolerance=0.1)


class _Folder:
    """The part of :class:`fenicsvoid.output.ResultsFolder` the figure functions use."""

    def __init__(self, root):
        self.root = root

    def file(self, name):
        return self.root / name


# ----------------------------------------------------------------------------- cases


@dataclasses.dataclass
class Case:
    """A figure function with its input: ``draw(path, **axes_kw)``, its Axes argument."""

    draw: object
    keyword: str = "ax"          # "ax", or the name of the sequence argument
    count: int = 1               # Axes in the sequence
    projection: str = None
    files: tuple = ()            # several files into a folder (field_figures)


CASES = {
    "jeffery.history_figure": Case(
        lambda path, **kw: jfig.history_figure(_jeffery_history(), path, stall_angle=0.4, **kw),
        "axes", 2),
    "jeffery.surface_pressure_figure[planar]": Case(
        lambda path, **kw: jfig.surface_pressure_figure(_snapshot(True), path, **kw), "axes", 2),
    "jeffery.surface_pressure_figure[3d]": Case(
        lambda path, **kw: jfig.surface_pressure_figure(_snapshot(False), path, **kw), "axes", 1,
        "3d"),
    "fibre.history_figure": Case(
        lambda path, **kw: ffig.history_figure(_fibre_history(), path, stall_angle=0.4, **kw),
        "axes", 3),
    "fibre.pressure_figure[2d]": Case(
        lambda path, **kw: ffig.pressure_figure(_fibre_field(), path, **kw)),
    "fibre.pressure_figure[3d]": Case(
        lambda path, **kw: ffig.pressure_figure(_fibre_surface(), path, **kw)),
    "orientation.history_figure": Case(
        lambda path, **kw: ofig.history_figure(_orientation_history(), path, **kw)),
    "orientation.points_figure": Case(
        lambda path, **kw: ofig.points_figure(_orientation_points(), path, **kw), "axes", 2),
    "homogenization.microstructure_figure": Case(
        lambda path, **kw: hfig.microstructure_figure(_phases(), ["matrix", "fibre", "void"],
                                                      path, **kw), "axes", 3),
    "homogenization.stress_slice_figure": Case(
        lambda path, **kw: hfig.stress_slice_figure(
            1e6 * np.arange(512.0).reshape(8, 8, 8), _phases(), path, **kw)),
    "homogenization.comparison_figure": Case(
        lambda path, **kw: hfig.comparison_figure(_normalised(0.0), _normalised(0.1), path,
                                                  **kw)),
    "deposition.field_figures": Case(
        lambda path, **kw: dfig.field_figures(_deposition(), path, **kw), "axes", 3,
        files=dfig.FIELD_FILES),
    "deposition.profile_figure": Case(
        lambda path, **kw: dfig.profile_figure(
            _deposition(), path, others=[("Newtonian", _deposition()["sections"])], **kw),
        "axes", 4),
    "microct.slices_figure": Case(
        lambda path, **kw: mfig.slices_figure(*_microct_volume(), path, spacing=H, axes="zyx",
                                              title="ROI I", **kw), "panels", 3),
    "microct.histograms_figure": Case(
        lambda path, **kw: mfig.histograms_figure(*_microct_tables(), path, title="ROI I", **kw),
        "axes", 6),
    "microct.phases_3d_fallback": Case(
        lambda path, **kw: mfig.phases_3d_fallback(
            mfig.to_xyz(_microct_volume()[1], "zyx"), path, spacing=H, title="ROI I", **kw),
        projection="3d"),
    "microct.maps_figure": Case(
        lambda path, **kw: maps.maps_figure(_block_maps(), path, title="maps", **kw), "axes", 6),
    "microct.wholebead._noise_figure": Case(
        lambda path, **kw: wholebead._noise_figure(_representative(), path, **kw)),
}


@pytest.fixture(autouse=True)
def _no_pyvista(monkeypatch):
    """The pyvista child processes are not started here: they 'fail', so matplotlib draws."""
    monkeypatch.setattr(viz, "run_in_child", lambda *args, **kwargs: False)


def _figures(out):
    """The Figures a function returned (field_figures returns a list)."""
    return list(out) if isinstance(out, list) else [out]


def _caller_axes(case):
    """A caller-made Figure and the keyword arguments passing its Axes."""
    fig = Figure(figsize=(12, 8))
    if case.keyword == "ax":
        return fig, {"ax": fig.add_subplot(projection=case.projection)}
    axes = [fig.add_subplot(1, case.count, k + 1, projection=case.projection)
            for k in range(case.count)]
    return fig, {case.keyword: axes}


def _suptitle(fig):
    """The figure title ("" without one; matplotlib 3.6 has no ``Figure.get_suptitle``)."""
    return fig._suptitle.get_text() if fig._suptitle is not None else ""


def _refuse(*args, **kwargs):
    raise AssertionError("a figure function switched the matplotlib backend")


def _call_cleanly(monkeypatch, draw, *args, **kwargs):
    """Call ``draw`` and check it neither switches the backend nor imports pyplot."""
    backend = matplotlib.get_backend()
    had_pyplot = "matplotlib.pyplot" in sys.modules
    monkeypatch.setattr(matplotlib, "use", _refuse)
    if had_pyplot:
        monkeypatch.setattr(sys.modules["matplotlib.pyplot"], "switch_backend", _refuse)
    out = draw(*args, **kwargs)
    if not had_pyplot:
        assert "matplotlib.pyplot" not in sys.modules
    assert matplotlib.get_backend() == backend
    return out


# ----------------------------------------------------------------------------- tests


@pytest.mark.parametrize("name", CASES)
def test_returns_a_figure_without_pyplot_or_a_backend_switch(name, monkeypatch):
    out = _call_cleanly(monkeypatch, CASES[name].draw, None)
    figs = _figures(out)
    assert figs and all(isinstance(f, Figure) for f in figs)
    assert len(figs) == max(1, len(CASES[name].files))


@pytest.mark.parametrize("name", CASES)
def test_writes_a_png_when_given_a_path(name, tmp_path, monkeypatch):
    case = CASES[name]
    if case.files:
        out = _call_cleanly(monkeypatch, case.draw, _Folder(tmp_path))
        paths = [tmp_path / f for f in case.files]
    else:
        out = _call_cleanly(monkeypatch, case.draw, tmp_path / "figure.png")
        paths = [tmp_path / "figure.png"]
    assert all(isinstance(f, Figure) for f in _figures(out))
    for path in paths:
        assert path.read_bytes()[:8] == PNG, path.name


@pytest.mark.parametrize("name", CASES)
def test_draws_on_the_callers_axes(name, monkeypatch):
    case = CASES[name]
    fig, kwargs = _caller_axes(case)
    given = np.atleast_1d(np.asarray(next(iter(kwargs.values())), dtype=object))
    out = _call_cleanly(monkeypatch, case.draw, None, **kwargs)
    assert all(f is fig for f in _figures(out))
    for ax in given:
        assert ax.lines or ax.collections or ax.images or ax.patches, ax
    assert _suptitle(fig) == ""                      # the caller's figure keeps no title of ours


@pytest.mark.parametrize("name", CASES)
@pytest.mark.parametrize("caller", [False, True], ids=["own", "caller"])
def test_every_panel_has_axis_labels(name, caller, monkeypatch):
    case = CASES[name]
    kwargs = _caller_axes(case)[1] if caller else {}
    for fig in _figures(_call_cleanly(monkeypatch, case.draw, None, **kwargs)):
        panels = [ax for ax in fig.axes if ax.get_label() != "<colorbar>"]
        assert panels
        for ax in panels:
            assert ax.get_xlabel() and ax.get_ylabel(), (ax.get_title(), ax)
            if ax.name == "3d":
                assert ax.get_zlabel(), ax.get_title()


def test_surface_pressure_figure_returns_none_when_pyvista_drew_it(tmp_path, monkeypatch):
    path = tmp_path / "surface_pressure.png"

    def render(X, values, out, **kwargs):
        out.write_bytes(PNG + b"pyvista")
        return True

    monkeypatch.setattr(viz, "render_surface", render)
    assert jfig.surface_pressure_figure(_snapshot(False), path) is None
    assert path.read_bytes() == PNG + b"pyvista"
    # with caller Axes or without a file pyvista is not asked: matplotlib draws
    assert isinstance(jfig.surface_pressure_figure(_snapshot(False)), Figure)


def test_surface_pressure_fallback_when_pyvista_fails(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(viz, "render_surface", lambda *args, **kwargs: False)
    path = tmp_path / "surface_pressure.png"
    fig = jfig.surface_pressure_figure(_snapshot(False), path)
    assert isinstance(fig, Figure) and fig.axes[0].name == "3d"
    assert path.read_bytes()[:8] == PNG
    assert "pyvista could not render" in capsys.readouterr().out


def test_microstructure_figure_returns_none_when_pyvista_drew_it(tmp_path, monkeypatch):
    path = tmp_path / "microstructure.png"

    def child(module, arrays, out, **kwargs):
        out.write_bytes(PNG + b"pyvista")
        return True

    monkeypatch.setattr(viz, "run_in_child", child)
    assert hfig.microstructure_figure(_phases(), ["matrix", "fibre", "void"], path) is None
    assert path.read_bytes() == PNG + b"pyvista"


def test_own_figures_keep_their_titles_and_sizes(tmp_path):
    fig = hfig.microstructure_figure(_phases(), ["matrix", "fibre", "void"])
    assert _suptitle(fig).startswith("RVE phases") and "fallback" not in _suptitle(fig)
    fig = hfig.microstructure_figure(_phases(), ["matrix", "fibre", "void"], tmp_path / "m.png")
    assert _suptitle(fig).endswith("matplotlib fallback (pyvista unavailable)")  # child failed
    fig = jfig.history_figure(_jeffery_history())
    assert tuple(fig.get_size_inches()) == (7.5, 6.5)
    assert _suptitle(fig) == "Jeffery orbit and surface pressure"


def test_wrong_axes_are_refused():
    fig = Figure()
    with pytest.raises(ValueError, match="expected 2 Axes, found 1"):
        jfig.history_figure(_jeffery_history(), axes=[fig.add_subplot()])
    with pytest.raises(ValueError, match="projection '3d'"):
        mfig.phases_3d_fallback(np.zeros((4, 4, 4), np.uint8), spacing=H, ax=fig.add_subplot())
    with pytest.raises(ValueError, match="projection '3d'"):
        jfig.surface_pressure_figure(_snapshot(False), axes=fig.add_subplot())


def test_helpers_leave_a_callers_figure_alone():
    fig = Figure()
    ax = fig.add_subplot()
    assert common.new_figure(ax) == (fig, ax)
    common.finish(fig, False, title="not mine")
    assert _suptitle(fig) == ""
    own, axes = common.new_axes(None, (2, 2), (4, 4))
    assert len(axes) == 4 and all(a.figure is own for a in axes)
    assert common.save(own, None, 100) is own


def test_centred_norms_put_zero_at_the_neutral_colour():
    """A suction of −15 beside +2 (a fibre tip): zero is the middle of the map, not −6.5."""
    from fenicsvoid.figures import centred_norm
    from fenicsvoid.viz import diverging_colormap

    rng = np.random.default_rng(0)
    values = np.concatenate([rng.uniform(-15.0, 2.0, 10_000), [-1e6, 1e6]])  # two singular
    norm = centred_norm(values)
    assert float(norm(0.0)) == 0.5
    assert norm.vmin == pytest.approx(np.percentile(values, 1)) and norm.vmax < 2.0 + 1e-9
    assert float(norm(norm.vmin)) == 0.0 and float(norm(norm.vmax)) == 1.0
    positive = centred_norm(np.linspace(1.0, 3.0, 101))  # one sign: a plain linear range
    assert positive.vmin > 0 and float(positive(positive.vmax)) == 1.0
    # the 3D renderer's map: the colour of 0 is coolwarm's centre (white-grey)
    cmap, (lo, hi) = diverging_colormap(np.array([-15.5, 0.3, 1.71]))
    assert (lo, hi) == (-15.5, 1.71)
    zero = cmap((0.0 - lo) / (hi - lo))
    from matplotlib import colormaps

    assert np.allclose(zero, colormaps["coolwarm"](0.5), atol=0.02)


def test_the_stress_slice_names_its_load_and_its_outlines():
    """The label carries the case's strain (it said ε = 0.25 whatever the case), and each
    inclusion phase has one outline with its name in the legend (not two lines per border)."""
    phases = np.zeros((8, 8, 4), dtype=np.int32)
    phases[1:3, 1:3] = 1
    phases[5:7, 5:7] = 2
    stress = np.where(phases == 1, 3e9, 1e8).astype(float)
    fig = hfig.stress_slice_figure(stress, phases, names=["matrix", "fibre", "void"],
                                   strain=0.01)
    ax = fig.axes[0]
    assert [t.get_text() for t in ax.get_legend().get_texts()] == ["fibre", "void"]
    assert "ε̂11 = 0.01" in fig.axes[1].get_ylabel()
