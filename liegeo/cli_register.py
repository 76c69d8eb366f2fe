"""``python -m liegeo register FIXED MOVING``: register two of your own scans.

Reads both images with :func:`liegeo.load` (a DICOM series folder, NIfTI,
PNG/TIFF, NPY), runs :func:`liegeo.register` on them as they are — the same call
as from Python, which searches with the moving image's array axes in the fixed
image's order (:mod:`liegeo.registration.scanner`) from ``--init`` (default
``register``'s) — and writes into ``--out`` (all at once: a failed run leaves
nothing behind):

* ``transform.tfm`` — the fixed→moving map of world points (LPS), ITK text
  format, for SimpleITK, ITK and 3D Slicer;
* ``transform.json`` — that matrix in world coordinates (LPS and RAS) and in
  liegeo's centred coordinates, the options, MI, iterations and versions;
* ``moving_resampled.nii.gz`` (``.png`` for 2-D images) — the moving image
  resampled onto the fixed grid, with the fixed image's affine;
* ``overlay.png`` — before/after checkerboard, colour blend, joint histogram;
* ``history.npz`` (and ``history.run<k>.npz``) — the Nelder–Mead history
  (:meth:`liegeo.RegistrationResult.load`, ``SimplexPlayer``).

Every anticipated failure (no such file, an unreadable file, images of
different dimension, no overlap, options the registration refuses) ends with
one line on standard error and exit status 1; usage errors exit with 2.
"""

from __future__ import annotations

import argparse
import concurrent.futures
import contextlib
import json
import os
import pathlib
import platform
import shutil
import sys
import tempfile
import time
import warnings

import numpy as np

from liegeo.cli_server import INTERRUPTED
from liegeo.image import Image
from liegeo.nelder_mead import INTERRUPTED_MESSAGE
from liegeo.registration import COARSE_BINS, DEFAULT_SAMPLES, FINEST_BINS
from liegeo.registration.sampling import DEFAULT_FINEST_SAMPLES, FINEST_SAMPLES

#: Where the results go without ``--out``.
DEFAULT_OUT = "registration-output"

#: Fixed voxels over which the summary's MI before and after is measured (all if
#: fewer): on the 1.1 M-voxel MNI crop at its alignment, 2¹⁸ give a spread of
#: 0.002 nats over 5 subset seeds (2²⁰: 0.0002), hence 3 decimals in the summary,
#: in 0.17 s instead of 0.8 s (the evaluator's cubic prefilter and sampling).
SUMMARY_SAMPLES = 2 ** 18

#: The files a run writes (``history.run<k>.npz`` too): a folder holding any of them
#: holds results, which ``--overwrite`` alone may replace.
OUTPUTS = ("transform.tfm", "transform.json", "moving_resampled.nii.gz",
           "moving_resampled.png", "overlay.png", "history.npz")

#: zlib level of overlay.png: 1 encodes a volume's 1020×1076 picture in 0.013 s against 0.021 s
#: at PIL's default 6 (this machine, under load), the pixels the same, the file 22 % larger
#: (110 against 90 kB).
PNG_COMPRESSION = 1

#: Threads beside this one while the outputs are written: one resamples MOVING and writes
#: moving_resampled while this one draws overlay.png (the compiled resampling, zlib and
#: Pillow's encoder release the GIL; the resampling deals its slabs to the process's
#: threads, :mod:`liegeo.parallel`, so on 2 cores the drawing shares a core with one of
#: them). On the 1.15 M-voxel crop (benchmarks/bench_cli_overhead.py, alternated, 11 runs)
#: the three files took 0.31 s against 0.36 s with the NIfTI written after the drawing.
#: (With matplotlib's overlay, whose many short steps held the GIL, writing the NIfTI in
#: that thread was slower than writing it after.)
IMAGE_THREADS = 1

#: The ``--init`` choices: :func:`liegeo.register`'s names
#: (:data:`liegeo.registration.start.HOW`).
INITS = ("identity", "centre", "scanner", "centre-of-mass", "moments", "shift", "search")

_DESCRIPTION = """\
Register MOVING to FIXED by maximising mutual information with Nelder-Mead on a
Lie group, and write the answer in the scanner's coordinates, for 3D Slicer,
ITK-SNAP, SimpleITK and nibabel.

FIXED and MOVING are anything liegeo.load reads: a folder holding one DICOM
series, a DICOM file, NIfTI (.nii, .nii.gz), PNG, TIFF or NPY. Both must be
2-D or both 3-D; their voxel sizes, sizes and orientations may differ."""

