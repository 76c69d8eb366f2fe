"""What ``liegeo register`` costs beyond the registration itself, on a ~1 M-voxel pair.

Run from the repository root::

    .venv/bin/python benchmarks/bench_cli_overhead.py [--repeats 7] [--write]

The pair: the MNI T1 crop (``liegeo.data.mri_t1("crop", 1)``, 128×128×70 =
1.15 M voxels, 1 mm) and a copy moved by 5.4° and 2.7 mm, as ``.nii.gz`` files
in a temporary folder. Alternated, ``--repeats`` times each (the machine may be
loaded; alternation spreads the load over both, medians resist it):

* **command**: ``python -m liegeo register FIXED MOVING --out NEW --quiet`` in a
  fresh process, wall clock from start to exit; its ``transform.json`` gives the
  registration's own seconds (``seconds``: :func:`liegeo.register` alone) and
  the seconds of each other step (``timings_s``: loading, writing each output);
* **start-up**: ``python -c "import liegeo.__main__, liegeo.cli_register"`` in a
  fresh process (the imports the command makes before it reads its files).

* **served**: the same command while a ``liegeo serve`` process of the same code
  and environment runs (started once, before the runs, in a private
  ``XDG_RUNTIME_DIR``); the fresh commands set ``LIEGEO_NO_SERVER=1``. Each served
  command is checked in the server's log (it logs every command it ran);
* with ``--baseline DIR`` (a checkout of other liegeo code, e.g. before a change),
  the same command run from that code, in the same alternation.

Reported: medians of each, the ratio command / registration (the target is
≤ 2.5×) for a fresh and a served command, and the rest of the fresh command's
time by step. ``--write`` puts the table into ``docs/PERFORMANCE.md`` (section
8, between its markers).
"""

from __future__ import annotations

import argparse
import json
import os
import pathlib
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parent.parent

#: The target of the command-line overhead: whole command ≤ this × the registration.
TARGET_RATIO = 2.5

BEGIN, END = "<!-- bench_cli_overhead: begin -->", "<!-- bench_cli_overhead: end -->"


def make_pair(folder: pathlib.Path) -> tuple[str, str]:
    """The MNI crop and a rigidly moved copy as NIfTI files (LPS identity placement)."""
    import nibabel
    from scipy.ndimage import affine_transform
    from scipy.spatial.transform import Rotation

    from liegeo import data

    src = data.mri_t1("crop", 1).array
    rot = Rotation.from_rotvec(np.deg2rad([3.0, -4.0, 2.0])).as_matrix()
    centre = (np.asarray(src.shape) - 1) / 2
    moved = affine_transform(src, rot, offset=centre - rot @ centre + [2.0, -1.5, 1.0], order=3)
    paths = []
    for name, array in (("fixed", src), ("moving", moved)):
        nii = nibabel.Nifti1Image(np.asarray(array, np.float32), np.diag([-1.0, -1.0, 1.0, 1.0]))
        nii.set_sform(nii.affine, code="scanner")
        nii.set_qform(nii.affine, code="scanner")
        paths.append(str(folder / f"{name}.nii.gz"))
        nibabel.save(nii, paths[-1])
    return paths[0], paths[1]


#: Seconds a ``liegeo serve`` may take to warm up (imports, two small registrations).
SERVER_START_S = 120


