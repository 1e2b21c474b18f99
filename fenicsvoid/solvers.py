# SPDX-License-Identifier: MIT
"""PETSc KSP and SNES set-up from option dicts, with diagnostics when a solve fails (STYLE §6–7).

Every solver gets an explicit, unique options prefix ``fenicsvoid_<scene>_<solver>_``. Its
options are the module defaults, updated with the user's dict, with ``*_error_if_not_converged``
on; they are written into the global ``PETSc.Options()`` database under the prefix and read by
``setFromOptions()``. They stay there until the next :func:`configure` under the same prefix,
which first removes every option left under it, so nothing leaks from one solver into the next
of the same name: options read only at set-up (MUMPS' ``mat_mumps_icntl_*`` in the symbolic
factorisation, GAMG's ``mg_levels_*``, fieldsplit sub-solvers, an SNES's inner solver at its
first solve) would otherwise be silently ignored.

Choices left open by the spec and the style guide:

* Default linear solver: a direct LU by MUMPS when PETSc has it, else SuperLU_dist, else PETSc's
  own (serial) LU. MUMPS' ordering is left at its default (Debian's MUMPS has PORD, spec §10).
* Default SNES: ``newtonls`` with the backtracking line search ``bt``, rtol 1e-10, atol 1e-10
  (the FEA problems are non-dimensional, so the residual is O(1); below ~1e-12 it is rounding),
  at most 50 iterations (spec 05 §5: newtonls + bt, MUMPS, rtol 1e-10).
* A failed solve raises :class:`RuntimeError` carrying the solver's prefix, PETSc's converged
  reason (its name) and the iteration count, on every rank (KSP/SNES reasons are collective).
"""

from petsc4py import PETSc

__all__ = ["SolverError", "default_direct_options", "default_snes_options", "check_collective",
           "saddle_point_options", "saddle_point_solver", "check_ksp", "check_snes",
           "clear_options", "configure", "linear_solver", "nonlinear_solver", "prefix", "solve",
           "solve_nonlinear"]


class SolverError(RuntimeError):
    """A PETSc solve that did not converge: prefix, reason and iterations in the message."""


def prefix(scene, solver):
    """The options prefix ``fenicsvoid_<scene>_<solver>_`` (STYLE §6)."""
    for name, text in (("scene", scene), ("solver", solver)):
        if not text.replace("_", "").isalnum():
            raise ValueError(f"{name}: expected letters, digits and '_', found {text!r}")
    return f"fenicsvoid_{scene}_{solver}_"


def _lu_package():
    for package in ("mumps", "superlu_dist"):
        if PETSc.Sys.hasExternalPackage(package):
            return package
    return "petsc"


def default_direct_options():
    """Options of a direct solve: ``preonly`` + LU by MUMPS or SuperLU_dist (by availability)."""
    opts = {"ksp_type": "preonly", "pc_type": "lu",
            "pc_factor_mat_solver_type": _lu_package(), "ksp_error_if_not_converged": True}
    if opts["pc_factor_mat_solver_type"] == "mumps":
        # more working space than MUMPS' estimate: saddle points with pivoting need it
        opts["mat_mumps_icntl_14"] = 80
    return opts


def default_snes_options():
    """Options of a Newton solve with a direct inner solve (spec 05 §5)."""
    opts = {"snes_type": "newtonls", "snes_linesearch_type": "bt", "snes_rtol": 1e-10,
            "snes_atol": 1e-10, "snes_stol": 0.0, "snes_max_it": 50,
            "snes_error_if_not_converged": True}
    opts.update(default_direct_options())
    return opts


def _value(value):
    if isinstance(value, bool):
        return "true" if value else "false"
    return value


def clear_options(options_prefix):
    """Remove every option under ``options_prefix`` from the global PETSc database."""
    database = PETSc.Options()
    for key in list(database.getAll()):
        if key.startswith(options_prefix):
            del database[key]


def configure(obj, options_prefix, defaults, user=None):
    """Set a KSP or SNES from options under a prefix (kept until the prefix is configured again).

    Args:
        obj: a ``PETSc.KSP`` or ``PETSc.SNES``.
        options_prefix: e.g. from :func:`prefix`.
        defaults: the module's default options (copied, not modified).
        user: the user's options (override the defaults); None for none.

    Returns:
        The options applied (dict).
    """
    opts = _write_options(obj, options_prefix, defaults, user)
    obj.setFromOptions()
    if isinstance(obj, PETSc.SNES):
        obj.getKSP().setFromOptions()
        obj.getKSP().getPC().setFromOptions()
    return opts


