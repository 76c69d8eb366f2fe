"""liegeo against the rigid registrations users pick, elastix and ANTs.

Run from the repository root (elastix, ANTs and SimpleITK come from the ``bench`` extra)::

    .venv/bin/python benchmarks/bench_peers.py            # full: writes its section of
                                                          # docs/PERFORMANCE.md + the figure
    .venv/bin/python benchmarks/bench_peers.py --quick    # short: 1 repeat, 2 cases, 9 starts

Parts
-----
1. **Speed and accuracy** (``--parts 1``). The same voxels and the same hidden
   rigid truth for every contender (cases of :func:`bench_registration.build_case`:
   the MNI T1 crop, the MNI T1 2 mm volume, the 2-D head CT slice, and two
   multimodal pairs — T1 against the tissue contrast, BrainWeb T1 against
   PD). Contenders: liegeo's ``register(fixed, moving, "SE3")`` with every
   default, elastix's default rigid map, ANTs ``type_of_transform="Rigid"``,
   SimpleITK's Amoeba with Mattes MI (its own random points, from the
   identity). Each run is a fresh subprocess (``bench_registration``'s
   worker) that first runs the same registration once, untimed (warm-up:
   library loading and numba's compiled-code cache are first-call costs, paid
   once per process, 0.4 s CPU for liegeo), then the timed run; contenders
   alternate inside every repeat; medians.
2. **Capture range** (``--parts 2``, not timed). On the MNI T1 2 mm volume
   (the whole head in the field of view), seeded random truths: rotations of
   10–90° about uniformly random axes, translations of uniformly random
   direction and length 0–30 mm. Success: mean displacement error < 1 mm over
   the head. Run in 2 processes, one thread each (``ITK_…_THREADS=1``).

Errors are mean displacements ``‖(T_est − T_true) x‖`` (mm) over the head
voxels of the fixed image (:func:`bench_registration.displacement_error`),
every tool's result converted to liegeo's fixed→moving matrix in mm
(:mod:`_peers`; the conversions are tested in ``tests/test_bench_peers.py``).

Targets: a whole rigid registration, 3-D (the MNI crop and a second volume) and
2-D, in at most half the time of elastix's default rigid map at equal or better
mean displacement error, and in at most a third of it at an error no worse than the
best of elastix and ANTs + 0.002 mm; on the 27 M-voxel head (``head27m``: liegeo and
elastix only) at most 0.3× elastix's time; an error no larger than ANTs'; in the capture study,
liegeo's default at least as robust as every peer at every rotation size and
successful in at least 90 % of the starts up to 80°.

Timing, alternation, medians, tables and the JSON results are :mod:`_harness`'s;
each part's rows go to ``benchmarks/results/<part>.json``, and the script
replaces only its own section of the report (between its markers).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE))

import _harness as H  # noqa: E402
import bench_registration as br  # noqa: E402

#: Contenders of both parts, as :func:`bench_registration.run_contender` names them.
PEERS = ("elastix rigid", "ANTs Rigid", "SimpleITK Amoeba, own RANDOM points")
LIEGEO = "liegeo default"
#: The capture study also runs liegeo from the identity: what the default start adds.
LIEGEO_IDENTITY = "liegeo default, init identity"

#: Part 1's cases: (name, dimension); the 3-D targets are judged on the first two.
SPEED_CASES = ("crop", "mni2mm", "ct256", "crop_tissue", "brainweb", "head27m")
#: Cases run against fewer peers: ANTs and SimpleITK's Amoeba on 27 M voxels would take
#: minutes a run (ANTs 2.7 s on the 1.15 M-voxel crop); the target there is elastix's.
FEWER_PEERS = {"head27m": (LIEGEO, "elastix rigid")}
#: The speed targets: liegeo's time at most this fraction of elastix's default rigid map,
#: at an error no worse than the best of elastix and ANTs plus ERROR_SLACK_MM; on the
#: big case at most BIG_RATIO of elastix's time, its error no worse than elastix's plus
#: the same slack.
SPEED_RATIO, BIG_RATIO, ERROR_SLACK_MM = 1 / 3, 0.3, 0.002
QUICK_CASES = ("ct256", "crop")

#: Capture study: rotation sizes (degrees) and the largest translation (mm).
CAPTURE_DEGREES = tuple(range(10, 91, 10))
CAPTURE_MAX_MM = 30.0
#: Success: mean displacement error over the head below this (mm).
SUCCESS_MM = 1.0
#: Where the capture-range figure goes.
FIGURE = ROOT / "docs" / "figures" / "capture_range.png"
#: Each part's raw results (command, time, load, rows): a run of one part
#: reports the other from here, so the untimed capture study and the timed
#: part can run at different times.
RESULTS = HERE / "results"
#: The capture study's Amoeba: its evaluations capped (a run from 30–90° away
#: otherwise took up to a minute here); 195 evaluations recover the crop from 5°.
CAPTURE_AMOEBA = "SimpleITK Amoeba, own RANDOM points, at most 600 evaluations"
#: The section of docs/PERFORMANCE.md this script owns lies between these lines.
BEGIN, END = H.markers("bench_peers")


# ===================================================================== part 1
def speed(cases: tuple[str, ...], repeats: int, peers: bool) -> list[dict]:
    """Alternating subprocess runs of every contender on every case (medians)."""
    contenders = [LIEGEO, *(PEERS if peers else ())]
    plan = [(c, k) for c in cases for k in contenders if k in FEWER_PEERS.get(c, contenders)]
    with tempfile.TemporaryDirectory() as tmp:
        paths = {c: br.save_case(br.build_case(c), Path(tmp)) for c in cases}
        return br.registrations(paths, plan, repeats, warm=True, seeds=True)


# ===================================================================== part 2
def capture_truth(degrees: float, seed: int) -> NDArray:
    """A seeded rigid truth: ``degrees`` about a uniformly random axis, 0–30 mm of translation.

    Built with numpy's generator and scipy's Rotation, independently of liegeo.
    """
    rng = np.random.default_rng(seed)
    axis = rng.normal(size=3)
    shift = rng.normal(size=3)
    m = np.eye(4)
    m[:3, :3] = Rotation.from_rotvec(np.deg2rad(degrees) * axis / np.linalg.norm(axis)).as_matrix()
    m[:3, 3] = rng.uniform(0.0, CAPTURE_MAX_MM) * shift / np.linalg.norm(shift)
    return m


def _capture_one(task: tuple[str, float, int]) -> dict:
    """One capture run (in a worker process): error of ``contender`` on one seeded truth."""
    contender, degrees, seed = task
    case = _capture_case(degrees, seed)
    out, seconds = H.call_timed(lambda: br.run_contender(case, contender))
    return {"contender": contender, "degrees": degrees, "seed": seed,
            "error_mm": out["error_mm"], "seconds": seconds}


def _capture_case(degrees: float, seed: int) -> br.Case:
    from liegeo import data
    from liegeo.cases import make_case

    fixed, moving, truth = make_case(data.mri_t1("volume", 2), capture_truth(degrees, seed))
    return br.Case("capture", fixed, moving, truth, f"MNI T1 2 mm, {degrees:g}°, seed {seed}")


def _one_thread() -> None:
    for var in ("ITK_GLOBAL_DEFAULT_NUMBER_OF_THREADS", "OMP_NUM_THREADS",
                "NUMBA_NUM_THREADS", "LIEGEO_THREADS"):
        os.environ[var] = "1"


def capture(contenders: list[str], degrees: tuple[float, ...], starts: int,
            processes: int) -> list[dict]:
    """Every contender on ``starts`` seeded truths per rotation size, in ``processes`` workers."""
    tasks = [(c, deg, 1000 * int(deg) + k) for deg in degrees for k in range(starts)
             for c in contenders]
    rows = []
    with ProcessPoolExecutor(processes, initializer=_one_thread) as pool:
        for row in pool.map(_capture_one, tasks):
            rows.append(row)
            print(f"[capture] {row['contender']} {row['degrees']:g}° seed {row['seed']}: "
                  f"{row['error_mm']:.3f} mm ({row['seconds']:.1f} s)", flush=True)
    return rows


def success_table(rows: list[dict]) -> dict[str, dict[float, tuple[int, int]]]:
    """{contender: {degrees: (successes, runs)}}."""
    out: dict[str, dict[float, list[int]]] = {}
    for r in rows:
        cell = out.setdefault(r["contender"], {}).setdefault(r["degrees"], [0, 0])
        cell[0] += r["error_mm"] < SUCCESS_MM
        cell[1] += 1
    return {c: {d: tuple(v) for d, v in sorted(t.items())} for c, t in out.items()}


def plot_capture(table: dict, path: Path) -> None:
    """Success rate against rotation size, one line per contender (PNG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from liegeo.viz.style import OKABE_ITO

    colours = list(OKABE_ITO.values())
    fig, ax = plt.subplots(figsize=(6.5, 4.6), layout="constrained")
    for i, (name, cells) in enumerate(table.items()):
        deg = list(cells)
        rate = [100 * s / n for s, n in cells.values()]
        ax.plot(deg, rate, marker="o", color=colours[(i + 1) % len(colours)],
                ls="--" if name == LIEGEO_IDENTITY else "-", label=name)
    n = max(v[1] for cells in table.values() for v in cells.values())
    ax.set_xlabel("rotation of the truth (degrees, random axis; plus 0–30 mm)")
    ax.set_ylabel(f"success (%): error < {SUCCESS_MM:g} mm")
    ax.set_title(f"Capture range, MNI T1 2 mm volume ({n} seeded starts per size)")
    ax.set_ylim(-3, 103)
    fig.legend(fontsize=8, loc="outside lower center", ncol=2)   # below: no line hidden
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


# ===================================================================== report
def save_part(name: str, part: dict) -> None:
    """Write one part's results (:func:`_harness.record`) to ``RESULTS/<name>.json``."""
    H.save_results(name, part, RESULTS)


def load_part(name: str) -> dict | None:
    return H.load_results(name, RESULTS)


def section(info: dict, speed_part: dict | None, capture_part: dict | None) -> str:
    """The Markdown of this script's section of docs/PERFORMANCE.md."""
    speed_rows = speed_part["rows"] if speed_part else []
    capture_rows = capture_part["rows"] if capture_part else []
    table = success_table(capture_rows)
    rank = [LIEGEO, LIEGEO_IDENTITY, "elastix rigid", "ANTs Rigid", CAPTURE_AMOEBA]
    table = dict(sorted(table.items(), key=lambda kv: rank.index(kv[0]) if kv[0] in rank
                        else len(rank)))
    out = [BEGIN, "", "## 6. Against elastix and ANTs", "",
           "Written by `benchmarks/bench_peers.py` from `benchmarks/results/*.json`; do not "
           "edit by hand (the script replaces the text between its markers).", "",
           H.machine_line(info) + " "
           "Load averages are below each part (2 cores; the machine is a VM whose speed "
           "also moves between runs). Every contender may use both cores: elastix, ANTs and "
           "SimpleITK with their default threads, liegeo with `liegeo.parallel.threads()`.", ""]
    out += _targets(speed_rows, table)
    if speed_rows:
        out += ["", "### Speed and accuracy", "", H.provenance(speed_part), "",
                "Medians over the runs, each a fresh subprocess after an untimed warm-up run "
                "of the same registration (first-call costs — library loading, numba's "
                "cache, 0.4 s CPU for liegeo — excluded for every contender alike), "
                "contenders alternating. "
                "liegeo: `register(fixed, moving, \"SE3\")` (or SE2) with every default "
                "except `seed`: run k draws its voxel subsets with seed k, so its median "
                "error is over subset draws, as ANTs' is over its own random samples. "
                "elastix: `GetDefaultParameterMap(\"rigid\")` (ASGD, Mattes MI, 2048 random "
                "points per iteration, 4 levels × 256 iterations; `WriteResultImage` off). "
                "ANTs: `ants.registration(type_of_transform=\"Rigid\")`. SimpleITK: Amoeba, "
                "Mattes MI on its own random points, from the identity. Seconds: the "
                "registration call only. Ratio: liegeo's time / the contender's.", ""]
        base = {r["case"]: r["seconds"] for r in speed_rows if r["contender"] == LIEGEO}
        out += H.table(["case", "contender", "runs", "s", "evaluations", "error mm (max)",
                        "ratio"],
                       [[r["case"], r["contender"], r["n"], f"{r['seconds']:.2f}",
                         f"{r['nfev']:.0f}", f"{r['error_mm']:.4f} ({r['error_max_mm']:.4f})",
                         H.ratio(base[r["case"]], r["seconds"]) if r["case"] in base else ""]
                        for r in speed_rows])
    if table:
        sizes = sorted({d for cells in table.values() for d in cells})
        out += ["", "### Capture range", "", H.provenance(capture_part), "",
                f"Success (mean error < {SUCCESS_MM:g} mm) out of the seeded starts per rotation "
                f"size, MNI T1 2 mm volume, translations 0–{CAPTURE_MAX_MM:g} mm; not timed "
                "(2 processes, 1 thread each; SimpleITK's Amoeba capped at 600 evaluations). "
                f"`{LIEGEO_IDENTITY}` is liegeo's default from the identity instead of the "
                "default start.", "",
                "![capture range](figures/capture_range.png)", ""]
        seconds = {name: statistics.median(r["seconds"] for r in capture_rows
                                           if r["contender"] == name) for name in table}
        rows = [[name, *(f"{cells[d][0]}/{cells[d][1]}" if d in cells else "" for d in sizes),
                 f"{seconds[name]:.1f}"] for name, cells in table.items()]
        out += H.table(["contender", *(f"{d:g}°" for d in sizes), "median s"], rows)
    out += ["", END]
    return "\n".join(out) + "\n"


def _targets(rows: list[dict], table: dict) -> list[str]:
    lines = ["### Targets: against elastix and ANTs", ""]
    by = {(r["case"], r["contender"]): r for r in rows}
    for case in dict.fromkeys(r["case"] for r in rows):
        lg, el, an = (by.get((case, k)) for k in (LIEGEO, "elastix rigid", "ANTs Rigid"))
        if lg and el:
            lines.append(_speed_line(case, lg, el, an))
    if LIEGEO in table:
        lines += _capture_lines(table)
    return lines


def _speed_line(case: str, lg: dict, el: dict, an: dict | None) -> str:
    """One case's verdicts: ≤ 0.5× and ≤ 1/3 of elastix's time (0.3× on the big case) at
    the errors each target asks; error ≤ ANTs'."""
    ratio = lg["seconds"] / el["seconds"]
    best = min(el["error_mm"], an["error_mm"]) if an else el["error_mm"]
    target = BIG_RATIO if an is None else SPEED_RATIO
    half = ratio <= 0.5 and lg["error_mm"] <= el["error_mm"]
    third = ratio <= target and lg["error_mm"] <= best + ERROR_SLACK_MM
    ants = (f", ANTs {an['seconds']:.2f} s" if an else "")
    errors = (f"error liegeo {lg['error_mm']:.4f}, elastix {el['error_mm']:.4f}"
              + (f", ANTs {an['error_mm']:.4f}" if an else "") + " mm")
    line = (f"- `{case}`: liegeo {lg['seconds']:.2f} s = {ratio:.2f}× elastix "
            f"({el['seconds']:.2f} s){ants}; {errors} — ≤ 0.5× elastix at equal or better "
            f"error: {H.verdict(half)}; ≤ {target:.2g}× elastix at an error ≤ "
            f"{'the best of elastix and ANTs' if an else 'elastix'} + {ERROR_SLACK_MM:g} mm: "
            f"{H.verdict(third)}")
    if an:
        line += f"; error ≤ ANTs: {H.verdict(lg['error_mm'] <= an['error_mm'])}"
    return line + "."


def _capture_lines(table: dict) -> list[str]:
    """The capture study's two verdicts."""
    mine = table[LIEGEO]
    worse = [(name, d) for name, cells in table.items() if name not in (LIEGEO, LIEGEO_IDENTITY)
             for d, (s, n) in cells.items() if d in mine and s / n > mine[d][0] / mine[d][1]]
    low = [d for d, (s, n) in mine.items() if d <= 80 and s / n < 0.9]
    return ["- Capture: liegeo at least as robust as every peer at every size: "
            + ("met." if not worse else "not met (" + ", ".join(
                f"{n} at {d:g}°" for n, d in worse) + ")."),
            "- Capture: liegeo ≥ 90 % up to 80°: " + ("met." if not low else
            "not met (" + ", ".join(f"{d:g}°" for d in low) + ").")]


def write_section(path: Path, text: str) -> None:
    """Replace this script's section of ``path`` (or append it), leaving the rest as it is."""
    H.write_section(path, text, BEGIN, END)


# ====================================================================== main
def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--quick", action="store_true",
                        help="1 repeat on ct256 and crop; capture at 30/60/90° with 1 start each")
    parser.add_argument("--repeats", type=int, default=None, help="runs per figure (default 3)")
    parser.add_argument("--starts", type=int, default=None,
                        help="seeded starts per rotation size (default 4: 36 in all)")
    parser.add_argument("--processes", type=int, default=2, help="capture workers")
    parser.add_argument("--contenders", default=None,
                        help="capture only these (comma- or ;-separated); their rows replace "
                             "theirs in the saved results, the others' are kept")
    parser.add_argument("--parts", default="12", help="1: speed, 2: capture")
    parser.add_argument("--no-peers", action="store_true", help="liegeo only")
    parser.add_argument("--cases", default=None,
                        help=f"part 1 on these cases only (comma-separated, of "
                             f"{', '.join(SPEED_CASES)}); printed, not saved")
    parser.add_argument("--out", default=None,
                        help="Markdown file whose section is replaced (default "
                             "docs/PERFORMANCE.md; 'none' to print only)")
    args = parser.parse_args(argv)
    peers = not args.no_peers and all(
        __import__("importlib.util").util.find_spec(m) is not None
        for m in ("itk", "ants", "SimpleITK"))
    if not args.no_peers and not peers:
        print("elastix/ANTs/SimpleITK not installed (pip install -e '.[bench]'): liegeo only")
    if peers:
        import peer_conventions

        peer_conventions.check_all()          # conventions first: a wrong one voids the tables
    command = H.command("bench_peers.py", argv if argv is not None else sys.argv[1:])
    # the committed report; a run on some cases only never replaces it
    keep = args.out in (None, str(ROOT / "docs" / "PERFORMANCE.md")) and not args.cases
    cases = tuple(args.cases.split(",")) if args.cases else (
        QUICK_CASES if args.quick else SPEED_CASES)
    if not set(cases) <= set(SPEED_CASES):
        parser.error(f"--cases: unknown {sorted(set(cases) - set(SPEED_CASES))}")
    parts = {}
    if "1" in args.parts:
        t0, load0 = time.perf_counter(), H.load()
        repeats = args.repeats or (1 if args.quick else 3)
        parts["speed"] = H.record(command, t0, load0, speed(cases, repeats, peers))
    if "2" in args.parts:
        t0, load0 = time.perf_counter(), H.load()
        contenders = [LIEGEO, LIEGEO_IDENTITY,
                      *(("elastix rigid", "ANTs Rigid", CAPTURE_AMOEBA) if peers else ())]
        order = list(contenders)
        if args.contenders:
            # ";" separates when a name has a comma ("liegeo default, init identity")
            contenders = [c for c in args.contenders.split(";" if ";" in args.contenders
                                                            else ",") if c]
            unknown = [c for c in contenders if c not in order]
            if unknown:
                parser.error(f"--contenders: no contender {', '.join(map(repr, unknown))}; "
                             f"the capture's are {'; '.join(order)}")
        degrees = (30, 60, 90) if args.quick else CAPTURE_DEGREES
        starts = args.starts or (1 if args.quick else 4)
        rows = capture(contenders, degrees, starts, args.processes)
        part = H.record(command, t0, load0, rows)
        old = load_part("capture") if keep and args.contenders else None
        if old:                 # the other contenders' rows from the saved run
            part["rows"] = [r for r in old["rows"] if r["contender"] not in contenders] + rows
            part["command"] = f"{old['command']}` ({old['date']}), then `{command}"
            part["minutes"] = round(old["minutes"] + part["minutes"], 1)
        parts["capture"] = part
        out_fig = FIGURE if keep else Path(tempfile.gettempdir()) / FIGURE.name
        table = success_table(part["rows"])
        plot_capture({c: table[c] for c in order if c in table}, out_fig)
        print(f"wrote {out_fig}")
    for name, part in parts.items():
        print("RAW " + json.dumps({name: part}))
        if keep:
            save_part(name, part)
    if keep:          # the other part from its saved results
        parts = {name: parts.get(name) or load_part(name) for name in ("speed", "capture")}
    text = section(H.machine(), parts.get("speed"), parts.get("capture"))
    print(text)
    if keep or args.out not in (None, "none"):         # not for a run on some cases only
        path = Path(args.out) if args.out else ROOT / "docs" / "PERFORMANCE.md"
        write_section(path, text)
        print(f"wrote {path}")


if __name__ == "__main__":
    main()