_EPILOG = """\
written into DIR (all at once; a failed run leaves DIR as it was):
  transform.tfm            fixed-to-moving map of world points in LPS (ITK text
                           format): SimpleITK.ReadTransform, 3D Slicer
  transform.json           the same matrix in LPS and RAS, liegeo's own matrix,
                           group, method, options, MI, iterations, versions
  moving_resampled.nii.gz  MOVING resampled onto FIXED's grid with FIXED's affine
                           (moving_resampled.png for 2-D images)
  overlay.png              before/after checkerboard, colour blend, joint histogram
                           (a volume: its three middle slices)
  history.npz              the optimiser's history (RegistrationResult.load)

In 3D Slicer: load FIXED, MOVING and transform.tfm, make MOVING a child of the
transform (Data module, drag it under), and it is shown aligned with FIXED.

exit status: 0 success, 1 the run failed (one line on standard error), 2 usage,
130 interrupted (Ctrl-C; nothing written).

A running 'liegeo serve' of this environment runs the command in its warm process
(LIEGEO_NO_SERVER=1: not)."""


class CommandError(Exception):
    """A failure the user can fix, reported as one line (no traceback)."""


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Add the ``register`` subcommand to an ``argparse`` subparsers object."""
    p = subparsers.add_parser(
        "register", help="register two of your own images and write the transform for "
        "3D Slicer / SimpleITK", description=_DESCRIPTION, epilog=_EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("fixed", metavar="FIXED", help="the reference image (its grid is kept)")
    p.add_argument("moving", metavar="MOVING", help="the image that is moved onto FIXED")
    p.add_argument("--group", metavar="NAME", default=None,
                   help="transforms searched: SE3 or SE2 (rigid: rotation and translation; "
                        "the default, for the images' dimension), SL3 or SL2 (volume-preserving "
                        "linear maps about the centre), rigid+SL (rigid, then SL, as in the "
                        "paper), affine (every orientation-preserving affine map: rigid, then "
                        "Sim, then SL; for images that differ in scale), or any other group "
                        "name liegeo.register accepts")
    p.add_argument("--method", choices=("geometric", "local"), default="geometric",
                   help="geometric: Nelder-Mead on the group (default); local: the classical "
                        "algorithm on the group's local coordinates (the paper's baseline)")
    p.add_argument("--levels", metavar="FACTOR", type=int, nargs="+", default=None,
                   help="downsampling factors, coarse to fine, e.g. --levels 4 2 1 "
                        "(default 2 1)")
    p.add_argument("--bins", type=int, default=None,
                   help="intensity bins per image for mutual information on every level "
                        f"(default: register's, {COARSE_BINS} on coarse levels and "
                        f"{FINEST_BINS[3]} at the finest in 3-D)")
    p.add_argument("--init", choices=INITS, default=None,
                   help="start (default: from shift and from moments, the better kept, as "
                        "liegeo.register does): centre puts the two image centres together, "
                        "axes as the files orient them; scanner trusts the scanner "
                        "coordinates as they are; identity the centres together, array axes "
                        "matched; centre-of-mass, moments (centres of mass and principal "
                        "axes), shift (centre moved over a coarse translation grid: another "
                        "field of view) and search (a coarse rotation and translation search) "
                        "start from the images' contents")
    p.add_argument("--samples", metavar="N", type=int, default=None,
                   help="fixed voxels sampled per level (default "
                        f"{DEFAULT_SAMPLES[2]} in 2-D, {DEFAULT_SAMPLES[3]} in 3-D)")
    p.add_argument("--finest-samples", choices=FINEST_SAMPLES, default=DEFAULT_FINEST_SAMPLES,
                   help="where the finest level draws them: edges (default) the steeper half "
                        "of FIXED's foreground, foreground all of it, all every voxel (try it "
                        "when FIXED's background is not its darkest part)")
    p.add_argument("--out", metavar="DIR", default=DEFAULT_OUT,
                   help=f"output folder, created if missing (default {DEFAULT_OUT}); one "
                        "that already holds results is refused unless --overwrite is given")
    p.add_argument("--overwrite", action="store_true",
                   help="replace the results already in --out")
    p.add_argument("--quiet", action="store_true", help="no progress display")
    return p


def main(args: argparse.Namespace) -> int:
    """Run ``register`` for parsed arguments; return the exit status."""
    try:
        with warnings.catch_warnings():
            warnings.showwarning = _show_warning
            summary = run(args)
    except CommandError as err:
        print(f"liegeo register: error: {err}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:                       # Ctrl-C: no traceback, nothing written
        print(f"\nliegeo register: interrupted; nothing written to {args.out}", file=sys.stderr)
        return INTERRUPTED
    print(summary)
    return 0


def run(args: argparse.Namespace) -> str:
    """Load, register, write the outputs; return the summary text (see :func:`run_pair`)."""
    return run_pair(args)[0]


def run_pair(args: argparse.Namespace) -> tuple[str, dict]:
    """Load, register, write the outputs; return the summary text and the record
    (``transform.json``'s MI, iterations, seconds, converged, ... before the files'
    descriptions are added). ``register-many`` runs each pair through here.

    Raises
    ------
    CommandError
        Any failure the user can act on, with a one-line message.
    """
    from liegeo.errors import NotInGroupError
    from liegeo.registration import DEFAULT_INIT, register

    out = _check_out(pathlib.Path(args.out), args.overwrite)
    timings = {}
    t_load = time.perf_counter()
    fixed, moving = _load(args.fixed, "FIXED"), _load(args.moving, "MOVING")
    if fixed.ndim != moving.ndim:
        raise CommandError(f"FIXED is {fixed.ndim}-D {fixed.shape} but MOVING is {moving.ndim}-D "
                           f"{moving.shape}; both must be 2-D or both 3-D")
    group = args.group if args.group is not None else f"SE{fixed.ndim}"
    timings["load"] = time.perf_counter() - t_load
    mi = _evaluator(fixed, moving, FINEST_BINS[fixed.ndim] if args.bins is None else args.bins)
    t0 = time.perf_counter()
    try:
        with warnings.catch_warnings(record=True) as caught:   # shown once the start is known
            warnings.simplefilter("always")
            result = register(fixed, moving, group, method=args.method, bins=args.bins,
                              levels=args.levels, init=args.init, sampling=args.samples,
                              finest_samples=args.finest_samples, progress=not args.quiet)
    except (ValueError, NotInGroupError) as err:
        raise CommandError(_one_line(err)) from err
    if any(run.result.message == INTERRUPTED_MESSAGE for run in result.runs):
        raise KeyboardInterrupt                     # the optimiser stopped at Ctrl-C
    seconds = timings["register"] = time.perf_counter() - t0
    mi_before = float(mi(result.start))
    if not np.isfinite(mi_before):
        raise CommandError(f"the images do not overlap at the start (--init {result.init}): "
                           "no voxel of FIXED maps inside MOVING; try another --init")
    for w in caught:
        warnings.showwarning(w.message, w.category, w.filename, w.lineno)
    axes, signs = result.moving_axes
    mi_after = float(mi(result.matrix))
    if not np.isfinite(mi_after):
        raise CommandError("the registration ended where the images no longer overlap")
    finest = result.runs[-1]
    measured = f"{min(SUMMARY_SAMPLES, fixed.array.size)} fixed voxels"
    record = {"group": group, "method": args.method,
              "init": args.init or list(DEFAULT_INIT), "start_used": result.init,
              "levels": list(dict.fromkeys(run.factor for run in result.runs)),
              "bins_per_run": [run.bins for run in result.runs],
              "samples_per_run": [run.n_samples for run in result.runs],
              "finest_samples": args.finest_samples,
              "mi_before": mi_before, "mi_after": mi_after,
              "mi_measured_on": f"{measured}, cubic interpolation, {mi.bins} bins",
              "mi_shown_by": "the summary line and overlay.png",
              "mi_optimised": -float(finest.result.fun),
              "mi_optimised_on": f"the finest level's objective: {finest.n_samples} sampled "
                                 f"fixed voxels, {finest.bins} bins (the progress bar's "
                                 "'sampled MI')",
              "iterations": result.nit, "evaluations": result.nfev, "seconds": seconds,
              "converged": bool(result.converged),
              "moving_axes": {"axes": list(axes), "signs": list(signs)}}
    with _staging(out) as tmp:
        _write_outputs(tmp, result, fixed, moving, args, {**record, "start": result.start},
                       timings, mi.coefficients)
        written = sorted(f.name for f in tmp.iterdir() if ".run" not in f.name)
    return (f"registered {pathlib.Path(args.moving).name} to {pathlib.Path(args.fixed).name} "
            f"({group}, {args.method}): MI {mi_before:.3f} -> {mi_after:.3f} nats (over "
            f"{measured}; the progress bar's 'sampled MI' is each level's objective, "
            f"{-finest.result.fun:.3f} at the end), {result.nit} iterations, {result.nfev} "
            f"evaluations, {seconds:.1f} s\n"
            f"wrote {', '.join(written)} to {out}" +
            ("" if result.reorder is None else
             f"\nthe search reordered MOVING's array axes {axes} with signs {signs} to lie "
             "along FIXED's (no voxel moved in the scanner's frame)")), record


def _check_out(out: pathlib.Path, overwrite: bool) -> pathlib.Path:
    """``out``, refused when it is a file or, without ``overwrite``, holds results."""
    if out.exists() and not out.is_dir():
        raise CommandError(f"--out {str(out)!r} is a file; expected a folder (new or existing)")
    if out.is_dir() and not overwrite:
        found = sorted({f.name for f in out.iterdir()
                        if f.name in OUTPUTS or f.match("history.run*")})
        if found:
            raise CommandError(f"--out {str(out)!r} already holds results ({', '.join(found)}); "
                               "give --overwrite to replace them, or another --out")
    return out


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    """A warning as one line, without the source line Python would print under it."""
    print(f"liegeo register: warning: {warning_text(message)}", file=sys.stderr)


def warning_text(message: Warning | str) -> str:
    """A warning's message on one line, a wrong optimum's with the command line's remedy."""
    from liegeo.errors import WrongOptimumWarning

    if isinstance(message, WrongOptimumWarning):        # the command line's own remedy
        message = (f"{message.reason}; try --init shift (another field of view) or "
                   "--init search")
    return _one_line(message)