def _write_options(obj, options_prefix, defaults, user):
    """Defaults + user options under ``options_prefix`` in the database, stale ones cleared.

    Every ``*error_if_not_converged`` is forced on (a silent non-convergence is never wanted).
    Returns the options written (dict); :func:`configure` then calls ``setFromOptions``.
    """
    opts = dict(defaults)
    opts.update(user or {})
    for key in list(opts):
        if key.endswith("error_if_not_converged"):
            opts[key] = True
    clear_options(options_prefix)
    database = PETSc.Options()
    obj.setOptionsPrefix(options_prefix)
    for key, value in opts.items():
        database[f"{options_prefix}{key}"] = _value(value)
    return opts


def _reason_name(cls, reason):
    for name in dir(cls):
        if not name.startswith("_") and getattr(cls, name) == reason:
            return name
    return str(reason)


def check_ksp(ksp):
    """Raise :class:`SolverError` unless the KSP converged (reason > 0).

    Args:
        ksp: a solved ``PETSc.KSP``.

    Raises:
        SolverError: with the prefix, reason name and iteration count.
    """
    reason = ksp.getConvergedReason()
    if reason <= 0 and not (reason == 0 and ksp.getType() == "preonly"):
        name = _reason_name(PETSc.KSP.ConvergedReason, reason)
        raise SolverError(f"linear solve {ksp.getOptionsPrefix()} did not converge: reason "
                          f"{name} ({reason}) after {ksp.getIterationNumber()} iterations")


def solve_nonlinear(snes, x):
    """Run a SNES from the initial guess x and check its converged reason."""
    try:
        snes.solve(None, x)
    except PETSc.Error as err:
        raise SolverError(f"nonlinear solve {snes.getOptionsPrefix()} failed: reason "
                          f"{_reason_name(PETSc.SNES.ConvergedReason, snes.getConvergedReason())}"
                          f" after {snes.getIterationNumber()} Newton iterations (PETSc error "
                          f"{err.ierr})") from None
    check_snes(snes)


def check_snes(snes):
    """Raise :class:`SolverError` unless the SNES converged (reason > 0).

    Args:
        snes: a solved ``PETSc.SNES``.

    Raises:
        SolverError: with the prefix, reason name and Newton iteration count.
    """
    reason = snes.getConvergedReason()
    if reason <= 0:
        name = _reason_name(PETSc.SNES.ConvergedReason, reason)
        raise SolverError(f"nonlinear solve {snes.getOptionsPrefix()} did not converge: reason "
                          f"{name} ({reason}) after {snes.getIterationNumber()} Newton "
                          "iterations")


def linear_solver(A, comm, options_prefix, options=None):
    """A KSP for the operator A, direct LU by default (:func:`default_direct_options`).

    Args:
        A: assembled ``PETSc.Mat``.
        comm: the communicator of A.
        options_prefix: explicit prefix (:func:`prefix`).
        options: user options overriding the defaults.

    Returns:
        The configured ``PETSc.KSP`` (call ``ksp.setUp()`` to factorise).
    """
    ksp = PETSc.KSP().create(comm)
    ksp.setOperators(A)
    configure(ksp, options_prefix, _without_factor_options(default_direct_options(), options),
              options)
    return ksp


def _without_factor_options(defaults, user):
    """The direct defaults without their factorisation keys when ``user`` picks another PC.

    Options stay in the database until set-up (:func:`configure`); factor keys a Krylov
    solver never reads would be reported by PETSc as unused.
    """
    if (user or {}).get("pc_type", defaults.get("pc_type")) in ("lu", "cholesky"):
        return defaults
    return {k: v for k, v in defaults.items()
            if not k.startswith(("pc_factor_", "mat_mumps_", "mat_superlu_"))}


def solve(ksp, b, x):
    """Solve ``A x = b`` and check the converged reason (PETSc errors become SolverError)."""
    try:
        ksp.solve(b, x)
    except PETSc.Error as err:
        raise SolverError(f"linear solve {ksp.getOptionsPrefix()} failed: reason "
                          f"{_reason_name(PETSc.KSP.ConvergedReason, ksp.getConvergedReason())}"
                          f" after {ksp.getIterationNumber()} iterations (PETSc error "
                          f"{err.ierr})") from None
    check_ksp(ksp)


def nonlinear_solver(comm, options_prefix, options=None):
    """A SNES (Newton, backtracking, direct inner solve) configured under a prefix.

    The caller sets the function and Jacobian (``setFunction``/``setJacobian``) before
    solving. The inner KSP reads the same prefix (``<prefix>ksp_type`` ...).

    Args:
        comm: communicator.
        options_prefix: explicit prefix (:func:`prefix`).
        options: user options overriding :func:`default_snes_options`.

    Returns:
        The configured ``PETSc.SNES``.
    """
    snes = PETSc.SNES().create(comm)
    configure(snes, options_prefix, default_snes_options(), options)
    return snes


