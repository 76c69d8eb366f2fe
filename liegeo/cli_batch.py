"""``python -m liegeo register-many PAIRS.csv --out DIR``: register many pairs of scans.

PAIRS.csv has a header row naming the columns ``fixed`` and ``moving`` (paths:
absolute, or relative to the CSV's folder) and optionally ``name`` (the pair's
folder under DIR; default the moving file's name without its extension) and
``group`` (a label copied into the summary, e.g. patient or control).

Each pair is registered exactly as ``python -m liegeo register FIXED MOVING
--out DIR/<name>`` with the same options (:func:`liegeo.cli_register.run_pair`),
so its folder holds the same files, written all at once. The pairs run on
:func:`liegeo.reproduce.backends.pool`: joblib's loky worker processes, or a
Dask cluster (an existing scheduler, or a ``LocalCluster`` of ``--jobs``
workers); with a remote cluster the paths must be readable there.

``DIR/summary.csv`` has one row per pair (:data:`COLUMNS`; ``error`` is the
message of a pair that failed, the batch going on), rewritten atomically each
time a pair ends: a batch stopped half-way loses only the pairs in flight. A
rerun into the same DIR skips every pair whose folder is complete (every file
``register`` writes, a ``transform.json`` naming the same FIXED and MOVING) and
whose row has no error; it registers the others again. DIR remembers the options
in ``register-many.json``: a rerun with other options is refused.
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import pathlib
import sys
import tempfile
import threading
import warnings
from dataclasses import dataclass

from liegeo.reproduce.backends import BACKENDS

#: The columns of ``summary.csv``, in order.
COLUMNS = ("name", "group", "mi_before", "mi_after", "iterations", "seconds", "converged",
           "warning", "error")

#: The summary and the options record in DIR (names a pair may not take).
SUMMARY, OPTIONS = "summary.csv", "register-many.json"

#: Files of a complete pair folder besides ``moving_resampled.*`` (see cli_register).
OUTPUTS = ("transform.json", "transform.tfm", "overlay.png", "history.npz")

#: The register options that are not copied (register-many has its own ``--out``).
_NOT_COPIED = {"help", "out"}

#: One pair at a time per process: recording a pair's warnings swaps the process-wide
#: warning state, which two threads of one Dask worker would otherwise mix up.
_ONE_PAIR_AT_A_TIME = threading.Lock()

_DESCRIPTION = """\
Register many pairs of scans, each exactly as 'python -m liegeo register FIXED
MOVING --out DIR/<name>' does (the same options), in parallel worker processes
or on a Dask cluster, with one summary row per pair in DIR/summary.csv.