def _one_line(err: BaseException) -> str:
    return " ".join(str(err).split())


def _load(path: str, role: str) -> Image:
    from liegeo.io import NotAnImageError, load

    try:
        return load(path)
    except FileNotFoundError as err:
        raise CommandError(f"{role}: {err}") from err
    except (NotAnImageError, ValueError, OSError) as err:
        raise CommandError(f"{role}: {_one_line(err)}") from err


def _evaluator(fixed: Image, moving: Image, bins: int):
    """MI (nats) of a matrix over :data:`SUMMARY_SAMPLES` fixed voxels (cubic; nan: no overlap)."""
    from liegeo.mutual_information import MutualInformation

    try:
        return MutualInformation(fixed, moving, bins=bins, order=3, sampling=SUMMARY_SAMPLES)
    except ValueError as err:
        raise CommandError(_one_line(err)) from err


def _resample(moving: Image, matrix: np.ndarray, fixed: Image,
              coefficients: np.ndarray | None = None) -> np.ndarray:
    """``moving ∘ matrix`` on the fixed grid, cubic (``coefficients``: the moving image's
    cubic ones, if already computed): :func:`liegeo.fused_mi.resample`, the compiled
    kernel in slabs on the process's threads.

    Cubic, not linear although linear is faster (0.015 s against 0.070 s on the 1.1 M-voxel
    MNI crop, one thread: one run, medians of 3 calls): on 3 mm voxels linear blurs the
    result visibly (correlation with the fixed image 0.972 against 0.98,
    tests/test_cli_register.py).
    """
    from liegeo.fused_mi import resample  # numba: the registration's MI has loaded it

    return resample(moving, matrix, fixed, order=3, coefficients=coefficients)[0]


