# SPDX-License-Identifier: MIT
"""Benchmark of the micro-CT pipeline (issue 8): in memory, and out of core on dask.

In memory (default): synthetic beads of 128³, 250³, 500³ voxels. For each size: generation time
(not counted), then S3 segmentation + S4–S10 characterisation of the grey volume (the pipeline a
250³ ROI goes through), wall time, peak resident memory of the process, and the error of each
summary metric against the exact ground truth. PoreSpy's region-property route runs on the
same labels when it is importable (it is an optional extra). Prints a table and writes
``bench_microct.json`` and ``bench_microct.png``.

Out of core (``--chunked``): for each size N a bead-scale synthetic volume
(:func:`fenicsvoid.microct.bead.write_bead`, N³ voxels, default fields, seed 0) is written to a
zarr store in the output folder (generation timed apart, not counted). For each number of
workers W the microct scene runs on it as a user runs it: a case file with ``[volume] path`` on
the store's ``grey`` array and ``[compute] engine = "dask"``, ``workers = W``, ``chunk``,
``[maps] block`` (N/8 by default, the default representative-size study), no ROIs, no figures
(``--input slices``: the case reads a folder of TIFF slices, one file per plane, written from the
store's grey array, as a scanner exports them),
run by ``fenicsvoid run CASE --out DIR`` in a subprocess. Measured: the wall time of the command
(import, case check with its one streamed read of the volume, the scene, the results files), the
scene's ``wall_time`` and ``compute.stage_times`` from ``summary.json``, and the peak resident
memory of the process tree (the command and its dask worker and nanny processes: the sum of
their RSS, sampled every 0.2 s; shared pages count once per process, so this overstates the
physical use by the libraries each process maps), with the peaks of the command itself (the dask
client; everything on the synchronous scheduler of W = 1) and of its largest child (a worker),
and the CPU seconds of the tree and the mean number of cores the other jobs of the machine kept
busy meanwhile (the machine may be shared). The truth is the one a ``[bead] shape`` case reports
(``truth``: whole-volume phase fractions of the exact labels, objects placed, and with maps the
largest and RMS block errors of the fraction maps and the correlation of the void-fraction map
with the exact one), computed here from the store's truth and the run's ``maps.npz``. At the
size nearest 250 the in-memory engine (``engine = "memory"``, the same store) runs side by side:
time, memory, and the largest relative difference of the contract keys from the dask run.
``--memory-cap GB`` runs each dask case in a memory cgroup of that size (the command and all its
workers; page cache included, so a volume larger than the cap can only be held out of core) and
records the cgroup's peak, which counts shared pages once, and how often the cap was reached;
it needs a writable memory controller (cgroup v1 or v2: root, or a delegated cgroup).
``--substeps`` turns the case's progress on and times each labelled computation of S3–S10 from
the console lines (each interval also holds the client-side work until the next label). Writes
``bench_microct_chunked.json`` and ``bench_microct_chunked.png`` (wall time and peak memory
against voxels, one line per W); the stores are deleted at the end unless ``--keep``.

Usage: ``.venv/bin/python scripts/bench_microct.py [--sizes 128 250 500] [--out DIR]``, or
``.venv/bin/python scripts/bench_microct.py --chunked [--sizes 256 512 1000] [--workers 1 2]
[--chunk 128] [--block B] [--substeps] [--input zarr|slices] [--memory-cap GB] [--keep]
[--out DIR]``.
"""

import argparse
import json
import re
import resource
import shutil
import time
from pathlib import Path

import numpy as np

from fenicsvoid.microct import analysis, segment, synthetic

KEYS = ("fraction_void_volume_at_fibre_tips", "theta_vf", "theta_vm", "theta_ft",
        "void_equivalent_diameter_mean", "void_sphericity_mean", "fibre_aspect_ratio_mean")


def _peak_mb():
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def run(size, seed=0):
    t0 = time.perf_counter()
    bead = synthetic.synthetic_bead(size=size, seed=seed, noise=0.02)
    t_gen = time.perf_counter() - t0
    truth = analysis.characterise(bead.labels, spacing=1.4e-6, fibres=bead.truth).metrics
    t0 = time.perf_counter()
    seg = segment.segment_phases(bead.grey)
    t_seg = time.perf_counter() - t0
    ch = analysis.characterise(seg.labels, spacing=1.4e-6)
    m = ch.metrics
    t_all = time.perf_counter() - t0
    row = {"size": size, "generate_s": t_gen, "segment_s": t_seg, "pipeline_s": t_all,
           "peak_rss_mb": _peak_mb(), "fibres": m["fibre_count"], "voids": m["void_count"],
           "clusters": m["fibre_clusters"], "stitches": m["fibre_stitches"],
           "errors": {k: float(m[k] - truth[k]) for k in KEYS},
           "fraction_errors": {k: float(m["volume_fractions"][k] - truth["volume_fractions"][k])
                               for k in ("matrix", "fibre", "void")},
           "orientation_error_max": float(np.abs(np.asarray(m["orientation_tensor"])
                                                 - bead.orientation_tensor).max()),
           "truth": {k: float(truth[k]) for k in KEYS}}
    row.update(_porespy_side_by_side(ch.voids.void_label))
    return row


