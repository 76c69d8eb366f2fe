"""``liegeo serve``: one process kept ready to run ``liegeo register`` commands.

A fresh ``liegeo register`` spends about a second importing numpy, scipy and numba
before it reads an argument, and some tenths more the first time it runs each compiled
kernel: on a 1 M-voxel pair, longer than the registration itself. ``liegeo serve`` pays
both once. It imports what the command imports, runs the command on a small 2-D and a
small 3-D pair (outputs discarded), then listens on a Unix socket. While it runs,
``liegeo register …`` (the console script or ``python -m liegeo``) from the same
environment connects and hands over its standard streams, its folder, its environment
variables and its umask. It then waits and exits with the command's status. The server
runs the command exactly as a fresh process would (:func:`liegeo.__main__.run`), one
command at a time. Progress bars, the summary, warnings and errors appear where the
command was typed.

* **Which server.** The socket's name is a hash of the Python executable, of ``sys.path``
  (less its first entry, the script's or current folder) and of every liegeo source
  file's size and modification time. So a command only finds a server that runs the code
  it would run itself. After an edit or an upgrade, commands run in their own process
  until a new ``liegeo serve`` starts. The socket is in ``$XDG_RUNTIME_DIR/liegeo-<uid>/``
  (else the temporary folder's), a folder only its owner may enter.
* **Ctrl-C** on a command interrupts it in the server: exit status 130, and the results
  folder is left as it was, as in a fresh process. The server goes on.
* ``LIEGEO_NO_SERVER=1`` makes every command run in its own process.
* The server stops after ``--idle`` minutes without a command (default 30), or on Ctrl-C
  or SIGTERM in its own terminal.

POSIX only: it needs Unix sockets that pass file descriptors.
"""

from __future__ import annotations

# Only what a command needs to find a server and hand itself over is imported here (the
# server's own modules in its functions): a served command starts in 86 ms, not 105-115.
import hashlib
import json
import os
import pathlib
import socket
import sys
import time

#: typing.TYPE_CHECKING without importing typing (18 ms before a command is served)
TYPE_CHECKING = False
if TYPE_CHECKING:
    import argparse

#: Subcommands a running server takes: those whose start-up outweighs their work.
SERVED = ("register",)

#: This environment variable, set to anything but "" or "0", makes every command run in
#: its own process.
NO_SERVER = "LIEGEO_NO_SERVER"

#: Minutes without a command after which ``liegeo serve`` stops (``--idle``).
IDLE_MINUTES = 30.0

#: What a command sends to the server when Ctrl-C reaches it.
INTERRUPT = b"\x03"

#: The exit status of an interrupted command: 128 + SIGINT, what a shell reports.
INTERRUPTED = 130

#: The most a request's header may hold (its arguments and environment variables).
MAX_REQUEST = 1 << 20

#: The package whose source files name the server (:func:`code_key`).
PACKAGE = pathlib.Path(__file__).resolve().parent


def code_key(package: pathlib.Path = PACKAGE) -> str:
    """16 hex digits naming the code a process runs: the executable, ``sys.path[1:]`` and
    each ``.py`` file under ``package`` with its size and modification time (ns)."""
    digest = hashlib.sha256("\0".join([sys.executable, *sys.path[1:]]).encode())
    for folder, subfolders, files in os.walk(package):
        subfolders[:] = sorted(d for d in subfolders if d != "__pycache__")
        for name in sorted(f for f in files if f.endswith(".py")):
            stat = os.stat(os.path.join(folder, name))
            digest.update(f"\0{folder}/{name}\0{stat.st_size}\0{stat.st_mtime_ns}".encode())
    return digest.hexdigest()[:16]


def socket_path(key: str | None = None) -> pathlib.Path:
    """Where the server of the code :func:`code_key` names listens."""
    base = os.environ.get("XDG_RUNTIME_DIR")
    if not base:
        import tempfile

        base = tempfile.gettempdir()
    return pathlib.Path(base) / f"liegeo-{os.getuid()}" / f"{key or code_key()}.sock"


