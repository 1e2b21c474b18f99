# SPDX-License-Identifier: MIT
"""Print our Mori–Tanaka numbers beside spec 04's tables (§3.7, §4 Tables 4.3, 4.6, 4.9, 4.12).

Inputs (spec 04 §3.7): Table 4.1 phases (isotropic T300 fibre, ABS matrix), ROI-level
``θ_f = 6.65 %``, ``θ_v = 12.27 %`` (porous) or 0 (non-porous, ``θ_m = 1 − θ_f``), the ROI-II
orientation tensor ``a^II`` (L1355), the corrected Weibull aspect-ratio law (shape 1.65, scale
22.72; 64 Gauss bins on (0, 150]), voids as zero-stiffness, zero-conductivity spheres.

Three references per quantity:

* ``spec``: the spec author's own numpy run (§3.7), which our code is meant to reproduce;
* ``diss``: the dissertation's ROI-level MT (Table 4.3) — closure, bins and void properties are
  unstated there, so only an approximate match is possible (spec §3.7);
* the per-realization MT means of Tables 4.6/4.9/4.12 (RVE-II column) use per-realization
  descriptors (L1442) and are shown for orientation only.

Also: the Table 4.3 FE rows pushed through the post-processing (eq. 4.21, §2.11), beside
Tables 4.4 and 4.6 (spec §4 "R cross-checks").

Usage: .venv/bin/python scripts/reproduce_ch4_tables.py [--closure HYB1] [--bins 64] [--json F]
"""

import argparse
import json

import numpy as np

from fenicsvoid.homogenization import effective, mori_tanaka, tensors

E_M, NU_M, ALPHA_M, KAPPA_M = 2.55e9, 0.35, 90.1e-6, 0.175
E_F, NU_F, ALPHA_F, KAPPA_F = 230.0e9, 0.20, -0.61e-6, 3.060
A_II = np.array([[0.32, 0.04, 0.12], [0.04, 0.17, -0.02], [0.12, -0.02, 0.51]])
THETA_F, THETA_V = 0.0665, 0.1227
LABELS = ["C11", "C22", "C33", "C44", "C55", "C66", "C12", "C13", "C23"]

SPEC = {  # spec 04 §3.7
    "a": {"C": [1.35, 1.18, 1.57, 1.49, 1.61, 1.34, 1.19, 1.33, 1.26], "E": 1.45,
          "alpha": 0.77, "kappa": 1.39},
    "b": {"C": [0.98, 0.84, 1.18, 1.24, 1.36, 1.10, 0.75, 0.85, 0.79], "E": 1.18,
          "alpha": 0.76, "kappa": 1.19},
}
DISS = {  # Table 4.3 MT rows; Tables 4.6, 4.9, 4.12 MT RVE-II (per-realization means)
    "a": {"C": [1.36, 1.21, 1.61, 1.44, 1.71, 1.37, 1.18, 1.32, 1.21], "E": 1.41,
          "alpha": 0.82, "kappa": 1.38},
    "b": {"C": [0.99, 0.87, 1.21, 1.20, 1.45, 1.13, 0.74, 0.83, 0.75], "E": 1.16,
          "alpha": 0.81, "kappa": 1.22},
}
FE_43 = {
    "a": ([1.34, 1.28, 1.51, 1.51, 1.79, 1.49, 1.20, 1.33, 1.21],
          [1.42, 1.41, 1.65, 1.51, 1.79, 1.49, 0.78, 0.93, 0.98], 1.52),
    "b": ([0.98, 0.89, 1.15, 1.21, 1.48, 1.18, 0.75, 0.89, 0.77],
          [1.12, 1.07, 1.35, 1.21, 1.48, 1.18, 0.78, 0.93, 0.98], 1.20),
}


def run_mt(porous, closure="HYB1", bins=64):
    """Our MT for the ROI-II set-up; returns normalised Cbar (9) and E, α, κ magnitudes."""
    C_m = tensors.isotropic_stiffness(E_M, NU_M)
    C_f = tensors.isotropic_stiffness(E_F, NU_F)
    a, w = mori_tanaka.weibull_bins(n=bins)
    fib = mori_tanaka.Phase(THETA_F, C_f, ALPHA_F, KAPPA_F, aspect_ratio=a, weights=w)
    tv = THETA_V if porous else 0.0
    inc = [fib] + ([mori_tanaka.void_phase(tv)] if porous else [])
    mat = mori_tanaka.Phase(1 - THETA_F - tv, C_m, ALPHA_M, KAPPA_M)
    r = mori_tanaka.mori_tanaka(mat, inc, A_II, closure=closure)
    s = effective.scalar_magnitudes(r.stiffness, r.cte, r.conductivity)
    m = effective.scalar_magnitudes(C_m, ALPHA_M * np.eye(3), KAPPA_M * np.eye(3))
    return {"C": effective.normalise_by_matrix(r.stiffness, C_m).tolist(),
            "E": s["E"] / m["E"], "alpha": s["alpha"] / m["alpha"],
            "kappa": s["kappa"] / m["kappa"],
            "alpha_diag": (np.diag(r.cte) / ALPHA_M).tolist(),
            "kappa_diag": (np.diag(r.conductivity) / KAPPA_M).tolist()}