def _env(code: pathlib.Path = ROOT, served: pathlib.Path | None = None) -> dict:
    """The environment of a command of the liegeo in ``code``: in its own process, or,
    with ``served`` (the runtime folder of a running server), through that server."""
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", LIEGEO_NO_SERVER="1")
    env["PYTHONPATH"] = os.pathsep.join([str(code), env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    if served is not None:
        del env["LIEGEO_NO_SERVER"]
        env["XDG_RUNTIME_DIR"] = str(served)
    return env


class Server:
    """A ``liegeo serve`` process in a private runtime folder; its log in a file."""

    def __init__(self, folder: pathlib.Path):
        self.runtime, self.log_path = folder / "runtime", folder / "serve.log"
        self.runtime.mkdir(mode=0o700)
        with self.log_path.open("w") as log:
            self.process = subprocess.Popen(
                [sys.executable, "-m", "liegeo", "serve", "--idle", "30"], stdin=subprocess.DEVNULL,
                stdout=log, stderr=log, env=_env(served=self.runtime), cwd=folder)
        deadline = time.monotonic() + SERVER_START_S
        while "ready at" not in self.log_path.read_text():
            if self.process.poll() is not None or time.monotonic() > deadline:
                raise SystemExit(f"liegeo serve did not start:\n{self.log_path.read_text()}")
            time.sleep(0.1)

    def commands_ran(self) -> int:
        """How many commands the server has logged as run."""
        return self.log_path.read_text().count(": status ")

    def stop(self) -> None:
        self.process.terminate()
        self.process.wait(timeout=60)


def run_command(fixed: str, moving: str, out: pathlib.Path, code: pathlib.Path = ROOT,
                server: Server | None = None) -> dict:
    """One whole ``register`` command of the liegeo in ``code`` (through ``server`` if
    given): its wall seconds and its transform.json's timings (none from code that
    records none)."""
    before = server.commands_ran() if server else 0
    t = time.perf_counter()
    subprocess.run([sys.executable, "-m", "liegeo", "register", fixed, moving, "--out",
                    str(out), "--quiet"], check=True, capture_output=True,
                   env=_env(code, server and server.runtime), cwd=out.parent)
    wall = time.perf_counter() - t
    if server and server.commands_ran() != before + 1:
        raise SystemExit(f"the command was not served:\n{server.log_path.read_text()}")
    record = json.loads((out / "transform.json").read_text())
    return {"wall": wall, "register": record["seconds"], **record.get("timings_s", {})}


#: What a fresh ``register`` command imports before it reads its files (``liegeo`` itself
#: imports nothing until a name is asked for).
STARTUP_IMPORTS = "import liegeo.__main__, liegeo.cli_register"


def run_startup() -> float:
    """Wall seconds of a fresh process that imports what the command imports first."""
    t = time.perf_counter()
    subprocess.run([sys.executable, "-c", STARTUP_IMPORTS], check=True, env=_env())
    return time.perf_counter() - t


def measure(repeats: int, baseline: pathlib.Path | None
            ) -> tuple[list[dict], list[float], list[dict], list[dict]]:
    with tempfile.TemporaryDirectory(prefix="bench_cli_") as tmp:
        folder = pathlib.Path(tmp)
        fixed, moving = make_pair(folder)
        run_command(fixed, moving, folder / "warm")        # numba's cache, the disk cache
        if baseline is not None:
            run_command(fixed, moving, folder / "warm_base", baseline)
        server = Server(folder)
        try:
            run_command(fixed, moving, folder / "warm_served", server=server)
            commands, startups, served, base = [], [], [], []
            for k in range(repeats):
                commands.append(run_command(fixed, moving, folder / f"run{k}"))
                startups.append(run_startup())
                served.append(run_command(fixed, moving, folder / f"served{k}", server=server))
                if baseline is not None:
                    base.append(run_command(fixed, moving, folder / f"base{k}", baseline))
        finally:
            server.stop()
    return commands, startups, served, base


def table(commands: list[dict], startups: list[float], served: list[dict], base: list[dict],
          baseline: pathlib.Path | None = None) -> str:
    med = {key: statistics.median(c[key] for c in commands) for key in commands[0]}
    ratios = [c["wall"] / c["register"] for c in commands]
    start = statistics.median(startups)
    steps = ("load", "write_transform_history", "write_images")
    other = med["wall"] - med["register"] - start - sum(med[s] for s in steps)
    rows = [("whole command (wall, fresh process)", med["wall"]),
            ("registration (`register`, its own seconds)", med["register"]),
            ("start-up imports (`import liegeo.__main__, liegeo.cli_register`)", start),
            ("loading both files", med["load"]),
            ("transform.tfm, history.npz", med["write_transform_history"]),
            ("moving_resampled.nii.gz and overlay.png (wall)", med["write_images"]),
            ("… overlay.png (Pillow, liegeo.quicklook; PNG zlib level 1)",
             med["write_overlay"]),
            ("… meanwhile, in a second thread: resampling MOVING, cubic", med["resample"]),
            ("… then, in that thread, writing moving_resampled.nii.gz (gzip level 1)",
             med["write_resampled"]),
            ("the rest (the summary's MI: its set-up and two values; parser, exit)", other)]
    lines = ["| step | median s |", "| --- | ---: |"]
    lines += [f"| {name} | {value:.2f} |" for name, value in rows]
    ratio = med["wall"] / med["register"]
    lines += ["", f"Ratio whole command / registration: **{ratio:.1f}×** (ratio of the "
              f"medians; median of the {len(ratios)} per-run ratios "
              f"{statistics.median(ratios):.1f}×, range {min(ratios):.1f}–{max(ratios):.1f}×); "
              f"target ≤ {TARGET_RATIO}× — " + ("met." if ratio <= TARGET_RATIO else "not met."),
              *_served_lines(served),
              *_baseline_lines(base, baseline),
              "", f"{len(commands)} alternated runs of each, load average "
              f"{os.getloadavg()[0]:.1f} at the end (2 shared cores)."]
    return "\n".join(lines)


def _served_lines(served: list[dict]) -> list[str]:
    med = {key: statistics.median(s[key] for s in served) for key in served[0]}
    ratios = [s["wall"] / s["register"] for s in served]
    ratio = med["wall"] / med["register"]
    steps = ", ".join(f"{name} {med[key]:.2f} s" for name, key in (
        ("loading", "load"), ("images written", "write_images")))
    return ["", f"Served by `liegeo serve` (alternated with the above): **{med['wall']:.2f} s** "
                f"for a {med['register']:.2f} s registration ({steps}): **{ratio:.1f}×** "
                f"(median of the per-run ratios {statistics.median(ratios):.1f}×, range "
                f"{min(ratios):.1f}–{max(ratios):.1f}×); target ≤ {TARGET_RATIO}× — "
                + ("met." if ratio <= TARGET_RATIO else "not met.")]


def _baseline_lines(base: list[dict], baseline: pathlib.Path | None) -> list[str]:
    if not base:
        return []
    wall = statistics.median(b["wall"] for b in base)
    reg = statistics.median(b["register"] for b in base)
    images = statistics.median(b.get("write_images", float("nan")) for b in base)
    return ["", f"The same command from `{baseline}` (alternated with the above): {wall:.2f} s "
                f"for a {reg:.2f} s registration, {wall / reg:.1f}×; its images written in "
                f"{images:.2f} s."]


def write(text: str) -> None:
    path = ROOT / "docs" / "PERFORMANCE.md"
    doc = path.read_text()
    if BEGIN not in doc:
        raise SystemExit(f"{path} has no {BEGIN} marker")
    head, rest = doc.split(BEGIN, 1)
    path.write_text(f"{head}{BEGIN}\n{text}\n{END}{rest.split(END, 1)[1]}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--write", action="store_true", help="update docs/PERFORMANCE.md")
    parser.add_argument("--baseline", type=pathlib.Path, default=None,
                        help="a checkout of other liegeo code to time the same command from")
    args = parser.parse_args()
    text = table(*measure(args.repeats, args.baseline), args.baseline)
    print(text)
    if args.write:
        write(text)


if __name__ == "__main__":
    main()