# ----------------------------------------------------------------- the command's side
def forward(argv: list[str], prog: str) -> int | None:
    """Run ``argv`` in a server of this code, if one listens: the command's exit status,
    else ``None`` (no server, :data:`NO_SERVER` set, or the server stopped before it
    began the command: run it here)."""
    if (not argv or argv[0] not in SERVED or os.environ.get(NO_SERVER, "") not in ("", "0")
            or not hasattr(socket, "send_fds")):
        return None
    path = socket_path()
    if not path.exists():
        return None
    sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    with sock:
        header = json.dumps({"argv": argv, "prog": prog, "cwd": os.getcwd(),
                             "environ": dict(os.environ), "umask": _umask()}).encode() + b"\n"
        try:
            sock.connect(str(path))
            sent = socket.send_fds(sock, [header], [0, 1, 2])
            sock.sendall(header[sent:])
        except OSError:                 # a stale socket, a closed standard stream
            return None
        return _await_status(sock)


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _await_status(sock: socket.socket) -> int | None:
    """The server's replies until the exit status; Ctrl-C is passed on (a second one
    leaves at once); ``None`` if the server stopped before it began the command."""
    buffer, started, interrupted = b"", False, False
    while True:
        try:
            chunk = sock.recv(4096)
        except KeyboardInterrupt:
            if interrupted or not started:
                return INTERRUPTED
            interrupted = True
            try:
                sock.sendall(INTERRUPT)
            except OSError:
                pass
            continue
        except OSError:
            chunk = b""
        if not chunk:
            if not started:
                return None
            print("liegeo: the 'liegeo serve' process stopped before the command ended; "
                  "run it again", file=sys.stderr)
            return 1
        *lines, buffer = (buffer + chunk).split(b"\n")
        for line in lines:
            reply = json.loads(line)
            if "status" in reply:
                return int(reply["status"])
            started = True