def check_collective(comm, error):
    """Raise the same RuntimeError on every rank if any rank has an error message.

    Args:
        comm: communicator.
        error: this rank's message, or None.

    Raises:
        RuntimeError: with the first rank's message (and its rank), on every rank.
    """
    errors = comm.allgather(error)
    for rank, message in enumerate(errors):
        if message is not None:
            raise RuntimeError(f"rank {rank}: {message}" if comm.size > 1 else message)



def saddle_point_options(velocity_pc="hypre"):
    """Options of an iterative saddle-point solve: MINRES + block-diagonal fieldsplit.

    The velocity block is preconditioned by one AMG V-cycle (``gamg`` with the near-nullspace
    composed on its index set, or ``hypre`` BoomerAMG), the pressure block by Jacobi on the
    (viscosity-weighted) pressure mass matrix that the caller puts in the preconditioning
    matrix. Tolerances are relative to the preconditioned right-hand side.

    Args:
        velocity_pc: ``"gamg"`` or ``"hypre"``.

    Returns:
        dict of options (without prefix); the split names are ``u`` and ``p``.
    """
    opts = {"ksp_type": "minres", "ksp_rtol": 1e-8, "ksp_atol": 1e-30, "ksp_max_it": 2000,
            "ksp_error_if_not_converged": True,
            "pc_type": "fieldsplit", "pc_fieldsplit_type": "additive",
            "fieldsplit_u_ksp_type": "preonly", "fieldsplit_u_pc_type": velocity_pc,
            "fieldsplit_p_ksp_type": "preonly", "fieldsplit_p_pc_type": "jacobi"}
    if velocity_pc == "gamg":
        opts.update({"fieldsplit_u_pc_gamg_type": "agg", "fieldsplit_u_pc_gamg_threshold": 0.02,
                     "fieldsplit_u_pc_gamg_square_graph": 1,
                     "fieldsplit_u_mg_levels_ksp_type": "chebyshev",
                     "fieldsplit_u_mg_levels_pc_type": "jacobi",
                     "fieldsplit_u_mg_levels_ksp_max_it": 2})
    elif velocity_pc == "hypre":
        opts.update({"fieldsplit_u_pc_hypre_type": "boomeramg",
                     "fieldsplit_u_pc_hypre_boomeramg_strong_threshold": 0.5,
                     "fieldsplit_u_pc_hypre_boomeramg_coarsen_type": "HMIS",
                     "fieldsplit_u_pc_hypre_boomeramg_interp_type": "ext+i",
                     "fieldsplit_u_pc_hypre_boomeramg_P_max": 4,
                     "fieldsplit_u_pc_hypre_boomeramg_agg_nl": 1})
    else:
        raise ValueError(f"velocity_pc: expected 'gamg' or 'hypre', found {velocity_pc!r}")
    return opts


def saddle_point_solver(A, P, comm, options_prefix, fields, near_nullspace=None, options=None,
                        velocity_pc="hypre"):
    """An iterative KSP for a saddle point ``A`` with the block preconditioning matrix ``P``.

    The fields are given as PETSc index sets (global rows of A); the first is the velocity,
    whose near-nullspace (e.g. rigid-body modes, in the order of its index set) is composed
    on its index set, where PCFieldSplit passes it on to the velocity block's AMG. The options
    are written as :func:`configure` writes them (kept until the prefix is configured again)
    and the KSP is set up here, since the sub-solvers read their options only then. One set-up
    serves any number of right-hand sides.

    Args:
        A: the assembled operator.
        P: the assembled preconditioning matrix (velocity block and pressure mass matrix).
        comm: the communicator of A.
        options_prefix: explicit prefix (:func:`prefix`).
        fields: ``[("u", is_u), ("p", is_p)]``.
        near_nullspace: a ``PETSc.NullSpace`` of the velocity block, or None.
        options: user options overriding :func:`saddle_point_options`.
        velocity_pc: default velocity preconditioner (``"gamg"`` or ``"hypre"``).

    Returns:
        The set-up ``PETSc.KSP``.
    """
    ksp = PETSc.KSP().create(comm)
    ksp.setOperators(A, P)
    if near_nullspace is not None:
        fields[0][1].compose("nearnullspace", near_nullspace)
    opts = _write_options(ksp, options_prefix, saddle_point_options(velocity_pc), options)
    pc = ksp.getPC()
    pc.setType(opts.get("pc_type", "fieldsplit"))
    if pc.getType() == "fieldsplit":
        pc.setFieldSplitIS(*fields)
    ksp.setFromOptions()
    ksp.setUp()  # PCFieldSplit creates its sub-solvers here, reading their options
    return ksp
