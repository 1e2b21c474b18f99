# SPDX-License-Identifier: MIT
"""The package-level Python API: lazy re-exports (PEP 562) of every subpackage."""

import ast
import importlib
import os
import pathlib
import subprocess
import sys
import types

import numpy as np
import pytest

PACKAGES = ("coupling", "deposition", "fibre", "gated_disk", "homogenization", "jeffery",
            "microct", "orientation")
HEAVY = ("dolfinx", "petsc4py", "gmsh", "dask", "matplotlib")
LEFT_OUT = ("scene", "case", "figures")  # their names are not re-exported


def _package(name):
    return importlib.import_module(f"fenicsvoid.{name}")


def _module_all(path):
    """The literal ``__all__`` of a module file (None without one), read without importing it."""
    for node in ast.parse(path.read_text(encoding="utf-8")).body:
        if isinstance(node, ast.Assign) and any(
                isinstance(t, ast.Name) and t.id == "__all__" for t in node.targets):
            return list(ast.literal_eval(node.value))
    return None


@pytest.mark.parametrize("name", PACKAGES)
def test_every_exported_name_is_the_submodules_object(name):
    pkg = _package(name)
    assert pkg.__all__ == sorted(pkg.__all__)
    assert set(pkg.__all__) == set(pkg._EXPORTS)
    for attr in pkg.__all__:
        module = importlib.import_module(f"{pkg.__name__}.{pkg._EXPORTS[attr]}")
        assert attr in module.__all__, (attr, module.__name__)
        assert getattr(pkg, attr) is getattr(module, attr), (attr, module.__name__)
    listing = dir(pkg)
    assert listing == sorted(listing)
    assert set(pkg.__all__) <= set(listing)
    assert set(pkg._SUBMODULES) <= set(listing)


@pytest.mark.parametrize("name", PACKAGES)
def test_unknown_name_raises_attribute_error(name):
    pkg = _package(name)
    with pytest.raises(AttributeError, match=rf"'fenicsvoid\.{name}'.*'no_such_function'"):
        pkg.no_such_function  # noqa: B018
    assert not hasattr(pkg, "_no_such_private_name")


@pytest.mark.parametrize("name", PACKAGES)
def test_exports_cover_the_modules_all(name):
    """Every name a re-exported module lists is exported, or is the name of a submodule."""
    pkg = _package(name)
    folder = pathlib.Path(pkg.__file__).parent
    for path in sorted(folder.glob("*.py")):
        stem = path.stem
        if stem.startswith("_") or stem in LEFT_OUT:
            continue
        names = _module_all(path)
        if names is None:  # e.g. microct.maps: no __all__ yet, nothing to re-export
            assert stem not in pkg._MODULES
            continue
        assert stem in pkg._MODULES, f"{pkg.__name__}.{stem} has __all__ but is not re-exported"
        for attr in names:
            assert attr in pkg._EXPORTS or attr in pkg._SUBMODULES, (stem, attr)


@pytest.mark.parametrize("name", PACKAGES)
def test_submodules_load_on_first_use(name):
    pkg = _package(name)
    for stem in pkg._MODULES:
        assert isinstance(getattr(pkg, stem), types.ModuleType)


def test_package_import_is_light():
    env = {k: v for k, v in os.environ.items() if not k.startswith(("OMPI_", "PMIX_"))}
    code = "\n".join([
        "import sys",
        *(f"import fenicsvoid.{name}" for name in PACKAGES),
        f"print(','.join(m for m in {HEAVY!r} if m in sys.modules))",
    ])
    done = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                          timeout=120, check=False)
    assert done.returncode == 0, done.stderr
    offenders = done.stdout.strip()
    assert offenders == "", f"imported at package import time: {offenders}"


def test_orientation_model_factory():
    import fenicsvoid.orientation as fo
    from fenicsvoid.orientation import models

    assert fo.model is models.model
    assert fo.FD_STEP is models.FD_STEP  # not closures.FD_STEP (see the package's notes)
    m = fo.model("FT", fo.closure("IBOF"), aspect_ratio=6.0, C_I=0.0311)
    assert isinstance(m, fo.FolgarTucker) and isinstance(m, fo.OrientationModel)
    L = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
    rate = m.rate(np.eye(3) / 3, L)
    np.testing.assert_allclose(np.trace(rate), 0.0, atol=1e-14)
    steady = fo.steady_state(m, L)
    assert bool(np.all(steady.converged))
    np.testing.assert_allclose(np.trace(steady.a, axis1=-2, axis2=-1), 1.0, atol=1e-12)
    np.testing.assert_allclose(m.rate(steady.a, L), 0.0, atol=1e-9)


def test_jeffery_orbit_functions():
    import fenicsvoid.jeffery as fj
    from fenicsvoid.jeffery import orbits

    for attr in orbits.__all__:
        assert getattr(fj, attr) is getattr(orbits, attr)
    r = 6.0
    np.testing.assert_allclose(fj.shape_factor(r), (r * r - 1) / (r * r + 1))
    np.testing.assert_allclose(fj.tumbling_period(r), 2 * np.pi * (r + 1 / r))
    np.testing.assert_allclose(fj.half_period(r), 19.3732, rtol=1e-5)
    assert isinstance(fj.velocity, types.ModuleType)  # the submodule, not velocity.velocity
    assert fj.velocity.velocity is importlib.import_module("fenicsvoid.jeffery.velocity").velocity


def test_homogenization_mori_tanaka():
    import fenicsvoid.homogenization as fh
    from fenicsvoid.homogenization import mori_tanaka as mt

    assert fh.mori_tanaka_ud is mt.mori_tanaka_ud and fh.Phase is mt.Phase
    # ``mori_tanaka`` is the submodule (its name); the two-step entry point is inside it.
    assert fh.mori_tanaka is mt and callable(fh.mori_tanaka.mori_tanaka)
    c = 0.2
    C_m = fh.isotropic_stiffness(2.55e9, 0.35)
    C_f = fh.isotropic_stiffness(230.0e9, 0.20)
    matrix = fh.Phase(1 - c, C_m, cte=90.1e-6, conductivity=0.175)
    spheres = fh.Phase(c, C_f, cte=-0.61e-6, conductivity=3.06)
    ud = fh.mori_tanaka_ud(matrix, [spheres])
    K, G = fh.isotropic_moduli(ud.stiffness)
    (K_m, G_m), (K_f, G_f) = fh.isotropic_moduli(C_m), fh.isotropic_moduli(C_f)
    hs = fh.hashin_shtrikman([1 - c, c], [K_m, K_f], [G_m, G_f])
    np.testing.assert_allclose([K, G], [hs["K_lower"], hs["G_lower"]], rtol=1e-10)
    full = fh.mori_tanaka.mori_tanaka(matrix, [spheres], np.eye(3) / 3)
    assert isinstance(full, fh.MTResult)
    np.testing.assert_allclose(full.stiffness, ud.stiffness, rtol=1e-8, atol=1e-3)
