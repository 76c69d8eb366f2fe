"""``liegeo serve``: a command it runs gives what the same command gives in its own process
(files, modes, summary, warnings, errors, exit status), Ctrl-C interrupts the command and
not the server, and a command finds only a server of its own code."""

import json
import os
import pathlib
import signal
import socket
import subprocess
import sys
import threading

import nibabel
import numpy as np
import pytest
from scipy.ndimage import affine_transform
from scipy.spatial.transform import Rotation

from liegeo import cli_server, data

ROOT = pathlib.Path(__file__).resolve().parent.parent

#: Seconds a server may take to start: imports, then the warm-up's two small registrations
#: (3-6 s on an idle 2-core machine; the margin is for a loaded one).
START_TIMEOUT = 240

pytestmark = pytest.mark.skipif(not hasattr(socket, "send_fds"), reason="POSIX only")


def environment(runtime: pathlib.Path, **extra) -> dict:
    env = {k: v for k, v in os.environ.items() if k != cli_server.NO_SERVER}
    env.update(PYTHONPATH=str(ROOT), XDG_RUNTIME_DIR=str(runtime), OPENBLAS_NUM_THREADS="1")
    env.update(extra)
    return env


class Server:
    """A ``liegeo serve`` process and the lines it logged (read by a thread as they come)."""

    def __init__(self, env: dict, idle: float = 10.0):
        self.env, self.log, self.changed = env, [], threading.Condition()
        self.process = subprocess.Popen(
            [sys.executable, "-m", "liegeo", "serve", "--idle", str(idle)], env=env,
            stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
            text=True)
        threading.Thread(target=self._read, daemon=True).start()
        self.wait_for(lambda: any("ready at" in line for line in self.log), START_TIMEOUT)

    def _read(self) -> None:
        for line in self.process.stderr:
            with self.changed:
                self.log.append(line)
                self.changed.notify_all()

    def wait_for(self, condition, timeout: float) -> None:
        with self.changed:
            if not self.changed.wait_for(condition, timeout):
                raise AssertionError(f"the server's log never met the condition: "
                                     f"{''.join(self.log)}")

    def served(self, before: int, count: int) -> list[str]:
        """The first ``count`` commands the server logged after its first ``before`` lines
        (its log line follows its reply)."""
        def commands():
            return [line for line in self.log[before:] if ": status " in line]
        self.wait_for(lambda: len(commands()) >= count, 30)
        return commands()

    def stop(self) -> int:
        self.process.send_signal(signal.SIGTERM)
        return self.process.wait(timeout=60)


@pytest.fixture(scope="module")
def pair(tmp_path_factory) -> tuple[pathlib.Path, str, str]:
    """A folder holding the MNI T1 (2 mm) and a copy turned by 4° and moved by 3 mm."""
    folder = tmp_path_factory.mktemp("serve_pair")
    src = data.mri_t1("volume", 2).array
    rot = Rotation.from_rotvec(np.deg2rad([2.0, -3.0, 1.5])).as_matrix()
    centre = (np.asarray(src.shape) - 1) / 2
    moved = affine_transform(src, rot, offset=centre - rot @ centre + [1.5, -1.0, 0.5], order=3)
    affine = np.diag([-2.0, -2.0, 2.0, 1.0])
    for name, array in (("fixed", src), ("moving", moved)):
        nii = nibabel.Nifti1Image(np.asarray(array, np.float32), affine)
        nii.set_sform(affine, code="scanner")
        nii.set_qform(affine, code="scanner")
        nibabel.save(nii, folder / f"{name}.nii.gz")
    return folder, "fixed.nii.gz", "moving.nii.gz"


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    runtime = tmp_path_factory.mktemp("runtime")
    env = environment(runtime)
    running = Server(env)
    yield running
    assert running.stop() == 0
    assert not list(runtime.glob("liegeo-*/*.sock"))         # it removed its socket