@contextlib.contextmanager
def _staging(out: pathlib.Path):
    """A temporary folder next to ``out`` whose files move into ``out`` only on success."""
    parent = out.resolve().parent
    try:
        parent.mkdir(parents=True, exist_ok=True)
        tmp = pathlib.Path(tempfile.mkdtemp(prefix=f".{out.name}.partial-", dir=parent))
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o777 & ~umask)               # mkdtemp's 0700 would become DIR's mode
    except OSError as err:
        raise CommandError(f"cannot write to {str(parent)!r}: {err.strerror}") from err
    try:
        yield tmp
        if not out.exists():
            os.replace(tmp, out)
        else:
            for stale in out.glob("history.run*.npz"):     # an earlier run's, not ours
                if not (tmp / stale.name).exists():
                    stale.unlink()
            for f in sorted(tmp.iterdir()):
                os.replace(f, out / f.name)
    except OSError as err:
        raise CommandError(f"cannot write the results to {str(out)!r}: {err}") from err
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def _write_outputs(tmp: pathlib.Path, result, fixed: Image, moving: Image,
                   args: argparse.Namespace, record: dict, timings: dict,
                   coefficients: np.ndarray | None = None) -> None:
    """Every output file, into ``tmp``; ``transform.json`` last, with the seconds each
    step took (``timings``: mutated); ``coefficients``: the moving image's cubic ones
    (the summary MI's), so the resampling does not prefilter it again (0.1-0.2 s). A
    second thread resamples MOVING and writes it while this one draws the overlay
    (:data:`IMAGE_THREADS`)."""
    from liegeo.world import RAS_TO_LPS

    t = time.perf_counter()
    start = record.pop("start")
    world = result.to_world(fixed, moving)
    result.save_itk(tmp / "transform.tfm", fixed, moving)
    result.save(tmp / "history.npz")
    t = _lap(timings, "write_transform_history", t)
    t_images = t
    path = tmp / ("moving_resampled.nii.gz" if fixed.ndim == 3 else "moving_resampled.png")
    with concurrent.futures.ThreadPoolExecutor(IMAGE_THREADS) as pool:
        resampled = pool.submit(_resample_and_save, moving, result.matrix, fixed,
                                coefficients, path)
        _write_overlay(tmp / "overlay.png", fixed, moving, result, start, args, record)
        _lap(timings, "write_overlay", t)
        # each step's own seconds, overlapping the overlay's
        timings["resample"], timings["write_resampled"] = resampled.result()
    _lap(timings, "write_images", t_images)                 # all three, start to end
    record = {**record,
              "fixed": _describe(args.fixed, fixed), "moving": _describe(args.moving, moving),
              "world_matrix_lps": world.tolist(),
              "world_matrix_ras": (RAS_TO_LPS @ world @ RAS_TO_LPS).tolist()
              if fixed.ndim == 3 else None,
              "liegeo_matrix": np.asarray(result.matrix).tolist(),
              "start_matrix": np.asarray(start).tolist(),
              "conventions": "world_matrix_*: fixed world point -> moving world point (mm); "
                             "liegeo_matrix (and start_matrix, where the search began): fixed "
                             "-> moving in centred array coordinates (mm) of FIXED and of "
                             "MOVING as stored (moving_axes: the order the search used; see "
                             "liegeo.warp, liegeo.world)",
              "timings_s": timings, "versions": _versions()}
    (tmp / "transform.json").write_text(json.dumps(record, indent=2) + "\n")


