"""What every benchmark shares: timing, alternating runs, medians, ratios, tables, results.

A benchmark declares its cases (a name and a function per contender) and hands
them to :func:`alternate` or :func:`time_alternated`; this module does the rest
the same way for every script::

    import _harness as H

    stats = H.time_alternated({"liegeo": lambda: mi(T), "scipy": lambda: f(x)}, repeats=9)
    rows = [[name, H.ms(s["wall"]), H.ms(s["min"]), H.ratio(stats["liegeo"]["wall"], s["wall"])]
            for name, s in stats.items()]
    print("\\n".join(H.table(["contender", "ms median", "ms min", "ratio"], rows)))

Why alternate: the machine is shared, and its speed moves within minutes, so
contenders measured one after the other would see different machines. Run
inside every repeat in turn, they see the same load; the median over the
repeats resists the other processes, and the minimum is the least disturbed
run (other processes only ever add time).

Nothing here imports liegeo or a peer tool, so the smoke tests run it without them.
"""

from __future__ import annotations

import json
import os
import platform
import shlex
import statistics
import subprocess
import time
from collections.abc import Callable, Hashable, Iterable, Mapping, Sequence
from importlib import metadata
from pathlib import Path
from typing import TypeVar

ROOT = Path(__file__).resolve().parents[1]
#: Where the benchmarks keep their raw results (one JSON file per part).
RESULTS = ROOT / "benchmarks" / "results"
#: The installed distributions named in the machine line (versions from their metadata:
#: nothing is imported for them).
VERSIONED = ("SimpleITK", "dipy", "numba", "itk-elastix", "antspyx")

K = TypeVar("K", bound=Hashable)
T = TypeVar("T")


# ------------------------------------------------------------------ timing
def timed(fn: Callable[[], object]) -> tuple[float, float]:
    """``(wall seconds, CPU seconds of the whole process)`` of one call of ``fn``.

    CPU time counts every thread of the process, so a call on two threads shows
    about twice its wall time.
    """
    w, c = time.perf_counter(), time.process_time()
    fn()
    return time.perf_counter() - w, time.process_time() - c


def call_timed(fn: Callable[[], T]) -> tuple[T, float]:
    """``(fn(), wall seconds of the call)``: for a tool whose own call is the figure."""
    t = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t


def per_call(fn: Callable[[], object], number: int = 1) -> tuple[float, float]:
    """``(wall, CPU)`` seconds per call, averaged over ``number`` calls in a row."""
    def loop() -> None:
        for _ in range(number):
            fn()

    w, c = timed(loop)
    return w / number, c / number


# -------------------------------------------------------------- alternation
def alternate(runs: Mapping[K, Callable[[int], T]], repeats: int,
              progress: Callable[[K, int, T], None] | None = None) -> dict[K, list[T]]:
    """Call every run once per repeat, in turn; each run's outputs in the order made.

    ``runs[key](k)`` is called with the repeat index ``k`` (0, 1, …), so a run
    may vary with it (a seed); ``progress(key, k, output)`` after each call.
    """
    out: dict[K, list[T]] = {key: [] for key in runs}
    for k in range(repeats):
        for key, run in runs.items():
            value = run(k)
            out[key].append(value)
            if progress is not None:
                progress(key, k, value)
    return out


def summary(timings: Sequence[tuple[float, float]]) -> dict[str, float]:
    """Median and minimum wall seconds, median CPU seconds and the count of ``(wall, cpu)``."""
    wall = [w for w, _ in timings]
    return {"wall": statistics.median(wall), "min": min(wall),
            "cpu": statistics.median(c for _, c in timings), "n": len(timings)}


def time_alternated(contenders: Mapping[K, Callable[[], object]], repeats: int, *,
                    measure: Callable[[Callable[[], object]], tuple[float, float]] = timed,
                    warm: bool = False) -> dict[K, dict[str, float]]:
    """Time every contender once per repeat, in turn: :func:`summary` of each one's timings.

    ``measure(fn)`` gives ``(wall, cpu)`` of one run (default :func:`timed`; pass
    ``measure=lambda fn: fn()`` when a contender already returns its own
    ``(wall, cpu)``). ``warm``: run every contender once, untimed, first
    (caches, compilation, first-call allocations).
    """
    if warm:
        for fn in contenders.values():
            fn()
    runs = {key: (lambda k, fn=fn: measure(fn)) for key, fn in contenders.items()}
    return {key: summary(t) for key, t in alternate(runs, repeats).items()}


def medians(outputs: Sequence[Mapping[str, float]], keys: Iterable[str]) -> dict[str, float]:
    """The median of each of ``keys`` over a run's outputs (dicts of numbers)."""
    return {k: statistics.median(o[k] for o in outputs) for k in keys}


def median_each(samples: Mapping[K, Sequence[float]]) -> dict[K, float]:
    """The median of each key's numbers (e.g. of :func:`alternate`'s outputs)."""
    return {k: statistics.median(v) for k, v in samples.items()}