def _porespy_side_by_side(void_label):
    """PoreSpy's ``regionprops_3D`` and ours on the same void labels: time and agreement.

    Both give every void's voxel volume (equal by construction) and a marching-cubes
    sphericity; the difference is the surface-area recipe (ours: level 0.5 on the zero-padded
    crop, :func:`fenicsvoid.microct.metrics.marching_cubes_area`).
    """
    try:
        from porespy.metrics import regionprops_3D
    except ImportError:
        return {"porespy_regionprops_s": None}
    from fenicsvoid.microct import metrics

    t0 = time.perf_counter()
    ours = metrics.component_table(void_label, spacing=1.0, marching_cubes=True)
    t_ours = time.perf_counter() - t0
    t0 = time.perf_counter()
    props = regionprops_3D(void_label)
    theirs = {"volume": np.array([r.volume for r in props], float),
              "sphericity": np.array([r.sphericity for r in props], float)}
    t_ps = time.perf_counter() - t0
    # Voids of a few voxels have Φ_mc > 1 in both recipes (the surface encloses less than the
    # voxel volume V of Eq. 3.4): compare on voids of at least 5³ voxels.
    ok = (np.isfinite(theirs["sphericity"]) & np.isfinite(ours["sphericity_mc"])
          & (ours["voxels"] >= 125))
    rel = np.abs(theirs["sphericity"][ok] / ours["sphericity_mc"][ok] - 1.0)
    return {"porespy_regionprops_s": t_ps, "ours_component_table_mc_s": t_ours,
            "porespy_voids": len(props), "compared_voids_125_voxels_or_more": int(ok.sum()),
            "porespy_volume_max_abs_diff_voxels": float(np.abs(theirs["volume"]
                                                              - ours["voxels"]).max()),
            "porespy_sphericity_mean": float(np.mean(theirs["sphericity"][ok])),
            "ours_sphericity_mc_mean": float(np.mean(ours["sphericity_mc"][ok])),
            "sphericity_rel_diff_median": float(np.median(rel)) if rel.size else None,
            "sphericity_rel_diff_max": float(rel.max()) if rel.size else None}


# ----------------------------------------------------------------------------- out of core

STAGE_SHORT = {"S0 volume": "S0", "S3 segmentation (global histogram)": "S3",
               "S4–S10 characterisation": "S4–S10", "maps": "maps"}
TABLE_KEYS = ("void_count", "fibre_count", "void_equivalent_diameter_mean",
              "void_sphericity_mean", "fraction_void_volume_at_fibre_tips",
              "fibre_aspect_ratio_mean")