def _resample_and_save(moving: Image, matrix: np.ndarray, fixed: Image,
                       coefficients: np.ndarray | None, path: pathlib.Path
                       ) -> tuple[float, float]:
    """MOVING resampled onto FIXED's grid, written to ``path``; the seconds of each."""
    from liegeo.io import save

    t = time.perf_counter()
    array = _resample(moving, matrix, fixed, coefficients)
    t_write = time.perf_counter()
    save(fixed.with_array(array, name="moving resampled"), path)
    return t_write - t, time.perf_counter() - t_write


def _lap(timings: dict, name: str, since: float) -> float:
    """Record the seconds since ``since`` under ``name``; return now."""
    now = time.perf_counter()
    timings[name] = now - since
    return now


def _write_overlay(path: pathlib.Path, fixed: Image, moving: Image, result, start,
                   args: argparse.Namespace, record: dict) -> None:
    """overlay.png: the start actually used and the result, with the summary's MI (drawn
    with Pillow: :mod:`liegeo.quicklook`; matplotlib's import and text layout cost more
    than a 1 M-voxel registration)."""
    from liegeo.quicklook import save_overlay

    save_overlay(path, fixed, moving, start, result.matrix, compress_level=PNG_COMPRESSION,
                 before=f"before (start: {result.init})", after="after",
                 mi=(record["mi_before"], record["mi_after"]), mi_label="the summary's",
                 title=f"{pathlib.Path(args.fixed).name} (fixed) vs "
                       f"{pathlib.Path(args.moving).name} (moving); MI as in the summary line "
                       f"(over {record['mi_measured_on']})",
                 bins=result.runs[-1].bins)


def _describe(path: str, image: Image) -> dict:
    return {"path": str(pathlib.Path(path).resolve()), "shape": list(image.shape),
            "spacing": list(image.spacing), "direction": image.direction.tolist(),
            "origin": list(image.origin)}


def _versions() -> dict:
    from importlib import metadata

    out = {"python": platform.python_version()}
    for package in ("liegeo", "numpy", "scipy", "nibabel", "pydicom"):
        try:
            out[package] = metadata.version(package)
        except metadata.PackageNotFoundError:
            out[package] = None
    return out
