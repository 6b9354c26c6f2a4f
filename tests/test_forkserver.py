"""The fork server (tests/forkserver.py) runs a command as ``python -m`` does: the same output, the
same exit status, a traceback and exit code 1 for an uncaught error, exit by signal for an
uncaught KeyboardInterrupt, and a child killed when its test side goes away."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import ROOT, _fork_server, cli_env, popen_m, run_m


@pytest.fixture(scope="module")
def server():
    s = _fork_server(cli_env())
    if s is None:
        pytest.skip("BUV_TEST_FORK=0: every command runs as a plain subprocess")
    return s


def untimed(text: str) -> str:
    """Without the log lines' timestamps."""
    return re.sub(r"^\[\d{4}-\d\d-\d\d [\d:,]+\]", "[time]", text, flags=re.M)


def plain(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", *args], cwd=ROOT, env=cli_env(),
                          capture_output=True, text=True, timeout=300)


@pytest.mark.parametrize("args", [("buv.eval", "pid.p_r=-1"), ("buv.train", "--help")])
def test_a_forked_command_prints_and_exits_as_python_m(server, args, tmp_path):
    args = (*args, f"hydra.run.dir={tmp_path}") if "=" in args[1] else args
    forked, real = run_m(*args), plain(*args)
    assert [forked.returncode, *map(untimed, (forked.stdout, forked.stderr))] == \
        [real.returncode, *map(untimed, (real.stdout, real.stderr))]
    assert forked.stdout or forked.stderr


def test_uncaught_errors_and_ctrl_c_end_the_child_as_they_end_an_interpreter(server, tmp_path):
    (tmp_path / "boom.py").write_text("raise ValueError('boom')\n")
    (tmp_path / "hang.py").write_text("import time\nprint('up', flush=True)\ntime.sleep(60)\n")
    proc = popen_m("boom", cwd=tmp_path)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 1 and "ValueError: boom" in err and "Traceback" in err, err

    proc = popen_m("hang", cwd=tmp_path, sigint_default=True)
    assert proc.stdout.readline() == "up\n"
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == -signal.SIGINT and "KeyboardInterrupt" in err, (proc.returncode, err)


def test_a_child_whose_test_side_goes_away_is_killed(server, tmp_path):
    (tmp_path / "hang.py").write_text("import time\nprint('up', flush=True)\ntime.sleep(60)\n")
    proc = popen_m("hang", cwd=tmp_path)
    assert proc.stdout.readline() == "up\n"
    proc._conn.close()  # what the test process's death does to the socket
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline:
        try:
            os.kill(proc.pid, 0)
        except ProcessLookupError:
            return
        time.sleep(0.05)
    os.kill(proc.pid, signal.SIGKILL)
    pytest.fail("the orphaned child was still running after 30 s")


def _running(pid: int) -> bool:
    try:
        return "\nState:\tZ" not in Path(f"/proc/{pid}/status").read_text()
    except FileNotFoundError:
        return False


def test_a_server_whose_test_process_dies_goes_too(server, tmp_path):
    code = ("import os, sys; from pathlib import Path; sys.path.insert(0, 'tests'); "
            "from forkserver import ForkServer; from conftest import cli_env; "
            f"s = ForkServer(cli_env(), Path({str(tmp_path)!r})); s._start(); "
            "print(s.proc.pid, flush=True); os._exit(0)")
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=cli_env(),
                         capture_output=True, text=True, timeout=120)
    pid = int(out.stdout.split()[0])
    deadline = time.monotonic() + 30
    while _running(pid) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not _running(pid), "the fork server outlived its test process"
