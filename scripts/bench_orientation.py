# SPDX-License-Identifier: MIT
"""Benchmark: batched exact-Jacobian Newton against time integration to steady state (issue 3).

Configurations (C_I = 0.01, k = 0.1, κ = 1) in simple shear (``v1 = γ̇x2``) and in a mixed
shear/elongation flow (γ̇/ε̇ = 10, per point ε̇ ∈ [0, 0.1] so that the N points differ):

1. **Newton speed**: :func:`fenicsvoid.orientation.newton.steady_state` from the Table-6.16-type
   guess (tol 1e-10) for FT + IBOF and RSC + ORF at N = 1, 1e2, 1e4, 1e5 (RSC + ORF to 1e4 unless
   ``--full``), and a table of further model × closure pairs at N = 1e4: wall and CPU time,
   iterations (max, mean), failures. Under ``mpirun -n P`` every rank solves N/P points and the
   slowest rank's wall time is reported (the project's parallel model; ``--mpi``).
2. **Time-integration baselines at equal accuracy** (each reports max|Δa| to the Newton root;
   the issue asks for < 1e-8), all from the same guess until ``‖R‖ < 1e-11 γ̇``:

   * ``dop853_model``: batched ``solve_ivp(DOP853, rtol 1e-10, atol 1e-12)`` of ``model.rate``
     (``fenicsvoid.orientation.transient.integrate``, one adaptive step for all N points);
   * ``dop853_fast``: the same with the reduced residual of
     :class:`~fenicsvoid.orientation.reduced.ReducedFT` (or ``ReducedRSC``) as right-hand side —
     the cheapest rate evaluation we have, i.e. the best explicit batched integrator we can
     build; the only baseline also run at N = 1e4 (the others take minutes there);
   * ``bdf_exact``: batched ``solve_ivp(BDF)`` with the exact block-diagonal Jacobian (sparse),
     which takes large steps once the transient has decayed — the best implicit integrator;
   * ``single_point``: one ``solve_ivp(DOP853)`` per point (how a per-point code integrates),
     timed on a few points and reported per point;
   * ``fiberoripy``: the peer library's route (``solve_ivp(RK45)`` of its
     ``integrate_ori_ode`` with its own closure), per point, when it is importable (guarded; it is
     not a dependency of the package). Its closure tables are its own, so its |Δa| to our root
     also measures closure differences.

   Speed-ups are per point: ``(t_baseline/N_baseline)/(t_newton/N_newton)``, with the Newton time
   at the baseline's own N and at the largest N.
3. **Exact vs finite-difference Jacobian** (N = 1e4): time and iterations.
4. **Success rate** from 1,000 random physical initial guesses (uniform eigenvalues on the
   simplex, uniform random frames) per model × closure × flow (``--success-configs``, any of the
   configurations above; ``--success-flows`` SS, mixed, UA), first attempt and with retries,
   iterations, the guess that succeeded and CPU time; every failure is listed in the JSON.
5. ``--million``: 1e6 points of FT + IBOF, peak resident memory and time.

The machine's load average is recorded: the numbers are wall and CPU times of a shared machine.
Writes ``bench.json`` and ``bench.png`` into ``--out`` (default results/bench_orientation).
Usage: .venv/bin/python scripts/bench_orientation.py [--quick] [--full] [--million] [--out DIR]
       mpirun -n 2 .venv/bin/python scripts/bench_orientation.py --mpi [--quick]
"""

import argparse
import json
import os
import resource
import time
import warnings
from pathlib import Path

import numpy as np
from scipy import integrate as scint
from scipy import sparse

from fenicsvoid.orientation import closures, models, newton, transient
from fenicsvoid.orientation.reduced import ReducedFT

warnings.simplefilter("ignore")

CONFIGS = {"FT+IBOF": ("FT", "IBOF", {"C_I": 0.01}),
           "RSC+ORF": ("RSC", "ORF", {"C_I": 0.01, "k": 0.1})}
TABLE = {"FT+ORF": ("FT", "ORF", {"C_I": 0.01}), "FT+NAT1": ("FT", "NAT1", {"C_I": 0.01}),
         "FT+HYB2": ("FT", "HYB2", {"C_I": 0.01}), "FT+VST": ("FT", "VST", {"C_I": 0.01}),
         "SRF+IBOF": ("SRF", "IBOF", {"C_I": 0.01, "k": 0.1}),
         "RSC+IBOF": ("RSC", "IBOF", {"C_I": 0.01, "k": 0.1}),
         "iARD-RPR+IBOF": ("iARD-RPR", "IBOF", {"C_I": 0.0165, "C_M": 0.999, "alpha_R": 0.965}),
         "NEM+IBOF": ("NEM", "IBOF", {"C_I": 0.01, "U0": 0.02})}