def command(argv, env, cwd, umask=0o027, **kwargs) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "liegeo", *argv], env=env, cwd=cwd,
                          capture_output=True, text=True, timeout=600,
                          preexec_fn=lambda: os.umask(umask), **kwargs)


def untimed(record):
    """``record`` without its ``seconds``, at any depth."""
    if isinstance(record, dict):
        return {k: untimed(v) for k, v in record.items() if k != "seconds"}
    return [untimed(v) for v in record] if isinstance(record, list) else record


def test_a_command_it_runs_gives_what_its_own_process_gives(server, pair):
    folder, fixed, moving = pair
    before = len(server.log)
    runs = {}
    for how, env in (("served", server.env), ("own", {**server.env, cli_server.NO_SERVER: "1"})):
        runs[how] = command(["register", fixed, moving, "--out", how], env, folder)
        assert runs[how].returncode == 0, runs[how].stderr
    log = server.served(before, 1)
    assert len(log) == 1 and "--out served: status 0" in log[0]    # it ran one, not both
    a, b = (json.loads((folder / how / "transform.json").read_text()) for how in runs)
    assert a["world_matrix_lps"] == b["world_matrix_lps"] and a["mi_after"] == b["mi_after"]
    with np.load(folder / "served" / "history.npz") as h1, \
            np.load(folder / "own" / "history.npz") as h2:
        assert sorted(h1) == sorted(h2)
        for key in h1:
            if h1[key].dtype.kind == "U":                   # the JSON record: times aside
                assert untimed(json.loads(str(h1[key]))) == untimed(json.loads(str(h2[key])))
            else:
                np.testing.assert_array_equal(h1[key], h2[key])
    modes = {how: {f.name: f.stat().st_mode for f in (folder / how).iterdir()} for how in runs}
    assert modes["served"] == modes["own"]                  # the command's umask, not the server's
    assert all(mode & 0o027 == 0 for mode in modes["served"].values())

    lines = {how: run.stdout.splitlines() for how, run in runs.items()}
    assert lines["served"][0].rsplit(",", 1)[0] == lines["own"][0].rsplit(",", 1)[0]  # ", 0.9 s"
    assert lines["served"][1].replace("served", "own") == lines["own"][1]


def test_warnings_errors_and_usage_reach_the_command_every_time(server, pair, tmp_path):
    folder, fixed, _ = pair
    before = len(server.log)
    image = nibabel.load(folder / fixed)
    bare = nibabel.Nifti1Image(np.asarray(image.dataobj), None)     # qform and sform code 0
    bare.set_qform(None, code=0)
    bare.set_sform(None, code=0)
    nibabel.save(bare, tmp_path / "bare.nii.gz")
    env = server.env
    for k in range(2):                      # a warning is shown again to the next command
        out = command(["register", str(folder / fixed), "bare.nii.gz", "--out", f"o{k}",
                       "--quiet"], env, tmp_path)
        assert "qform" in out.stderr and "sform" in out.stderr, out.stderr
    missing = command(["register", "nothing.nii.gz", str(folder / fixed)], env, tmp_path)
    assert missing.returncode == 1 and missing.stderr.startswith("liegeo register: error:")
    usage = command(["register", "--bogus"], env, tmp_path)
    assert usage.returncode == 2 and "usage:" in usage.stderr
    assert "python -m liegeo register" in usage.stderr       # the command's own name
    helped = command(["register", "--help"], env, tmp_path)
    assert helped.returncode == 0 and "liegeo serve" in helped.stdout
    assert len(server.served(before, 5)) == 5           # all five ran in the server