def ratio(a: float, b: float, digits: int = 2) -> str:
    """``a / b`` as text with ``digits`` decimals (the tables' "liegeo / peer" cells)."""
    return f"{a / b:.{digits}f}"


def ms(seconds: float, digits: int = 1) -> str:
    """Seconds as milliseconds, with ``digits`` decimals."""
    return f"{seconds * 1e3:.{digits}f}"


# ------------------------------------------------------------------- tables
def table(header: Sequence[str], rows: Iterable[Sequence[object]]) -> list[str]:
    """A Markdown table, as lines: the header, the rule, one line per row (cells as ``str``)."""
    lines = ["| " + " | ".join(header) + " |", "| " + " | ".join("---" for _ in header) + " |"]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return lines


def verdict(ok: bool) -> str:
    """``"met"`` or ``"not met"``: how the tables' target lines end."""
    return "met" if ok else "not met"


# ----------------------------------------------------------- machine, load
def load() -> str:
    """The load average (1, 5, 15 min) as text."""
    return " ".join(f"{x:.2f}" for x in os.getloadavg())


def machine() -> dict:
    """Cores, Python, platform, CPU, memory, library versions and the commit measured."""
    info: dict = {"cores": os.cpu_count(), "python": platform.python_version(),
                  "platform": platform.platform()}
    try:
        cpu = Path("/proc/cpuinfo").read_text()
        info["cpu"] = next(line.split(":", 1)[1].strip() for line in cpu.splitlines()
                           if line.startswith("model name"))
        mem = Path("/proc/meminfo").read_text().splitlines()[0].split()[1]
        info["memory_gb"] = round(int(mem) / 1024 ** 2, 1)
    except (OSError, StopIteration):
        pass
    for dist in ("numpy", "scipy", *VERSIONED):
        try:
            info[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            pass
    try:
        info["commit"] = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT,
                                        capture_output=True, text=True).stdout.strip()
    except OSError:
        pass
    return info


def machine_line(info: Mapping) -> str:
    """``"Machine: cores 2, python 3.11.7, …."``"""
    return "Machine: " + ", ".join(f"{k} {v}" for k, v in info.items()) + "."


def command(script: str, argv: Sequence[str], *, quote: bool = True,
            pythonpath: bool = False) -> str:
    """The command line that reproduces a run: ``.venv/bin/python benchmarks/<script> …``.

    ``quote``: shell-quote the arguments; ``pythonpath``: prefix ``PYTHONPATH=…``
    when it is set (a run of another checkout's code).
    """
    words = [".venv/bin/python", f"benchmarks/{script}", *argv]
    text = shlex.join(words) if quote else " ".join(words)
    if pythonpath and os.environ.get("PYTHONPATH"):
        text = f"PYTHONPATH={os.environ['PYTHONPATH']} {text}"
    return text


# ------------------------------------------------------------------ results
def record(command_text: str, started: float, load_start: str, rows: list) -> dict:
    """One part's results: command, date (UTC), loads at start and end, minutes, rows.

    ``started`` is the ``time.perf_counter()`` and ``load_start`` the :func:`load`
    taken when the part began.
    """
    return {"command": command_text, "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
            "loads": (load_start, load()),
            "minutes": round((time.perf_counter() - started) / 60, 1), "rows": rows}


def save_results(name: str, part: Mapping, directory: Path = RESULTS) -> Path:
    """Write a part (see :func:`record`) to ``<directory>/<name>.json``."""
    directory.mkdir(parents=True, exist_ok=True)
    path = directory / f"{name}.json"
    path.write_text(json.dumps(dict(part), indent=1) + "\n")
    return path


def load_results(name: str, directory: Path = RESULTS) -> dict | None:
    """The part saved as ``<directory>/<name>.json``, or None."""
    path = directory / f"{name}.json"
    return json.loads(path.read_text()) if path.exists() else None


def provenance(part: Mapping) -> str:
    """The sentence under a generated table: its command, date, duration and load."""
    return (f"Command: `{part['command']}`, {part['date']}, {part['minutes']} min; load "
            f"average (1, 5, 15 min) at the start {part['loads'][0]}, at the end "
            f"{part['loads'][1]}.")


# ---------------------------------------------------------- report sections
def markers(owner: str) -> tuple[str, str]:
    """The two comment lines that delimit the section ``owner`` writes in a Markdown file."""
    return f"<!-- {owner}: begin -->", f"<!-- {owner}: end -->"


def write_section(path: Path, text: str, begin: str, end: str) -> None:
    """Replace the text from ``begin`` to ``end`` in ``path`` by ``text`` (or append it).

    ``text`` carries its own markers; everything outside them — the hand-written
    parts of the document and other scripts' sections — stays as it is.
    """
    old = path.read_text() if path.exists() else ""
    if begin in old and end in old:
        head, rest = old.split(begin, 1)
        new = head + text.rstrip("\n") + rest.split(end, 1)[1]
    else:
        new = old.rstrip("\n") + ("\n\n" if old else "") + text
    path.write_text(new)