IVP_STEADY = 1e-11  # ‖R‖/γ̇ at which the transients stop: |Δa| ≲ ‖J⁻¹‖‖R‖ ≈ 2e-10 here


def make(config):
    mname, clname, params = {**CONFIGS, **TABLE}[config]
    return models.model(mname, closures.closure(clname), **params)


def flows(kind, n):
    """n velocity gradients: SS (v1 = γ̇x2), mixed (SS + ε̇(x2e2 − x1e1), ε̇ ∈ [0, 0.1]) or UA
    (uniaxial elongation along x1, ε̇ = 1: a root with Λ2 = Λ3)."""
    L = np.zeros((n, 3, 3))
    if kind == "UA":
        L[:] = np.diag([1.0, -0.5, -0.5])
        return L
    L[:, 0, 1] = 1.0
    if kind == "mixed":
        eps = np.linspace(0.0, 0.1, n) if n > 1 else np.array([0.1])
        L[:, 0, 0], L[:, 1, 1] = -eps, eps
    return L


class Comm:
    """mpi4py's COMM_WORLD under --mpi, else a one-rank stand-in."""

    def __init__(self, use_mpi):
        self.comm = None
        if use_mpi:
            from mpi4py import MPI

            self.comm = MPI.COMM_WORLD
        self.rank = 0 if self.comm is None else self.comm.rank
        self.size = 1 if self.comm is None else self.comm.size

    def share(self, n):
        """This rank's slice of n points."""
        bounds = np.linspace(0, n, self.size + 1).astype(int)
        return slice(bounds[self.rank], bounds[self.rank + 1])

    def max(self, v):
        return v if self.comm is None else self.comm.allreduce(v, op=_mpi_max())

    def sum(self, v):
        return v if self.comm is None else self.comm.allreduce(v)

    def barrier(self):
        if self.comm is not None:
            self.comm.Barrier()


def _mpi_max():
    from mpi4py import MPI

    return MPI.MAX


def timed(fn, repeat=1, comm=None):
    """(result, best wall s, CPU s of that run); with comm, the slowest rank's times."""
    best = (np.inf, np.inf)
    out = None
    for _ in range(repeat):
        if comm is not None:
            comm.barrier()
        c0, t0 = time.process_time(), time.perf_counter()
        out = fn()
        t, c = time.perf_counter() - t0, time.process_time() - c0
        if comm is not None:
            t, c = comm.max(t), comm.max(c)
        if t < best[0]:
            best = (t, c)
    return out, best[0], best[1]


def newton_row(config, kind, n, comm, repeat=1):
    model = make(config)
    L = flows(kind, n)[comm.share(n)]
    res, t, c = timed(lambda: newton.steady_state(model, L, stability=False), repeat, comm)
    conv = comm.sum(int(res.converged.sum()))
    it_max = comm.max(int(res.iterations.max(initial=0)))
    it_sum = comm.sum(int(res.iterations.sum()))
    return res, {"config": config, "flow": kind, "N": n, "ranks": comm.size, "newton_s": t,
                 "newton_cpu_s": c, "newton_per_point_s": t / n, "converged": conv,
                 "failures": n - conv, "iterations_max": it_max,
                 "iterations_mean": it_sum / n}


# ------------------------------------------------------------------- time-integration baselines


def _ivp(rhs, x0, t_end, scale, method, jac=None):
    """solve_ivp on flattened unknowns until max ‖R‖/s < IVP_STEADY; returns (x, evaluations)."""
    N, n = x0.shape
    count = [0]

    def f(t, y):
        count[0] += 1
        return rhs(y.reshape(N, n)).ravel()

    def event(t, y):
        return float(np.max(np.linalg.norm(rhs(y.reshape(N, n)), axis=-1) / scale)) - IVP_STEADY
    event.terminal, event.direction = True, -1
    sol = scint.solve_ivp(f, (0.0, t_end), x0.ravel(), method=method, rtol=1e-10, atol=1e-12,
                          events=event, jac=jac)
    y = sol.y_events[0][0] if sol.t_events[0].size else sol.y[:, -1]
    return y.reshape(N, n), count[0] + (sol.njev if jac is not None else 0)