# ----------------------------------------------------------------- the server's side
#: ``liegeo serve --help``'s text: plain words, as the other commands' help.
DESCRIPTION = (
    "Keep one process ready to run 'liegeo register' commands. A fresh command spends\n"
    "about a second importing numpy, scipy and numba, and tenths more loading its kernels;\n"
    "the server pays both once (it runs 'register' on a small 2-D and 3-D pair first),\n"
    "then runs each command of this environment exactly as a fresh process would: its\n"
    "folder, environment, umask and terminal, its progress bars, warnings and exit status.\n"
    "Ctrl-C on a command interrupts it (status 130, nothing written); the server goes on.")


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Add the ``serve`` subcommand to an ``argparse`` subparsers object."""
    import argparse

    serve_ = subparsers.add_parser(
        "serve", help="keep a process ready to run 'register' commands",
        description=DESCRIPTION,
        epilog="While it runs, 'register' commands of this environment run in it; "
               f"{NO_SERVER}=1 runs a command in its own process. Stop it with Ctrl-C.",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    serve_.add_argument("--idle", type=float, default=IDLE_MINUTES, metavar="MINUTES",
                        help=f"stop after this many minutes without a command "
                             f"(default {IDLE_MINUTES:g})")
    return serve_


def main(args: argparse.Namespace) -> int:
    """Run ``liegeo serve`` for parsed arguments; return the exit status."""
    if not hasattr(socket, "send_fds"):
        print("liegeo serve: error: needs Unix sockets that pass file descriptors "
              "(Linux, macOS)", file=sys.stderr)
        return 1
    if not args.idle > 0:
        print(f"liegeo serve: error: --idle must be a positive number of minutes, not "
              f"{args.idle:g}", file=sys.stderr)
        return 2
    return serve(args.idle, args.run_command)


def serve(idle_minutes: float, run) -> int:
    """Warm up, then answer commands until ``idle_minutes`` pass without one (or Ctrl-C or
    SIGTERM); the exit status. ``run(argv, prog) -> status`` runs one command
    (:func:`liegeo.__main__.run`)."""
    import contextlib
    import signal

    path = socket_path()
    _private_folder(path.parent)
    if _listening(path):
        print(f"liegeo serve: error: a server of this code already listens at {path}",
              file=sys.stderr)
        return 1
    print("liegeo serve: warming up (imports; one small 2-D and one 3-D registration)",
          file=sys.stderr, flush=True)
    _warm_up(run)
    with contextlib.suppress(FileNotFoundError):
        path.unlink()                                   # a stale socket: nothing listened
    listener = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    listener.bind(str(path))
    inode = path.stat().st_ino
    listener.listen(16)
    listener.settimeout(idle_minutes * 60)
    signal.signal(signal.SIGUSR1, _on_interrupt)
    signal.signal(signal.SIGINT, _on_stop)
    signal.signal(signal.SIGTERM, _on_stop)
    print(f"liegeo serve: ready at {path}: 'register' commands of this environment run "
          f"here until {idle_minutes:g} minutes pass without one, or Ctrl-C",
          file=sys.stderr, flush=True)
    try:
        while True:
            try:
                conn, _ = listener.accept()
            except TimeoutError:
                print(f"liegeo serve: {idle_minutes:g} minutes without a command; stopped",
                      file=sys.stderr)
                break
            with conn:
                _answer(conn, run)
            if _STATE["stop"]:                          # stopped while a command ran
                raise KeyboardInterrupt
    except KeyboardInterrupt:
        print("liegeo serve: stopped", file=sys.stderr)
    finally:
        listener.close()
        with contextlib.suppress(OSError):
            if path.stat().st_ino == inode:             # still ours
                path.unlink()
    return 0


def _private_folder(folder: pathlib.Path) -> None:
    """``folder``, made if need be, owned by this user and closed to others."""
    folder.mkdir(mode=0o700, parents=True, exist_ok=True)
    stat = folder.stat()
    if stat.st_uid != os.getuid() or stat.st_mode & 0o077:
        raise SystemExit(f"liegeo serve: error: {folder} must belong to this user and be "
                         "closed to others (chmod 700)")


def _listening(path: pathlib.Path) -> bool:
    with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as probe:
        try:
            probe.connect(str(path))
        except OSError:
            return False
    return True


def _warm_up(run) -> None:
    """Import what ``register`` imports and run its compiled kernels once: the command
    itself on a small 3-D pair (the MNI T1 at 4 mm) and a 2-D one (its 2 mm slice), in a
    temporary folder, output discarded."""
    import contextlib
    import tempfile

    from liegeo import data
    from liegeo.data import _block_mean
    from liegeo.image import Image
    from liegeo.io import save

    volume = data.mri_t1("volume", 2)
    small = Image(_block_mean(volume.array, 2), tuple(2 * s for s in volume.spacing))
    with (tempfile.TemporaryDirectory(prefix="liegeo-serve-") as tmp,
          open(os.devnull, "w") as null, contextlib.redirect_stdout(null),
          contextlib.redirect_stderr(null)):
        for name, image in (("volume.nii.gz", small), ("slice.png", data.mri_t1("slice", 2))):
            image_path = str(save(image, os.path.join(tmp, name)))
            run(["register", image_path, image_path, "--out", os.path.join(tmp, name + ".out"),
                 "--quiet"], "liegeo")


def _on_interrupt(signum, frame) -> None:
    """SIGUSR1, raised by a connection's watcher: interrupt the command it asked for, if
    that command is the one running."""
    if _STATE["running"] is not None and _STATE["interrupt"] is _STATE["running"]:
        _STATE["interrupt"] = None
        raise KeyboardInterrupt


def _on_stop(signum, frame) -> None:
    """Ctrl-C or SIGTERM to the server: stop it, once its command (interrupted) ends."""
    _STATE["stop"] = True
    raise KeyboardInterrupt


#: The connection whose command runs, the one whose command Ctrl-C reached, and whether
#: the server was asked to stop.
_STATE: dict = {"running": None, "interrupt": None, "stop": False}


def _answer(conn: socket.socket, run) -> None:
    """One command: its request, its run, its exit status sent back."""
    import contextlib

    try:
        request, fds = _receive(conn)
    except (OSError, ValueError):
        return
    t = time.perf_counter()
    status = None
    try:
        if not _gone(conn):
            conn.sendall(b'{"started": true}\n')
            status = _run_in_place(request, fds, conn, run)
    except KeyboardInterrupt:                           # the server itself is stopped
        status = INTERRUPTED
        raise
    finally:
        for fd in fds:
            os.close(fd)
        with contextlib.suppress(OSError):
            if status is not None:
                conn.sendall(json.dumps({"status": status}).encode() + b"\n")
            conn.shutdown(socket.SHUT_RDWR)             # ends the watcher's wait
        print(f"liegeo serve: {' '.join(request['argv'])}: status {status}, "
              f"{time.perf_counter() - t:.2f} s", file=sys.stderr, flush=True)


def _receive(conn: socket.socket) -> tuple[dict, list[int]]:
    data, fds, _flags, _address = socket.recv_fds(conn, MAX_REQUEST, 3)
    try:
        while not data.endswith(b"\n") and len(data) < MAX_REQUEST:
            more = conn.recv(MAX_REQUEST)
            if not more:
                raise ConnectionError("the command left before its request was read")
            data += more
        if len(fds) != 3:
            raise ConnectionError("the request did not carry the three standard streams")
        return json.loads(data), fds
    except BaseException:
        for fd in fds:
            os.close(fd)
        raise


def _gone(conn: socket.socket) -> bool:
    """Whether the command already left (Ctrl-C while it waited for its turn)."""
    try:
        return conn.recv(1, socket.MSG_PEEK | socket.MSG_DONTWAIT) in (b"", INTERRUPT)
    except BlockingIOError:
        return False
    except OSError:
        return True


def _run_in_place(request: dict, fds: list[int], conn: socket.socket, run) -> int:
    """The command of ``request`` in this process, with its standard streams, folder,
    environment and umask; all four restored after."""
    import threading
    import warnings

    saved = [os.dup(k) for k in range(3)]
    environ, argv0, umask = dict(os.environ), sys.argv, os.umask(request["umask"])
    cwd, line_buffering = os.getcwd(), sys.stdout.line_buffering
    _flush()
    try:
        for k, fd in enumerate(fds):
            os.dup2(fd, k)
        sys.stdout.reconfigure(line_buffering=os.isatty(1))   # as a fresh process's
        os.environ.clear()
        os.environ.update(request["environ"])
        sys.argv = [request["prog"], *request["argv"]]
        try:
            os.chdir(request["cwd"])
        except OSError as err:
            print(f"liegeo: cannot run in {request['cwd']!r}: {err.strerror}", file=sys.stderr)
            return 1
        threading.Thread(target=_watch, args=(conn,), daemon=True).start()
        with warnings.catch_warnings():                 # each command sees its warnings
            return _run_interruptibly(request, conn, run)
    finally:
        _flush()
        for k in range(3):
            os.dup2(saved[k], k)
            os.close(saved[k])
        os.chdir(cwd)
        os.environ.clear()
        os.environ.update(environ)
        sys.argv = argv0
        os.umask(umask)
        sys.stdout.reconfigure(line_buffering=line_buffering)


def _run_interruptibly(request: dict, conn: socket.socket, run) -> int:
    import traceback

    try:
        _STATE["running"] = conn
        return run(request["argv"], request["prog"])
    except KeyboardInterrupt:           # Ctrl-C on the command, or to the server (it stops)
        print("\nliegeo: interrupted", file=sys.stderr)
        return INTERRUPTED
    except SystemExit as exit_:                         # argparse: usage errors, --help
        if exit_.code is None or isinstance(exit_.code, int):
            return exit_.code or 0
        print(exit_.code, file=sys.stderr)
        return 1
    except Exception:                                   # as Python reports it, then 1
        traceback.print_exc()
        return 1
    finally:
        _STATE["running"] = None


def _watch(conn: socket.socket) -> None:
    """Wait for Ctrl-C from the command (or its end: it left, or the server closed the
    connection) and ask the main thread to interrupt it."""
    import _thread
    import contextlib
    import signal

    with contextlib.suppress(OSError):
        conn.recv(16)
    if _STATE["running"] is conn:
        _STATE["interrupt"] = conn
        _thread.interrupt_main(signal.SIGUSR1)


def _flush() -> None:
    import contextlib

    for stream in (sys.stdout, sys.stderr):
        with contextlib.suppress(OSError, ValueError):
            stream.flush()