PAIRS.csv: a header row with the columns fixed and moving (paths, absolute or
relative to the CSV's folder) and optionally name (the pair's folder; default the
moving file's name) and group (a label copied into the summary)."""

_EPILOG = """\
DIR/summary.csv columns: name, group, mi_before, mi_after (nats), iterations,
seconds (the registration's), converged, warning, error (the message when the pair
failed; the batch goes on).

Resumable: a rerun into the same DIR skips the pairs whose outputs are complete and
registers the others (failed ones too). Each pair's files are written all at once.

exit status: 0 every pair registered, 1 a pair failed or the batch could not start
(one line on standard error), 2 usage."""


class BatchError(Exception):
    """A failure of the whole batch (not of one pair), reported as one line."""


@dataclass(frozen=True)
class Pair:
    """One row of PAIRS.csv: ``fixed`` and ``moving`` absolute paths, its folder name, a label."""

    name: str
    group: str
    fixed: str
    moving: str


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Add the ``register-many`` subcommand to an ``argparse`` subparsers object."""
    p = subparsers.add_parser(
        "register-many", help="register many pairs of scans listed in a CSV, in parallel or "
        "on a Dask cluster, resumable", description=_DESCRIPTION, epilog=_EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("pairs", metavar="PAIRS.csv", help="the pairs: columns fixed, moving "
                   "[, name, group]")
    p.add_argument("--out", metavar="DIR", required=True,
                   help="output folder: DIR/<name>/ per pair and DIR/summary.csv")
    p.add_argument("--jobs", metavar="J", type=int, default=os.cpu_count() or 1,
                   help=f"pairs at once: worker processes (default: the {os.cpu_count()} "
                        "cores; 1 runs them one by one in this process)")
    p.add_argument("--backend", choices=BACKENDS, default="loky",
                   help="joblib's loky processes (default) or a Dask cluster")
    p.add_argument("--scheduler", metavar="ADDRESS", default=None,
                   help="address of an existing Dask scheduler, e.g. tcp://host:8786 "
                        "(default with --backend dask: a LocalCluster of --jobs workers)")
    p.set_defaults(register_options=_add_register_options(p))
    return p


def _add_register_options(p: argparse.ArgumentParser) -> tuple[str, ...]:
    """Give ``p`` every option of ``register`` but ``--out`` (the same actions, so the same
    names, defaults, choices and help); return their ``dest`` names."""
    from liegeo import cli_register

    register = cli_register.add_parser(argparse.ArgumentParser().add_subparsers())
    group = p.add_argument_group("register's options, for every pair")
    dests = []
    for action in register._actions:
        if action.option_strings and action.dest not in _NOT_COPIED:
            group._add_action(action)
            dests.append(action.dest)
    return tuple(dests)


def main(args: argparse.Namespace) -> int:
    """Run ``register-many`` for parsed arguments; return the exit status."""
    try:
        rows = run(args)
    except BatchError as err:
        print(f"liegeo register-many: error: {err}", file=sys.stderr)
        return 1
    return 1 if any(row["error"] for row in rows) else 0


def run(args: argparse.Namespace) -> list[dict]:
    """Register every pair not already complete in ``args.out``; return the summary rows
    (in the CSV's order).

    Raises
    ------
    BatchError
        PAIRS.csv unreadable or malformed, DIR unusable, other options than DIR's.
    """
    from liegeo._notebook_env import redraws_in_place

    pairs = read_pairs(args.pairs)
    out = pathlib.Path(args.out)
    options = {d: getattr(args, d) for d in args.register_options if d != "quiet"}
    _claim(out, options)
    rows = _read_summary(out / SUMMARY)
    todo = [p for p in pairs if not _complete(p, out / p.name, rows.get(p.name))]
    bar = redraws_in_place(sys.stderr)            # a tqdm bar, else one line per pair
    say = _say(quiet=args.quiet or bar)
    for p in pairs:
        if p not in todo:
            say(f"{p.name}: complete, skipped")
    rows = {p.name: rows[p.name] for p in pairs if p not in todo}
    tasks = [_task(p, out, options) for p in todo]

    def each(k: int, row: dict) -> None:
        rows[row["name"]] = row
        _write_summary(out / SUMMARY, [rows[p.name] for p in pairs if p.name in rows])
        say(f"[{len(rows)}/{len(pairs)}] {_describe(row)}")

    _write_summary(out / SUMMARY, [rows[p.name] for p in pairs if p.name in rows])
    if tasks:
        _run_tasks(tasks, args, each)
    ordered = [rows[p.name] for p in pairs]
    if bar and not args.quiet:                    # the failures, after the bar
        for row in ordered:
            if row["error"]:
                print(f"liegeo register-many: {_describe(row)}", file=sys.stderr)
    failed = sum(bool(r["error"]) for r in ordered)
    print(f"registered {len(tasks) - failed} of {len(pairs)} pairs ({len(pairs) - len(tasks)} "
          f"already complete, {failed} failed); summary in {out / SUMMARY}")
    return ordered


def _run_tasks(tasks: list[dict], args: argparse.Namespace, each) -> None:
    """:func:`register_one` over ``tasks`` on the chosen backend, ``each`` told of every row."""
    from liegeo.reproduce.backends import pool

    def log(line: str) -> None:
        if not args.quiet:
            print(f"liegeo {line}", file=sys.stderr, flush=True)

    try:
        with pool(args.jobs, args.backend, args.scheduler, log=log) as batch:
            batch(register_one, tasks, desc="register-many", unit="pair", each=each)
    except ValueError as err:                                  # --jobs, --scheduler
        raise BatchError(str(err)) from err
    except (OSError, TimeoutError) as err:                     # no such scheduler
        where = args.scheduler or "a local cluster"
        raise BatchError(f"cannot run the pairs on {where}: {err}") from err


def _say(quiet: bool):
    """One line on standard error per event (none with ``--quiet`` or under a bar)."""
    if quiet:
        return lambda line: None
    return lambda line: print(f"liegeo register-many: {line}", file=sys.stderr, flush=True)


def _describe(row: dict) -> str:
    if row["error"]:
        return f"{row['name']}: error: {row['error']}"
    return (f"{row['name']}: MI {float(row['mi_before']):.4f} -> {float(row['mi_after']):.4f} "
            f"nats, {row['iterations']} iterations, {float(row['seconds']):.1f} s"
            + (f"; warning: {row['warning']}" if row["warning"] else ""))


def _task(pair: Pair, out: pathlib.Path, options: dict) -> dict:
    """What a worker needs for one pair (picklable): its row's labels and register's args."""
    return {"name": pair.name, "group": pair.group,
            "args": {**options, "fixed": pair.fixed, "moving": pair.moving,
                     "out": str(out / pair.name), "quiet": True}}


def register_one(task: dict) -> dict:
    """Register one pair through ``register``'s own code path; return its summary row.

    Any failure is the row's ``error`` (the batch goes on); the warnings ``register``
    would print are its ``warning`` (one line each, joined by ``" | "``). A process runs
    one pair at a time (:data:`_ONE_PAIR_AT_A_TIME`): give Dask workers one thread each.
    """
    from liegeo import cli_register

    row = dict.fromkeys(COLUMNS, "")
    row.update(name=task["name"], group=task["group"])
    with _ONE_PAIR_AT_A_TIME, warnings.catch_warnings(record=True) as caught:
        try:
            _, record = cli_register.run_pair(argparse.Namespace(**task["args"]))
        except cli_register.CommandError as err:
            row["error"] = str(err)
        except Exception as err:      # any crash of one pair: recorded, the batch goes on
            row["error"] = f"{type(err).__name__}: {' '.join(str(err).split())}"
        else:
            row.update(mi_before=repr(record["mi_before"]), mi_after=repr(record["mi_after"]),
                       iterations=str(record["iterations"]), seconds=f"{record['seconds']:.3f}",
                       converged=str(record["converged"]))
    texts = [cli_register.warning_text(w.message) for w in caught]
    row["warning"] = " | ".join(dict.fromkeys(texts))             # each once, in order
    return row


# ------------------------------------------------------------------ PAIRS.csv
def read_pairs(path: str | os.PathLike) -> list[Pair]:
    """The pairs of a PAIRS.csv, paths made absolute (relative ones: to the CSV's folder).

    Raises
    ------
    BatchError
        No such file, no ``fixed``/``moving`` column, an unknown column, an empty cell,
        no row, or a name that is not unique or not a plain folder name.
    """
    path = pathlib.Path(path)
    try:
        with open(path, newline="", encoding="utf-8-sig") as f:
            table = list(csv.reader(f))
    except OSError as err:
        raise BatchError(f"PAIRS.csv: cannot read {str(path)!r}: {err.strerror}") from err
    table = [r for r in table if any(c.strip() for c in r)]        # blank lines dropped
    if not table:
        raise BatchError(f"PAIRS.csv: {str(path)!r} is empty")
    header = [c.strip().lower() for c in table[0]]
    missing = [c for c in ("fixed", "moving") if c not in header]
    unknown = [c for c in header if c not in ("fixed", "moving", "name", "group")]
    if missing or unknown or len(set(header)) != len(header):
        raise BatchError(f"PAIRS.csv: the header must name the columns fixed, moving and "
                         f"optionally name, group (each once); got {', '.join(header)}")
    pairs = [_pair(dict(zip(header, (c.strip() for c in r), strict=False)), k, path.parent)
             for k, r in enumerate(table[1:], start=2)]
    if not pairs:
        raise BatchError(f"PAIRS.csv: {str(path)!r} lists no pair")
    seen: dict[str, int] = {}
    for k, p in enumerate(pairs, start=2):
        if p.name in seen:
            raise BatchError(f"PAIRS.csv: the name {p.name!r} of line {k} is also that of line "
                             f"{seen[p.name]}; names must be unique (add a name column)")
        seen[p.name] = k
    return pairs


def _pair(cells: dict, line: int, folder: pathlib.Path) -> Pair:
    for column in ("fixed", "moving"):
        if not cells.get(column):
            raise BatchError(f"PAIRS.csv: line {line} has no {column} path")
    fixed, moving = ((folder / os.path.expanduser(cells[c])).resolve() for c in ("fixed",
                                                                              "moving"))
    name = cells.get("name") or _stem(moving)
    if (name in (".", "..", SUMMARY, OPTIONS) or name[:1] == "."
            or any(s in name for s in ("/", "\\", os.sep))):
        raise BatchError(f"PAIRS.csv: line {line}: {name!r} is not a plain folder name "
                         "(no slash, not starting with '.')")
    return Pair(name, cells.get("group", ""), str(fixed), str(moving))


def _stem(path: pathlib.Path) -> str:
    """``sub-01_T1w`` of ``…/sub-01_T1w.nii.gz``; a folder's (DICOM series) own name."""
    name = path.name[:-3] if path.name.endswith(".gz") else path.name
    return pathlib.Path(name).stem if "." in name.lstrip(".") else name


# ------------------------------------------------------------------ DIR
def _claim(out: pathlib.Path, options: dict) -> None:
    """Make DIR and record the options there; refuse a DIR made with other options."""
    if out.exists() and not out.is_dir():
        raise BatchError(f"--out {str(out)!r} is a file; expected a folder (new or existing)")
    record = out / OPTIONS
    wanted = json.loads(json.dumps(options))                     # tuples as lists, as read
    if record.is_file():
        try:
            before = json.loads(record.read_text())["options"]
        except (OSError, ValueError, KeyError) as err:
            raise BatchError(f"cannot read {str(record)!r}: {err}") from err
        if before != wanted:
            changed = sorted(k for k in set(before) | set(wanted)
                             if before.get(k) != wanted.get(k))
            raise BatchError(f"{str(out)!r} holds pairs registered with other options "
                             f"({', '.join(changed)}); use another --out or the same options")
        return
    try:
        out.mkdir(parents=True, exist_ok=True)
        _atomic_write(record, json.dumps({"options": wanted}, indent=2) + "\n")
    except OSError as err:
        raise BatchError(f"cannot write to {str(out)!r}: {err.strerror or err}") from err


def _complete(pair: Pair, folder: pathlib.Path, row: dict | None) -> bool:
    """Whether ``pair`` is done in ``folder``: a row without error, every output file, and
    a transform.json naming the same FIXED and MOVING."""
    if row is None or row.get("error") or not all((folder / f).is_file() for f in OUTPUTS):
        return False
    if not any((folder / f"moving_resampled{s}").is_file() for s in (".nii.gz", ".png")):
        return False
    try:
        record = json.loads((folder / "transform.json").read_text())
        return (record["fixed"]["path"], record["moving"]["path"]) == (pair.fixed, pair.moving)
    except (OSError, ValueError, KeyError, TypeError):
        return False


def _read_summary(path: pathlib.Path) -> dict[str, dict]:
    """The rows of an earlier summary.csv by name (none if it is missing or not ours)."""
    try:
        with open(path, newline="", encoding="utf-8") as f:
            reader = csv.DictReader(f)
            if tuple(reader.fieldnames or ()) != COLUMNS:
                return {}
            return {row["name"]: row for row in reader}
    except OSError:
        return {}


def _write_summary(path: pathlib.Path, rows: list[dict]) -> None:
    """``rows`` as summary.csv, replacing the old one at once (never half-written)."""
    import io

    text = io.StringIO()
    writer = csv.DictWriter(text, fieldnames=COLUMNS, lineterminator="\n")
    writer.writeheader()
    writer.writerows({c: row[c] for c in COLUMNS} for row in rows)
    _atomic_write(path, text.getvalue())


def _atomic_write(path: pathlib.Path, text: str) -> None:
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    try:
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)                  # mkstemp's 0600 would stay
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
        os.replace(tmp, path)
    except BaseException:
        pathlib.Path(tmp).unlink(missing_ok=True)
        raise