def baseline_rows(config, kind, n, a_newton):
    """Every time-integration baseline at n points (see module docstring)."""
    model = make(config)
    L = flows(kind, n)
    a0 = newton.table_6_16_guess(L)
    x0 = newton.to_unknowns(a0)
    scale = newton._flow_scale(L)
    rows = []

    def add(name, fn, points=n, ref=a_newton):
        (x, evals), t, c = timed(fn)
        a = newton.from_unknowns(x, 3)
        rows.append({"config": config, "flow": kind, "baseline": name, "N": points,
                     "seconds": t, "cpu_s": c, "per_point_s": t / points, "evaluations": evals,
                     "max_abs_difference": float(np.abs(a - ref[:points]).max())})
        print(f"  {name:13s} N={points:>5d}  {t:9.3f} s  ({t / points:.3e} s/point, "
              f"{evals} evaluations)  |Δa| = {rows[-1]['max_abs_difference']:.1e}", flush=True)

    t_end = 2e4
    big = n > 100  # at large N only the cheapest batched integrator (the others take minutes)
    if not big:
        add("dop853_model", lambda: (lambda tr: (newton.to_unknowns(tr.a[-1]), tr.n_evaluations))(
            transient.integrate(model, L, a0, t_end, steady_tol=IVP_STEADY)))
    system = ReducedFT.build(model, L)
    if system is not None:
        add("dop853_fast", lambda: _ivp(system.residual, x0, t_end, scale, "DOP853"))

        def jac(t, y):
            _, J, _ = system.linearise(y.reshape(n, -1))
            return sparse.block_diag(list(J), format="csc")

        if not big:
            add("bdf_exact", lambda: _ivp(system.residual, x0, t_end, scale, "BDF", jac))
    if big:
        return rows
    k = min(n, 5)
    one = [ReducedFT.build(model, L[i]) for i in range(k)]

    def single():
        xs, ev = [], 0
        for i in range(k):
            if one[i] is not None:
                x, e = _ivp(one[i].residual, x0[i:i + 1], t_end, scale[i:i + 1], "DOP853")
            else:
                f = transient._rhs(model, L[i])
                x, e = _ivp(f, x0[i:i + 1], t_end, scale[i:i + 1], "DOP853")
            xs.append(x[0])
            ev += e
        return np.array(xs), ev

    add("single_point", single, points=k)
    peer = fiberoripy_route(config, L[:k], a0[:k], scale[:k])
    if peer is not None:
        add("fiberoripy", peer, points=k)
    return rows


def fiberoripy_route(config, L, a0, scale):
    """Per-point solve_ivp of fiberoripy's ODE (guarded import); None if not importable."""
    try:
        from fiberoripy import closures as fcl
        from fiberoripy import orientation as fori
    except ImportError:
        return None
    mname, clname, params = {**CONFIGS, **TABLE}[config]
    if (mname, clname) == ("FT", "IBOF"):
        ode, kw, clo = fori.folgar_tucker_ode, {"xi": 1.0, "Ci": params["C_I"]}, "IBOF"
    elif (mname, clname) == ("RSC", "ORF"):
        ode, kw, clo = fori.rsc_ode, {"xi": 1.0, "Ci": params["C_I"], "kappa": params["k"]}, "ORF"
    else:
        return None

    def run():
        xs, ev = [], 0
        for i in range(L.shape[0]):
            Li = L[i]
            count = [0]

            def f(t, y, Li=Li, count=count):
                count[0] += 1
                return fori.integrate_ori_ode(t, y, lambda t: Li,
                                              lambda a: fcl.compute_closure(a, clo), ode, kw)

            def event(t, y, f=f):
                return float(np.linalg.norm(newton.to_unknowns(f(t, y).reshape(1, 3, 3)))
                             / scale[i]) - IVP_STEADY
            event.terminal, event.direction = True, -1
            sol = scint.solve_ivp(f, (0.0, 2e4), a0[i].ravel(), method="RK45", rtol=1e-10,
                                  atol=1e-12, events=event)
            y = sol.y_events[0][0] if sol.t_events[0].size else sol.y[:, -1]
            xs.append(newton.to_unknowns(y.reshape(3, 3)))
            ev += count[0]
        return np.array(xs), ev
    return run