def post_process_table_4_3(case):
    """Table 4.3 FE row → engineering constants (Table 4.4 order) and Ebar_eff (Table 4.6)."""
    C_m = tensors.isotropic_stiffness(E_M, NU_M)
    G_m = C_m[3, 3]
    row, _, _ = FE_43[case]
    v = np.array(row) * np.array([C_m[0, 0]] * 3 + [G_m] * 3 + [C_m[0, 1]] * 3)
    C = np.diag(np.r_[v[:6]])
    C[0, 1] = C[1, 0] = v[6]
    C[0, 2] = C[2, 0] = v[7]
    C[1, 2] = C[2, 1] = v[8]
    ec = effective.engineering_constants(C)
    ours = [ec["E1"] / E_M, ec["E2"] / E_M, ec["E3"] / E_M, ec["G23"] / G_m, ec["G13"] / G_m,
            ec["G12"] / G_m, ec["nu23"] / NU_M, ec["nu13"] / NU_M, ec["nu12"] / NU_M]
    Eeff = effective.scalar_magnitudes(C)["E"] / effective.scalar_magnitudes(C_m)["E"]
    return ours, Eeff


def main(argv=None):
    """Print the comparison; optionally write it as JSON."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--closure", default="HYB1")
    parser.add_argument("--bins", type=int, default=64)
    parser.add_argument("--json", default=None)
    args = parser.parse_args(argv)
    out = {}
    for case, porous in (("a", False), ("b", True)):
        ours = run_mt(porous, args.closure, args.bins)
        out[case] = ours
        title = "non-porous (a)" if case == "a" else "porous (b)"
        print(f"\nMori–Tanaka, ROI-II, {title}, closure {args.closure}, {args.bins} bins")
        print(f"{'':8s}{'ours':>8s}{'spec':>8s}{'Δspec':>8s}{'diss':>8s}{'Δdiss %':>9s}")
        for i, lab in enumerate(LABELS):
            o, s, d = ours["C"][i], SPEC[case]["C"][i], DISS[case]["C"][i]
            print(f"{lab:8s}{o:8.3f}{s:8.2f}{o - s:+8.3f}{d:8.2f}{100 * (o / d - 1):+9.1f}")
        for key, lab in (("E", "Ebar"), ("alpha", "abar"), ("kappa", "kbar")):
            o, s, d = ours[key], SPEC[case][key], DISS[case][key]
            print(f"{lab:8s}{o:8.3f}{s:8.2f}{o - s:+8.3f}{d:8.2f}{100 * (o / d - 1):+9.1f}"
                  "   (diss: Tables 4.6/4.9/4.12 MT, RVE-II)")
        print("alpha_ii/alpha_m", np.round(ours["alpha_diag"], 3),
              " kappa_ii/kappa_m", np.round(ours["kappa_diag"], 3))
    print("\nTable 4.3 FE → eq. 4.21 / §2.11 (Table 4.4 RVE-II, Table 4.6 RVE-II)")
    names = ["E11", "E22", "E33", "G23", "G13", "G12", "nu23", "nu13", "nu12"]
    for case in ("a", "b"):
        ours, Eeff = post_process_table_4_3(case)
        _, ref, Eref = FE_43[case]
        print(f"({case}) " + "  ".join(f"{n} {o:.2f}/{r:.2f}" for n, o, r in
                                       zip(names, ours, ref, strict=True))
              + f"  Eeff {Eeff:.2f}/{Eref:.2f}"
              + ("   [(b) ν of Table 4.4 copied from (a), E9]" if case == "b" else ""))
        out[f"post_{case}"] = {"constants": ours, "E_eff": Eeff}
    if args.json:
        with open(args.json, "w") as f:
            json.dump(out, f, indent=1)


if __name__ == "__main__":
    main()
