"""Peak memory of a default 3-D rigid ``register``: ~1 M and ~27 M voxels.

Each case runs in a fresh subprocess, which loads the two images (float32 ``.npy``
files the parent wrote), resets the kernel's peak-RSS counter (``/proc/self/clear_refs``,
so the loading's own copies do not count), runs ``register(fixed, moving, "SE3")`` with
every default and reads ``VmHWM``: the peak resident memory of the whole process during
the registration — Python, numpy, scipy, numba's loaded kernels and the two images
included. The ratio is that peak over the two images' float32 bytes; the target, for the
27 M-voxel pair, is ≤ 3 (at 1 M voxels the process's own ~200 MB dominate: its ratio
says little, the growth beyond the RSS before ``register`` is shown too).

Cases (moving = fixed moved by 5° about the first axis and (4, −3, 2) mm, the known
truth; linear resampling):

* ``1M``: the MNI T1 crop, 128×128×70 at 1 mm (1.15 M voxels);
* ``27M``: the MNI T1 1 mm head (197×233×189) resampled linearly to 384×384×186
  (27.4 M voxels, 0.51×0.61×1.02 mm).

    nice -n 10 .venv/bin/python benchmarks/bench_memory.py [--cases 1M,27M] [--repeats 1]

A 27 M-voxel registration takes 5–30 s of both cores: run it a few times, not in a loop.
Results are in docs/PERFORMANCE.md (section 9).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import _harness as H
import numpy as np

#: The target: peak RSS at most this many times the two images' float32 bytes.
TARGET_RATIO = 3.0

#: The 27 M-voxel grid.
BIG_SHAPE = (384, 384, 186)


def _truth() -> np.ndarray:
    """The fixed→moving motion of every case: 5° about axis 2, then (4, −3, 2) mm."""
    a = np.radians(5.0)
    T = np.eye(4)
    T[:2, :2] = [[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]]
    T[:3, 3] = [4.0, -3.0, 2.0]
    return T


def make_case(name: str, folder: Path) -> Path:
    """Write ``<name>_fixed.npy``, ``<name>_moving.npy`` and ``<name>.json`` (spacing,
    truth) into ``folder``; return the JSON's path."""
    from scipy import ndimage

    from liegeo import data, warp
    from liegeo.image import Image

    if name == "1M":
        F = data.mri_t1("crop", 1)
    elif name == "27M":
        src = data.mri_t1("volume", 1)
        zoom = [n / m for n, m in zip(BIG_SHAPE, src.shape, strict=True)]
        a = ndimage.zoom(src.array, zoom, order=1).astype(np.float32)
        F = Image(a, tuple(s / z for s, z in zip(src.spacing, zoom, strict=True)))
    else:
        raise ValueError(f"unknown case {name!r}; choose 1M or 27M")
    T = _truth()
    M = warp(F, np.linalg.inv(T), fill=0.0)[0]
    np.save(folder / f"{name}_fixed.npy", F.array)
    np.save(folder / f"{name}_moving.npy", M.array)
    meta = folder / f"{name}.json"
    meta.write_text(json.dumps({"spacing": list(F.spacing), "truth": T.tolist(),
                                "shape": list(F.shape)}))
    return meta


def _status(key: str) -> int:
    """``/proc/self/status``'s ``key`` (``VmRSS``, ``VmHWM``) in bytes."""
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith(key + ":"):
                return int(line.split()[1]) * 1024
    raise KeyError(key)


def child(meta_path: str) -> None:
    """Register one saved case; print its peak RSS and accuracy as JSON (one line)."""
    from liegeo import register
    from liegeo.image import Image

    meta_file = Path(meta_path)
    meta = json.loads(meta_file.read_text())
    name = meta_file.stem
    F = Image(np.load(meta_file.with_name(f"{name}_fixed.npy")), tuple(meta["spacing"]))
    M = Image(np.load(meta_file.with_name(f"{name}_moving.npy")), tuple(meta["spacing"]))
    before = _status("VmRSS")
    try:                                   # the peak from now on (Linux ≥ 4.0)
        Path("/proc/self/clear_refs").write_text("5")
        reset = True
    except OSError:
        reset = False
    res = register(F, M, "SE3", progress=False)
    peak = _status("VmHWM")
    E = np.linalg.inv(np.array(meta["truth"])) @ res.matrix
    deg = np.degrees(np.arccos(np.clip((np.trace(E[:3, :3]) - 1) / 2, -1, 1)))
    print(json.dumps({"peak": peak, "before": before, "reset": reset,
                      "images": F.array.nbytes + M.array.nbytes, "voxels": F.array.size,
                      "seconds": res.seconds, "mm": float(np.linalg.norm(E[:3, 3])),
                      "deg": float(deg), "converged": bool(res.converged)}))


def run_case(meta: Path) -> dict:
    """One fresh subprocess registering the case of ``meta``."""
    out = subprocess.run([sys.executable, __file__, "--child", str(meta)], check=True,
                         capture_output=True, text=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--cases", default="1M,27M", help="comma-separated: 1M, 27M")
    p.add_argument("--repeats", type=int, default=1, help="fresh subprocesses per case")
    p.add_argument("--child", help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    if args.child:
        child(args.child)
        return
    started, load0 = time.time(), H.load()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for name in args.cases.split(","):
            meta = make_case(name, Path(tmp))
            runs = [run_case(meta) for _ in range(args.repeats)]
            peak = max(r["peak"] for r in runs)
            r = runs[0]
            ratio = peak / r["images"]
            rows.append([name, f"{r['voxels'] / 1e6:.2f}", f"{r['images'] / 2 ** 20:.0f}",
                         f"{r['before'] / 2 ** 20:.0f}", f"{peak / 2 ** 20:.0f}",
                         f"{ratio:.2f}", f"{(peak - r['before']) / r['images']:.2f}",
                         H.verdict(ratio <= TARGET_RATIO) if name == "27M" else "—",
                         f"{np.median([x['seconds'] for x in runs]):.1f}",
                         f"{r['mm']:.4f}", f"{r['deg']:.4f}"])
            if not r["reset"]:
                print("note: /proc/self/clear_refs refused: the peak includes the loading",
                      flush=True)
    print("\n".join(H.table(["case", "M voxels", "images MiB (float32, both)",
                             "RSS before register MiB", "peak RSS MiB", "peak / images",
                             "(peak − before) / images", f"27 M: ≤ {TARGET_RATIO:g}×", "s",
                             "error mm", "error °"], rows)))
    print(f"\n{H.command('bench_memory.py', sys.argv[1:] if argv is None else argv)}"
          f" — {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime(started))}, load {load0} → "
          f"{H.load()}; {H.machine_line(H.machine())}")


if __name__ == "__main__":
    main()