# ------------------------------------------------------------------------------ other sections


def bench_jacobian(n):
    rows = []
    for cname in CONFIGS:
        model = make(cname)
        L = flows("mixed", n)
        for jac in ("exact", "fd"):
            res, t, c = timed(lambda jac=jac, L=L: newton.steady_state(
                model, L, jacobian=jac, stability=False))
            rows.append({"config": cname, "jacobian": jac, "N": n, "seconds": t, "cpu_s": c,
                         "iterations_max": int(res.iterations.max()),
                         "iterations_mean": float(res.iterations.mean()),
                         "converged": int(res.converged.sum())})
            print(f"{cname:8s} {jac:5s} Jacobian N={n}: {t:.3f} s (CPU {c:.3f} s), iterations "
                  f"≤ {rows[-1]['iterations_max']}, {rows[-1]['converged']}/{n} converged",
                  flush=True)
    return rows


def bench_success(n_guesses, seed=0, configs=tuple(CONFIGS), kinds=("SS", "mixed")):
    rng = np.random.default_rng(seed)
    lam = rng.dirichlet(np.ones(3), size=n_guesses)
    q, _ = np.linalg.qr(rng.normal(size=(n_guesses, 3, 3)))
    a0 = np.einsum("nij,nj,nkj->nik", q, lam, q)
    a0 = 0.5 * (a0 + np.swapaxes(a0, -1, -2))
    rows = []
    for cname in configs:
        model = make(cname)
        for kind in kinds:
            L = flows(kind, 1)[0]
            c0, t0 = time.process_time(), time.perf_counter()
            first = newton.steady_state(model, L, a0, retries=False, stability=False)
            final = newton.steady_state(model, L, a0)
            wall, cpu = time.perf_counter() - t0, time.process_time() - c0
            ref = newton.steady_state(model, L).a[0]
            same = np.abs(final.a - ref).max(axis=(1, 2)) < 1e-8
            bad = np.flatnonzero(~final.converged)
            ok = first.converged
            rows.append({"config": cname, "flow": kind, "guesses": n_guesses,
                         "seconds_both_runs": wall, "cpu_s_both_runs": cpu,
                         "first_attempt_success": float(first.converged.mean()),
                         "final_success": float(final.converged.mean()),
                         "same_root_fraction": float(same.mean()),
                         "iterations_mean": (float(first.iterations[ok].mean()) if ok.any()
                                             else None),
                         "iterations_max": int(first.iterations[ok].max()) if ok.any() else None,
                         "iterations_with_retries_mean": float(final.total_iterations.mean()),
                         "guess_used": {g: int(c) for g, c in zip(
                             *np.unique(final.guess[final.converged], return_counts=True),
                             strict=True)},
                         "first_attempt_failures": {s: int(c) for s, c in zip(
                             *np.unique(first.status[~first.converged], return_counts=True),
                             strict=True)},
                         "failures": [{"guess": int(i), "status": final.status[i],
                                       "reason": final.reason[i]} for i in bad],
                         "other_roots": [{"guess": int(i), "a": final.a[i].tolist(),
                                          "growth_rate": float(final.growth_rate[i])}
                                         for i in np.flatnonzero(final.converged & ~same)]})
            r = rows[-1]
            its = (f"iterations mean {r['iterations_mean']:.1f} max {r['iterations_max']}"
                   if ok.any() else "no first-attempt success")
            print(f"{cname:14s} {kind:5s} {n_guesses} random guesses: first attempt "
                  f"{100 * r['first_attempt_success']:.1f} %, with retries "
                  f"{100 * r['final_success']:.1f} %, same root "
                  f"{100 * r['same_root_fraction']:.1f} %, {its}; {cpu:.2f} s CPU "
                  f"({wall:.2f} s wall); first-attempt failures {r['first_attempt_failures']}, "
                  f"final failures {len(r['failures'])}", flush=True)
    return rows


def bench_million():
    model = make("FT+IBOF")
    L = flows("mixed", 1_000_000)
    before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    res, t, c = timed(lambda: newton.steady_state(model, L, stability=False))
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    row = {"N": 1_000_000, "seconds": t, "cpu_s": c, "converged": int(res.converged.sum()),
           "iterations_max": int(res.iterations.max()), "peak_rss_mib": peak / 1024,
           "rss_before_mib": before / 1024,
           "result_mib": sum(v.nbytes for v in vars(res).values()
                             if isinstance(v, np.ndarray)) / 2**20}
    print(f"FT+IBOF 1e6 points: {t:.1f} s (CPU {c:.1f} s), {row['converged']} converged, peak "
          f"RSS {row['peak_rss_mib']:.0f} MiB (inputs and result {row['result_mib']:.0f} MiB)",
          flush=True)
    return row