def test_ctrl_c_interrupts_the_command_and_not_the_server(server, pair):
    folder, fixed, moving = pair
    before = len(server.log)
    process = subprocess.Popen(
        [sys.executable, "-m", "liegeo", "register", fixed, moving, "--out", "interrupted"],
        env=server.env, cwd=folder, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    first_level = process.stderr.readline()             # one line per level without a tty
    assert " /" in first_level, first_level
    process.send_signal(signal.SIGINT)
    _, err = process.communicate(timeout=120)
    assert process.returncode == cli_server.INTERRUPTED, err
    assert "interrupted; nothing written" in err
    assert not any(f.name.startswith((".interrupted", "interrupted")) for f in folder.iterdir())
    assert "status 130" in server.served(before, 1)[0]
    after = command(["register", fixed, moving, "--out", "after_ctrl_c", "--quiet"],
                    server.env, folder)
    assert after.returncode == 0 and "status 0" in server.served(before, 2)[1]


def test_a_fresh_process_is_interrupted_the_same_way(pair):
    """Ctrl-C in a command's own process: the optimiser's stop is not taken for an answer."""
    folder, fixed, moving = pair
    process = subprocess.Popen(
        [sys.executable, "-m", "liegeo", "register", fixed, moving, "--out", "own_ctrl_c"],
        env={**os.environ, "PYTHONPATH": str(ROOT), cli_server.NO_SERVER: "1"}, cwd=folder,
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert " /" in process.stderr.readline()
    process.send_signal(signal.SIGINT)
    out, err = process.communicate(timeout=120)
    assert process.returncode == cli_server.INTERRUPTED and out == "", (out, err)
    assert not any(f.name.startswith((".own_ctrl_c", "own_ctrl_c")) for f in folder.iterdir())


def test_a_command_finds_only_a_server_of_its_own_code(server, pair, tmp_path):
    folder, fixed, moving = pair
    before = len(server.log)
    other_path = {**server.env, "PYTHONPATH": os.pathsep.join([str(ROOT), str(tmp_path)])}
    out = command(["register", fixed, moving, "--out", "other", "--quiet"], other_path, folder)
    assert out.returncode == 0
    assert [line for line in server.log[before:] if "status" in line] == []   # its own process
    package = tmp_path / "pkg"
    (package / "sub").mkdir(parents=True)
    (package / "a.py").write_text("x = 1\n")
    (package / "sub" / "b.py").write_text("y = 2\n")
    key = cli_server.code_key(package)
    assert cli_server.code_key(package) == key
    stat = (package / "sub" / "b.py").stat()
    os.utime(package / "sub" / "b.py", ns=(stat.st_atime_ns, stat.st_mtime_ns + 1))
    edited = cli_server.code_key(package)
    (package / "c.py").write_text("")
    assert len({key, edited, cli_server.code_key(package)}) == 3


def test_a_second_server_is_refused_and_a_stale_socket_ignored(server, pair, tmp_path):
    second = subprocess.run([sys.executable, "-m", "liegeo", "serve"], env=server.env,
                            capture_output=True, text=True, timeout=120)
    assert second.returncode == 1 and "already listens" in second.stderr
    runtime = tmp_path / "runtime"
    env = environment(runtime)
    key = subprocess.run([sys.executable, "-c", "from liegeo import cli_server; "
                          "print(cli_server.socket_path())"], env=env, capture_output=True,
                         text=True, check=True).stdout.strip()
    stale = pathlib.Path(key)
    stale.parent.mkdir(parents=True, mode=0o700)
    with socket.socket(socket.AF_UNIX) as dead:         # bound, then closed: nobody listens
        dead.bind(str(stale))
    assert stale.exists()
    folder, fixed, moving = pair
    out = command(["register", fixed, moving, "--out", "stale", "--quiet"], env, folder)
    assert out.returncode == 0, out.stderr


def test_a_server_stops_by_itself_when_idle(tmp_path):
    runtime = tmp_path / "runtime"
    idle = Server(environment(runtime), idle=0.05)        # 3 s
    assert idle.process.wait(timeout=60) == 0
    idle.wait_for(lambda: any("without a command; stopped" in line for line in idle.log), 10)
    assert not list(runtime.glob("liegeo-*/*.sock"))