class _TreeMemory:
    """Peak of the summed resident memory of a process and all its descendants.

    Also the peak of the process itself (the command: the dask client, or the whole
    computation on the synchronous scheduler) and of its largest descendant (a worker).
    """

    def __init__(self, pid, interval=0.2):
        import threading

        import psutil

        self._root, self._interval = psutil.Process(pid), interval
        self.peak = self.peak_root = self.peak_child = self.peak_processes = 0
        self.samples, self._cpu = [], {}
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._t0 = time.perf_counter()
        self._thread.start()

    def _sample(self):
        import psutil

        try:
            procs = [self._root] + self._root.children(recursive=True)
        except psutil.NoSuchProcess:
            return False
        rss = []
        for proc in procs:
            try:
                with proc.oneshot():
                    rss.append(proc.memory_info().rss)
                    cpu = proc.cpu_times()
                self._cpu[proc.pid] = cpu.user + cpu.system
            except (psutil.NoSuchProcess, psutil.AccessDenied, psutil.ZombieProcess):
                rss.append(0)
        total, root = sum(rss), rss[0]
        self.peak = max(self.peak, total)
        self.peak_root = max(self.peak_root, root)
        self.peak_child = max([self.peak_child] + rss[1:])
        self.peak_processes = max(self.peak_processes, sum(r > 0 for r in rss))
        self.samples.append((time.perf_counter() - self._t0, total, root))
        return True

    def _run(self):
        while self._sample() and not self._stop.wait(self._interval):
            pass

    def stop(self):
        self._stop.set()
        self._thread.join()

    @property
    def cpu_s(self):
        """CPU seconds (user + system) of the tree, as last sampled for each process."""
        return sum(self._cpu.values())

    def timeline(self, points=300):
        """(s, GB of the tree, GB of the command) rows, thinned to about ``points`` (every
        peak sample kept)."""
        step = max(1, len(self.samples) // points)
        keep = [x for k, x in enumerate(self.samples) if k % step == 0 or x[1] == self.peak]
        return [[round(t, 1), round(b / 1e9, 3), round(r / 1e9, 3)] for t, b, r in keep]


def _fenicsvoid_command():
    import shutil
    import sys

    exe = Path(sys.executable).parent / "fenicsvoid"
    return str(exe) if exe.exists() else shutil.which("fenicsvoid") or "fenicsvoid"


class _MemoryCap:
    """A child memory cgroup that caps the run's RAM (``--memory-cap``): page cache included.

    The command and every worker it starts are in it, so a volume larger than the cap shows
    that the run holds it out of core. Needs a writable memory controller (root, or a
    delegated cgroup): cgroup v2 (``memory.max``) or v1 (``memory.limit_in_bytes``). The
    cgroup is removed when the run ends.
    """

    def __init__(self, limit_bytes, name):
        import os

        self.path, self.v2 = None, False
        for line in Path("/proc/self/cgroup").read_text().splitlines():
            _, controllers, own = line.split(":", 2)
            if controllers == "" and Path("/sys/fs/cgroup/cgroup.controllers").exists():
                base = Path("/sys/fs/cgroup") / own.lstrip("/")
                if "memory" in (base / "cgroup.controllers").read_text().split():
                    self.path, self.v2 = base / name, True
            elif "memory" in controllers.split(",") and Path("/sys/fs/cgroup/memory").is_dir():
                self.path = Path("/sys/fs/cgroup/memory") / own.lstrip("/") / name
            if self.path is not None:
                break
        if self.path is None:
            raise SystemExit("--memory-cap: this machine has no memory cgroup controller")
        try:
            self.path.mkdir()
            limit = self.path / ("memory.max" if self.v2 else "memory.limit_in_bytes")
            limit.write_text(str(int(limit_bytes)))
        except OSError as err:
            self.remove()
            raise SystemExit(f"--memory-cap: cannot create a memory cgroup at {self.path} "
                             f"({err}); run as root or in a delegated cgroup") from err
        self.limit = int(limit_bytes)
        self._procs = str(self.path / "cgroup.procs")
        self._pid = os.getpid()

    def enter(self):
        """Move the calling process into the cgroup (``preexec_fn`` of the command)."""
        import os

        with open(self._procs, "w") as fh:
            fh.write(str(os.getpid()))

    def report(self):
        """Peak usage (page cache included) and the number of times the cap was reached."""
        def read(name):
            f = self.path / name
            return int(f.read_text().split()[0]) if f.exists() else None

        if self.v2:
            events = dict(line.split() for line in
                          (self.path / "memory.events").read_text().splitlines())
            return {"memory_cap_gb": self.limit / 1e9,
                    "cgroup_peak_gb": (read("memory.peak") or 0) / 1e9 or None,
                    "cap_reached": int(events.get("max", 0)),
                    "oom_kills": int(events.get("oom_kill", 0))}
        return {"memory_cap_gb": self.limit / 1e9,
                "cgroup_peak_gb": read("memory.max_usage_in_bytes") / 1e9,
                "cap_reached": read("memory.failcnt")}

    def remove(self):
        if self.path is not None and self.path.exists():
            try:
                self.path.rmdir()
            except OSError:
                pass


def _run_cli(case_file, results, log_file, cap=None):
    """``fenicsvoid run``: wall time, peak tree memory, console labels with their times, and
    the CPU seconds of the tree and of the other jobs on the machine meanwhile (in the
    :class:`_MemoryCap` ``cap`` if given)."""
    import os
    import subprocess
    import threading

    busy0, load0 = _machine_busy(), os.getloadavg()[0]
    t0 = time.perf_counter()
    proc = subprocess.Popen([_fenicsvoid_command(), "run", str(case_file), "--out",
                             str(results)], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            preexec_fn=cap.enter if cap else None)
    mem = _TreeMemory(proc.pid)
    labels = []

    def read():
        pending = b""
        with open(log_file, "wb") as log:
            for data in iter(lambda: proc.stdout.read1(65536), b""):
                now = time.perf_counter() - t0
                log.write(data)
                pending += data
                *lines, pending = pending.replace(b"\r", b"\n").split(b"\n")
                for line in lines:
                    text = line.decode(errors="replace").strip()
                    if text.startswith("fenicsvoid: "):
                        labels.append((now, text[len("fenicsvoid: "):]))

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    try:
        rc = proc.wait()
    except BaseException:
        proc.terminate()
        proc.wait()
        raise
    finally:
        wall = time.perf_counter() - t0
        mem.stop()
        reader.join()
    machine = _machine_busy() - busy0
    if rc != 0:
        tail = Path(log_file).read_text(errors="replace").strip().splitlines()[-5:]
        raise RuntimeError(f"fenicsvoid run {case_file} failed (exit {rc}):\n"
                           + "\n".join(tail))
    cpu = {"tree_cpu_s": mem.cpu_s, "machine_busy_cpu_s": machine,
           "others_mean_cores": max(0.0, machine - mem.cpu_s) / wall,
           "loadavg_1min": [load0, os.getloadavg()[0]]}
    if cap is not None:
        cpu.update(cap.report())
    return wall, mem, labels, cpu


def _machine_busy():
    """Busy CPU seconds of the machine since boot (all cores and users; stolen time counts)."""
    import psutil

    t = psutil.cpu_times()
    return sum(getattr(t, k, 0.0) for k in ("user", "nice", "system", "irq", "softirq",
                                             "steal"))


_PROGRESS_LINE = re.compile(r": \d+/\d+ tasks, \d+ s$")


def _substeps(labels, wall):
    """Seconds between console lines (``--substeps``), each named after the line it starts at.

    Before the banner: import and the case check (its one streamed read of the volume); from
    the banner: the engine's start (the local cluster); then each stage and each labelled
    computation, up to the next line; after "done": the process's exit.
    """
    marks = [(0.0, "import and case check")]
    for t, name in labels:
        if name.startswith("microct — "):
            marks.append((t, "engine start"))
        elif name.startswith("done in"):
            marks.append((t, "exit"))
        elif _PROGRESS_LINE.search(name):  # "LABEL: k/n tasks, t s" (a log's progress)
            continue
        elif not name.startswith("microct on "):
            marks.append((t, name.removeprefix("microct ")))
    steps = {}
    for (t, name), (t_next, _) in zip(marks, marks[1:] + [(wall, "")], strict=True):
        steps[name] = round(steps.get(name, 0.0) + t_next - t, 3)
    return steps


def _case_text(store, *, engine, workers, chunk, block, progress, slices=None):
    rel = Path(slices or store).name  # the case files sit in a folder beside the stores
    lines = ['scene = "microct"', f'title = "bench_microct --chunked: {engine} engine"', "",
             "[volume]", f"path = {json.dumps('../' + rel)}"]
    lines += [] if slices else ['dataset = "grey"']
    lines += ["voxel_size = 1.4e-6", "", "[compute]", f'engine = "{engine}"']
    if engine == "dask":
        lines += [f"workers = {workers}", f"chunk = {chunk}",
                  f"progress = {'true' if progress else 'false'}", "", "[maps]",
                  f"block = {block}"]
    lines += ["", "[segmentation]", "rve_divisions = [1]", "", "[output]", "figures = false",
              ""]
    return "\n".join(lines)


def _truth(store, summary, results):
    """The ``truth`` block of a ``[bead] shape`` case, from the store and the run's maps."""
    from types import SimpleNamespace

    from fenicsvoid.microct import bead, maps, wholebead

    params, _ = bead.read_truth(store)
    npz = Path(results) / "maps.npz"
    block_maps = maps.load_maps(npz) if npz.exists() else None
    measured = SimpleNamespace(metrics={"volume_fractions": summary["volume_fractions"]})
    truth = wholebead._bead_truth(("bead", params, Path(store)), block_maps, measured,
                                  SimpleNamespace(client=None))
    return json.loads(json.dumps(truth, default=float))


def _relative_differences(a, b):
    """Largest relative difference |a − b|/max(|a|, |b|) of the contract keys, per key."""
    from fenicsvoid.microct.scene import CONTRACT

    out = {}
    for key in CONTRACT:
        x = np.asarray(a[key] if not isinstance(a[key], dict) else list(a[key].values()),
                       float).ravel()
        y = np.asarray(b[key] if not isinstance(b[key], dict) else list(b[key].values()),
                       float).ravel()
        scale = np.maximum(np.maximum(np.abs(x), np.abs(y)), 1e-300)
        out[key] = float(np.max(np.abs(x - y) / scale)) if x.size else 0.0
    return out


def _store_bytes(path):
    return sum(f.stat().st_size for f in Path(path).rglob("*") if f.is_file())


def _write_slices(store, folder):
    """The store's grey volume as a folder of TIFF slices, one per plane (kept as written)."""
    import tifffile
    import zarr

    grey = zarr.open(str(store), mode="r")["grey"]
    part = folder.with_name(folder.name + ".part")
    if part.exists():
        shutil.rmtree(part)
    part.mkdir(parents=True)
    depth = grey.chunks[0]
    width = len(str(grey.shape[0] - 1))
    for z0 in range(0, grey.shape[0], depth):
        slab = grey[z0:z0 + depth]
        for i, plane in enumerate(slab):
            tifffile.imwrite(part / f"slice_{z0 + i:0{width}d}.tif", plane)
    part.rename(folder)


def _one_run(store, size, *, engine, workers, chunk, block, progress, out, slices=None,
             cap_gb=None):
    name = f"N{size}_{'memory' if engine == 'memory' else f'W{workers}'}"
    name += "_slices" if slices else ""
    case_file = out / "cases" / f"{name}.toml"
    results = out / "runs" / name
    case_file.parent.mkdir(parents=True, exist_ok=True)
    results.parent.mkdir(parents=True, exist_ok=True)
    case_file.write_text(_case_text(store, engine=engine, workers=workers, chunk=chunk,
                                    block=block, progress=progress, slices=slices))
    cap = _MemoryCap(cap_gb * 1e9, f"fenicsvoid-bench-{name}") if cap_gb else None
    try:
        wall, mem, labels, cpu = _run_cli(case_file, results, out / "cases" / f"{name}.log",
                                          cap)
    finally:
        if cap is not None:
            cap.remove()
    summary = json.loads((results / "summary.json").read_text())
    voxels = size ** 3
    row = {"size": size, "voxels": voxels, "engine": engine,
           "input": "tiff_slices" if slices else "zarr",
           "workers": workers if engine == "dask" else None,
           "chunk": chunk if engine == "dask" else None,
           "block": block if engine == "dask" else None,
           "wall_s": wall, "scene_s": summary["wall_time"],
           "s_per_1e9_voxels": wall / (voxels / 1e9),
           "peak_rss_gb": mem.peak / 1e9, "peak_processes": mem.peak_processes,
           "peak_rss_command_gb": mem.peak_root / 1e9,
           "peak_rss_largest_child_gb": mem.peak_child / 1e9,
           "rss_timeline_s_tree_command_gb": mem.timeline(),
           **cpu,
           "stage_times": summary.get("compute", {}).get("stage_times", {}),
           "scheduler": summary.get("compute", {}).get("scheduler"),
           "summary": {k: summary[k] for k in TABLE_KEYS + ("volume_fractions",)},
           "truth": _truth(store, summary, results)}
    if progress:
        row["substeps"] = _substeps(labels, wall)
    return row, summary


def _print_row(row):
    st = row["stage_times"]
    stages = "  ".join(f"{STAGE_SHORT.get(k, k)} {v:.1f}" for k, v in st.items())
    who = f"W={row['workers']}" if row["engine"] == "dask" else "memory"
    tr = row["truth"]
    err = tr["errors"]["volume_fractions"]
    line = (f"{row['size']:5d}³ {who:>6}  wall {row['wall_s']:7.1f} s (scene "
            f"{row['scene_s']:6.1f} s)  {row['s_per_1e9_voxels']:7.0f} s/1e9 vox  peak "
            f"{row['peak_rss_gb']:5.2f} GB ({row['peak_processes']} proc; command "
            f"{row['peak_rss_command_gb']:.2f}, child {row['peak_rss_largest_child_gb']:.2f})"
            "  fibres "
            f"{row['summary']['fibre_count']}/{tr['fibres_placed']}  voids "
            f"{row['summary']['void_count']}/{tr['voids_placed']}  Δϑ_v {err['void']:+.1e} "
            f"Δϑ_f {err['fibre']:+.1e}  CPU {row['tree_cpu_s']:.0f} s, other jobs "
            f"{row['others_mean_cores']:.1f} cores")
    if "maps" in tr:
        m = tr["maps"]
        corr = m["void_fraction_correlation"]
        line += (f"  maps(b{m['block']}) ϑ_v rms {m['errors']['void_fraction']['rms']:.1e} "
                 f"max {m['errors']['void_fraction']['max']:.1e} ϑ_f rms "
                 f"{m['errors']['fibre_fraction']['rms']:.1e} corr "
                 + ("-" if corr is None else f"{corr:.3f}"))
    print(line, flush=True)
    if row.get("memory_cap_gb"):
        print(f"        memory cap {row['memory_cap_gb']:.2f} GB (page cache included): cgroup "
              f"peak {row['cgroup_peak_gb'] or float('nan'):.2f} GB, cap reached "
              f"{row['cap_reached']} times", flush=True)
    if stages:
        print(f"        stages (s): {stages}", flush=True)
    if row.get("substeps"):
        print("        substeps (s): " + ", ".join(f"{k} {v:.1f}" for k, v in
                                               row["substeps"].items()), flush=True)


def _power_law(rows):
    """Wall time projected to 1000³ and 2000³ per W: t = c·voxels^p.

    Fitted by least squares over the sizes of at least two chunks a side (a volume of one
    chunk cannot use a second worker); with one such size (or none: the largest size),
    p = 1 from it (the time per voxel kept).
    """
    fits = {}
    for w in sorted({r["workers"] for r in rows}):
        pts = sorted((r for r in rows if r["workers"] == w), key=lambda r: r["size"])
        multi = [r for r in pts if r["size"] >= 2 * r["chunk"]]
        pts = multi or pts[-1:]
        if len(pts) >= 2:
            p, c = np.polyfit(np.log([r["voxels"] for r in pts]),
                              np.log([r["wall_s"] for r in pts]), 1)
        else:
            p, c = 1.0, np.log(pts[-1]["wall_s"] / pts[-1]["voxels"])
        fits[str(w)] = {"exponent": float(p), "fitted": len(pts) >= 2,
                        "sizes": [r["size"] for r in pts],
                        "wall_s": {str(n): float(np.exp(c) * float(n) ** (3 * p))
                                   for n in (1000, 2000)}}
    return fits


def _chunked_figure(rows, memory_rows, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 2, figsize=(11, 4))
    for w in sorted({r["workers"] for r in rows}):
        pts = sorted((r for r in rows if r["workers"] == w), key=lambda r: r["voxels"])
        v = [r["voxels"] for r in pts]
        ax[0].loglog(v, [r["wall_s"] for r in pts], "o-", label=f"dask, {w} worker"
                     + ("s" if w > 1 else ""))
        ax[1].loglog(v, [r["peak_rss_gb"] for r in pts], "o-", label=f"dask, {w} worker"
                     + ("s" if w > 1 else ""))
    if memory_rows:
        v = [r["voxels"] for r in memory_rows]
        ax[0].loglog(v, [r["wall_s"] for r in memory_rows], "ks", label="in memory")
        ax[1].loglog(v, [r["peak_rss_gb"] for r in memory_rows], "ks", label="in memory")
    if rows:
        v = np.array(sorted({r["voxels"] for r in rows}), float)
        t = max(r["wall_s"] for r in rows if r["voxels"] == v[-1])
        ax[0].loglog(v, t * v / v[-1], "k:", lw=0.8, label="∝ voxels")
    ax[0].set_xlabel("voxels")
    ax[0].set_ylabel("wall time of fenicsvoid run (s)")
    ax[1].set_xlabel("voxels")
    ax[1].set_ylabel("peak RSS of the process tree (GB)")
    chunk = rows[0]["chunk"] if rows else None
    ax[0].set_title(f"microct scene on dask, chunk {chunk}³")
    ax[1].set_title("memory against volume size at fixed chunk")
    for a in ax:
        a.legend(fontsize=8)
        a.grid(True, which="both", lw=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def chunked(args):
    """The out-of-core benchmark (module docstring)."""
    import os

    from fenicsvoid.case_tables import physical_memory
    from fenicsvoid.microct import bead

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    memory_size = args.memory_size if args.memory_size is not None else \
        min(args.sizes, key=lambda n: (abs(n - 250), n))
    doc = {"settings": {"sizes": args.sizes, "workers": args.workers, "chunk": args.chunk,
                        "block": args.block or "N/8", "substeps": args.substeps,
                        "memory_engine_size": memory_size, "sample_interval_s": 0.2,
                        "input": args.input, "memory_cap_gb": args.memory_cap,
                        "cpus": len(os.sched_getaffinity(0)),
                        "physical_memory_gb": physical_memory() / 1e9},
           "generation": [], "chunked": [], "memory_engine": []}

    def save():
        doc["power_law"] = _power_law(doc["chunked"])
        (out / "bench_microct_chunked.json").write_text(json.dumps(doc, indent=2) + "\n")

    made_slices = []
    for size in args.sizes:
        store = out / f"bead_{size}_c{args.chunk}.zarr"
        params = bead.BeadScaleParameters(shape=(size,) * 3, chunk=args.chunk, seed=0)
        created = False
        try:
            if store.exists():
                if bead.read_truth(store)[0] != params:
                    raise SystemExit(f"{store} exists and holds another volume: move it away")
                gen = {"size": size, "generate_s": None, "reused": True}
            else:
                t0 = time.perf_counter()
                created = True
                bead.write_bead(params, store)
                gen = {"size": size, "generate_s": time.perf_counter() - t0, "reused": False}
            gen["store_gb"] = _store_bytes(store) / 1e9
            doc["generation"].append(gen)
            print(f"{size:5d}³ bead: " + ("reused" if gen["reused"] else
                                          f"generated in {gen['generate_s']:.1f} s")
                  + f", store {gen['store_gb']:.2f} GB (labels + grey)", flush=True)
            block = args.block or max(16, size // 8)
            slices = None
            if args.input == "slices":
                slices = out / f"bead_{size}_slices"
                if not slices.exists():
                    t0 = time.perf_counter()
                    made_slices.append(slices)
                    _write_slices(store, slices)
                    print(f"       written as {size} TIFF slices in "
                          f"{time.perf_counter() - t0:.1f} s", flush=True)
            for w in args.workers:
                row, summary = _one_run(store, size, engine="dask", workers=w,
                                        chunk=args.chunk, block=block,
                                        progress=args.substeps, out=out, slices=slices,
                                        cap_gb=args.memory_cap)
                doc["chunked"].append(row)
                _print_row(row)
                save()
                if size == memory_size and not doc["memory_engine"]:
                    mrow, msum = _one_run(store, size, engine="memory", workers=None,
                                          chunk=None, block=None, progress=False, out=out)
                    mrow["dask_workers_compared"] = w
                    mrow["max_relative_difference_from_dask"] = _relative_differences(
                        summary, msum)
                    doc["memory_engine"].append(mrow)
                    _print_row(mrow)
                    worst = max(mrow["max_relative_difference_from_dask"].items(),
                                key=lambda kv: kv[1])
                    print(f"        memory vs dask (W={w}): largest relative difference of the "
                          f"contract keys {worst[1]:.1e} ({worst[0]})", flush=True)
                    save()
        finally:
            if not args.keep:
                for folder in made_slices:
                    shutil.rmtree(folder, ignore_errors=True)
            if created and not args.keep:
                shutil.rmtree(store, ignore_errors=True)
    save()
    _chunked_figure(doc["chunked"], doc["memory_engine"], out / "bench_microct_chunked.png")
    print(f"{'N':>6} {'W':>6} {'wall s':>8} {'scene s':>8} {'s/1e9 vox':>10} {'peak GB':>8} "
          f"{'command':>8} {'child':>6} {'CPU s':>7} {'others':>6}  stages (s)")
    for r in doc["chunked"] + doc["memory_engine"]:
        who = str(r["workers"]) if r["engine"] == "dask" else "memory"
        stages = ", ".join(f"{STAGE_SHORT.get(k, k)} {v:.1f}" for k, v in
                           r["stage_times"].items())
        print(f"{r['size']:5d}³ {who:>6} {r['wall_s']:8.1f} {r['scene_s']:8.1f} "
              f"{r['s_per_1e9_voxels']:10.0f} {r['peak_rss_gb']:8.2f} "
              f"{r['peak_rss_command_gb']:8.2f} {r['peak_rss_largest_child_gb']:6.2f} "
              f"{r['tree_cpu_s']:7.0f} {r['others_mean_cores']:6.1f}  {stages}")
    for w, fit in doc["power_law"].items():
        how = "fitted" if fit["fitted"] else "assumed"
        print(f"W={w}: wall ∝ voxels^{fit['exponent']:.2f} ({how}, sizes {fit['sizes']}): 1000³ "
              f"{fit['wall_s']['1000']:.0f} s, 2000³ {fit['wall_s']['2000']:.0f} s")


# ----------------------------------------------------------------------------- main


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=None,
                        help="cube sides (default 128 250 500; with --chunked 256 512 1000)")
    parser.add_argument("--out", default="results/bench_microct")
    parser.add_argument("--quick", action="store_true", help="only the 128³ bead")
    parser.add_argument("--chunked", action="store_true",
                        help="the out-of-core benchmark: fenicsvoid run on dask")
    parser.add_argument("--workers", type=int, nargs="+", default=[1, 2],
                        help="--chunked: dask workers (1 = synchronous, in one process)")
    parser.add_argument("--chunk", type=int, default=128, help="--chunked: chunk side")
    parser.add_argument("--block", type=int, default=0,
                        help="--chunked: [maps] block (0 = N/8, at least 16)")
    parser.add_argument("--memory-size", type=int, default=None,
                        help="--chunked: size of the in-memory engine run (default: the size "
                             "nearest 250; 0: none)")
    parser.add_argument("--substeps", action="store_true",
                        help="--chunked: time each labelled computation (case progress on)")
    parser.add_argument("--input", choices=("zarr", "slices"), default="zarr",
                        help="--chunked: the case reads the bead's zarr store, or a folder of "
                             "TIFF slices written from it (beside the store, kept with --keep)")
    parser.add_argument("--memory-cap", type=float, default=None, metavar="GB",
                        help="--chunked: run each dask case in a memory cgroup of this size "
                             "(page cache included; needs a writable memory controller)")
    parser.add_argument("--keep", action="store_true",
                        help="--chunked: keep the zarr stores (reused by a later run)")
    args = parser.parse_args(argv)
    if args.sizes is None:
        args.sizes = [256, 512, 1000] if args.chunked else [128, 250, 500]
    if args.quick:
        args.sizes = [128]
    if args.chunked:
        chunked(args)
        return
    in_memory(args)


def in_memory(args):
    """The in-memory benchmark (module docstring)."""
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    try:
        import porespy  # noqa: F401
    except ImportError:
        print("note: PoreSpy is not installed; its region-property route is not compared")
    rows = []
    for size in args.sizes:
        row = run(size)
        rows.append(row)
        print(f"{size:4d}³  pipeline {row['pipeline_s']:7.1f} s (segmentation "
              f"{row['segment_s']:.1f} s)  peak RSS {row['peak_rss_mb']:7.0f} MB  "
              f"fibres {row['fibres']:5d}  voids {row['voids']:6d}  clusters {row['clusters']}",
              flush=True)
        print("       errors vs truth: " + ", ".join(f"{k} {v:+.4g}" for k, v in
                                                   row["errors"].items())
              + f", |Δa|max {row['orientation_error_max']:.4f}, fractions "
              + ", ".join(f"{k} {v:+.2e}" for k, v in row["fraction_errors"].items()), flush=True)
        if row.get("porespy_regionprops_s") is not None:
            print(f"       PoreSpy regionprops_3D {row['porespy_regionprops_s']:.1f} s vs ours "
                  f"{row['ours_component_table_mc_s']:.1f} s on {row['porespy_voids']} voids; "
                  f"volumes differ by {row['porespy_volume_max_abs_diff_voxels']:.0f} voxels; "
                  f"on the {row['compared_voids_125_voxels_or_more']} voids ≥ 5³ voxels: "
                  f"sphericity mean {row['porespy_sphericity_mean']:.4f} vs ours (marching cubes) "
                  f"{row['ours_sphericity_mc_mean']:.4f}, relative difference median "
                  f"{row['sphericity_rel_diff_median']:.3g}, "
                  f"max {row['sphericity_rel_diff_max']:.3g}",
                  flush=True)
    (out / "bench_microct.json").write_text(json.dumps(rows, indent=2) + "\n")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 2, figsize=(11, 4))
    sizes = [r["size"] for r in rows]
    ax[0].loglog(sizes, [r["pipeline_s"] for r in rows], "o-", label="pipeline")
    ax[0].axhline(60, color="r", ls="--", label="target 250³ < 60 s")
    ax[0].set_xlabel("cube side (voxels)")
    ax[0].set_ylabel("wall time (s)")
    ax[0].legend()
    for k in KEYS:
        ax[1].semilogx(sizes, [abs(r["errors"][k]) for r in rows], "o-", label=k)
    ax[1].set_xlabel("cube side (voxels)")
    ax[1].set_ylabel("|measured − truth|")
    ax[1].legend(fontsize=6)
    fig.tight_layout()
    fig.savefig(out / "bench_microct.png", dpi=100)



if __name__ == "__main__":
    main()