def figure(speed, baselines, success, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.3))
    labelled = set()
    for n, (cname, kind) in enumerate([(c, k) for c in CONFIGS for k in ("SS", "mixed")]):
        rows = [r for r in speed if r["config"] == cname and r["flow"] == kind]
        if rows:
            ax1.loglog([r["N"] for r in rows], [r["newton_s"] for r in rows], "o-",
                       color=f"C{n}", label=f"Newton {cname} {kind}")
        for m, name in enumerate(("dop853_model", "dop853_fast", "bdf_exact", "single_point",
                                  "fiberoripy")):
            b = [r for r in baselines if r["config"] == cname and r["flow"] == kind
                 and r["baseline"] == name]
            if b:
                ax1.loglog([r["N"] for r in b], [r["seconds"] for r in b], "sdv^x"[m],
                           color=f"C{n}", mfc="none",
                           label=None if name in labelled else f"{name} (marker)")
                labelled.add(name)
    ax1.set_xlabel("points N")
    ax1.set_ylabel("wall time (s)")
    ax1.set_title("steady state at max|Δa| < 1e-8 (open: time integration)")
    ax1.grid(alpha=0.3, which="both")
    ax1.legend(fontsize=6)
    labels = [f"{r['config']}\n{r['flow']}" for r in success]
    x = np.arange(len(success))
    ax2.bar(x - 0.2, [100 * r["first_attempt_success"] for r in success], 0.4,
            label="first attempt")
    ax2.bar(x + 0.2, [100 * r["final_success"] for r in success], 0.4, label="with retries")
    ax2.set_xticks(x, labels, fontsize=8 if len(success) <= 6 else 5,
                   rotation=0 if len(success) <= 6 else 90)
    ax2.set_ylabel("success from random guesses (%)")
    ax2.set_ylim(0, 105)
    ax2.legend(loc="lower right")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="results/bench_orientation")
    parser.add_argument("--quick", action="store_true", help="N ≤ 1e4, 200 random guesses")
    parser.add_argument("--full", action="store_true", help="RSC + ORF also at N = 1e5")
    parser.add_argument("--million", action="store_true", help="1e6 points of FT + IBOF")
    parser.add_argument("--mpi", action="store_true", help="Newton speed only, N split by rank")
    parser.add_argument("--baseline-n", type=int, nargs="*", default=[1, 100, 10_000])
    parser.add_argument("--configs", nargs="*", default=list(CONFIGS), choices=list(CONFIGS))
    parser.add_argument("--flows", nargs="*", default=["SS", "mixed"], choices=["SS", "mixed"])
    parser.add_argument("--sizes", type=int, nargs="*", default=None,
                        help="Newton sizes (default 1, 1e2, 1e4, 1e5; --quick: to 1e4)")
    parser.add_argument("--no-table", action="store_true", help="skip the model × closure table")
    parser.add_argument("--jacobian-n", type=int, default=None, help="0 skips the section")
    parser.add_argument("--guesses", type=int, default=None, help="0 skips the section")
    parser.add_argument("--success-configs", nargs="*", default=list(CONFIGS),
                        choices=list(CONFIGS) + list(TABLE),
                        help="model × closure pairs of the random-guess study")
    parser.add_argument("--success-flows", nargs="*", default=["SS", "mixed"],
                        choices=["SS", "mixed", "UA"], help="flows of the random-guess study")
    parser.add_argument("--tag", default="", help="suffix of the JSON/PNG file names")
    args = parser.parse_args(argv)
    comm = Comm(args.mpi)
    root = comm.rank == 0
    sizes = args.sizes or ([1, 100, 10_000] if args.quick else [1, 100, 10_000, 100_000])
    load = os.getloadavg()
    info = {"load_average_1_5_15min": load, "cpus": os.cpu_count(), "ranks": comm.size}
    if root:
        print(f"load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f} on {os.cpu_count()} "
              f"CPUs; {comm.size} rank(s)", flush=True)
    try:
        import fiberoripy

        peer = f"fiberoripy {getattr(fiberoripy, '__version__', '?')} (per-point solve_ivp)"
    except ImportError:
        peer = "not installed: the peer comparison is skipped"
    speed, baselines = [], []
    for cname in args.configs:
        for kind in args.flows:
            for n in sizes:
                if cname == "RSC+ORF" and n > 10_000 and not args.full:
                    continue
                res, row = newton_row(cname, kind, n, comm, repeat=3 if n <= 100 else 1)
                speed.append(row)
                if root:
                    print(f"{cname:8s} {kind:5s} N={n:>6d}  Newton {row['newton_s']:8.3f} s "
                          f"(CPU {row['newton_cpu_s']:.3f} s, it ≤ {row['iterations_max']}, "
                          f"{row['failures']} failures)", flush=True)
                if root and not args.mpi and n in args.baseline_n:
                    baselines += baseline_rows(cname, kind, n, res.a)
    table = []
    for cname in [] if args.no_table else TABLE:
        _, row = newton_row(cname, "mixed", 10_000, comm)
        table.append(row)
        if root:
            print(f"{cname:14s} mixed N=10000  Newton {row['newton_s']:7.3f} s (CPU "
                  f"{row['newton_cpu_s']:.3f} s, it ≤ {row['iterations_max']}, mean "
                  f"{row['iterations_mean']:.1f}, {row['failures']} failures)", flush=True)
    if args.mpi:
        if root:
            out = Path(args.out)
            out.mkdir(parents=True, exist_ok=True)
            with open(out / f"bench_mpi{comm.size}.json", "w", encoding="utf-8") as f:
                json.dump({"info": info, "speed": speed, "table": table}, f, indent=1)
            print(f"wrote {out / f'bench_mpi{comm.size}.json'}")
        return
    for r in baselines:  # per-point speed-up of Newton, at the baseline's N and at the largest N
        same = [s for s in speed if s["config"] == r["config"] and s["flow"] == r["flow"]]
        at_n = min(same, key=lambda s: abs(s["N"] - r["N"]))
        big = max(same, key=lambda s: s["N"])
        r["speedup_per_point_same_N"] = r["per_point_s"] / at_n["newton_per_point_s"]
        r["speedup_per_point_largest_N"] = r["per_point_s"] / big["newton_per_point_s"]
        # the same on CPU time (the wall times of a shared machine fluctuate with its load)
        r["cpu_speedup_per_point_same_N"] = (r["cpu_s"] / r["N"]) / (at_n["newton_cpu_s"]
                                                                     / at_n["N"])
        r["cpu_speedup_per_point_largest_N"] = (r["cpu_s"] / r["N"]) / (big["newton_cpu_s"]
                                                                        / big["N"])
        r["newton_largest_N"] = big["N"]
    jn = args.jacobian_n if args.jacobian_n is not None else (1000 if args.quick else 10_000)
    ng = args.guesses if args.guesses is not None else (200 if args.quick else 1000)
    jac = bench_jacobian(jn) if jn else []
    success = bench_success(ng, configs=args.success_configs,
                            kinds=args.success_flows) if ng else []
    million = bench_million() if args.million else None
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    with open(out / f"bench{args.tag}.json", "w", encoding="utf-8") as f:
        json.dump({"info": info, "speed": speed, "table": table, "baselines": baselines,
                   "jacobian": jac, "success": success, "million": million, "fiberoripy": peer},
                  f, indent=1, default=str)
    figure(speed, baselines, success, out / f"bench{args.tag}.png")
    print("\nper-point speed-up of Newton over time integration (equal accuracy):")
    for r in baselines:
        print(f"  {r['config']:8s} {r['flow']:5s} {r['baseline']:13s} N={r['N']:>5d}: wall "
              f"{r['speedup_per_point_same_N']:8.0f}× (CPU "
              f"{r['cpu_speedup_per_point_same_N']:8.0f}×) at the same N, wall "
              f"{r['speedup_per_point_largest_N']:8.0f}× (CPU "
              f"{r['cpu_speedup_per_point_largest_N']:8.0f}×) against Newton at N = "
              f"{r['newton_largest_N']}  (|Δa| = {r['max_abs_difference']:.1e})")
    print(f"fiberoripy: {peer}")
    print(f"wrote {out / f'bench{args.tag}.json'} and {out / f'bench{args.tag}.png'}")


if __name__ == "__main__":
    main()
