"""A fork server for the real-CLI tests: ``python -m <module> <args>`` without re-importing torch.

Each command-line test used to pay ~6.5 s of CPU importing torch, tensordict, TorchRL and Hydra
before the command did anything; ~150 launches made that most of the suite. Here one server
process per test worker imports those libraries once (and nothing of buv), then forks a child per
command. The child becomes what ``python -m`` would have made of the command: it takes the test's
pipes as its stdin/stdout/stderr, the test's environment, working directory, argv and SIGINT
disposition, then runs the module as ``__main__`` with ``runpy`` (what ``-m`` does). A command
that raises ends through the interpreter's own shutdown, so its traceback, exit status and a
KeyboardInterrupt's exit by signal are those of a real process; one that returns or calls
``sys.exit`` ends as that shutdown does, less its teardown of every module (``_exit``). A fork
copies threads' locks but not the threads, so the server refuses to serve if its imports started
a thread. The preloaded
objects are frozen out of the garbage collector's reach (``gc.freeze``) before the first fork,
so that a child's collections do not write to, and so copy, the pages it shares with the server.

The test side gets a ``ForkedProcess`` with the part of ``subprocess.Popen`` the tests use
(``pid`` is the child's own, so signals go straight to it). The child is the server's child, not
the test's, so the server reports each exit status over the request's socket, and kills the child
if the test side goes away first.

What cannot be forked runs as a plain subprocess (tests/conftest.py's ``popen_m`` decides): an
environment whose ``PYTHONPATH`` differs from the server's (a test that hides a library), a
command that needs a ``preexec_fn``, and everything under ``BUV_TEST_FORK=0`` (the whole suite as
plain subprocesses, for when a fork is suspected).
"""

from __future__ import annotations

import array
import gc
import io
import json
import os
import selectors
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

# Imported once by the server; each costs seconds in a fresh interpreter. Nothing of buv: a test
# may change what buv reads at import (its environment), so buv is imported by each child.
PRELOAD = ("torch", "tensordict", "torchrl", "torchrl.envs", "torchrl.objectives",
           "torchrl.collectors", "torchrl.data", "hydra", "omegaconf", "numpy", "scipy.stats",
           "matplotlib", "matplotlib.pyplot", "wandb", "tqdm", "filelock", "gymnasium")
_MAXFDS = 3


def _recv_request(conn: socket.socket) -> tuple[dict, list[int]]:
    fds = array.array("i")
    data = b""
    while not data.endswith(b"\n"):
        msg, anc, _, _ = conn.recvmsg(1 << 16, socket.CMSG_SPACE(_MAXFDS * fds.itemsize))
        if not msg:
            raise EOFError
        for level, kind, payload in anc:
            if level == socket.SOL_SOCKET and kind == socket.SCM_RIGHTS:
                fds.frombytes(payload[: len(payload) - len(payload) % fds.itemsize])
        data += msg
    return json.loads(data), list(fds)


def _child(request: dict, fds: list[int]) -> None:
    """In the forked child: become ``python -m <module>`` and never return to the server loop."""
    for i, fd in enumerate(fds):
        os.dup2(fd, i)
        os.close(fd)
    os.chdir(request["cwd"])
    os.environ.clear()
    os.environ.update(request["env"])
    signal.signal(signal.SIGCHLD, signal.SIG_DFL)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    # What the interpreter does at start-up: Python's handler unless SIGINT came in ignored.
    signal.signal(signal.SIGINT,
                  signal.SIG_IGN if request["sigint_ignored"] else signal.default_int_handler)
    sys.argv = [request["module"], *request["args"]]
    sys.path[:] = [os.getcwd(), *(p for p in sys.path[1:] if p != str(Path(__file__).parent))]
    import runpy

    try:
        runpy.run_module(request["module"], run_name="__main__", alter_sys=True)
        code = 0
    except SystemExit as e:  # as the interpreter reads it: None is 0, a non-integer is printed
        code = e.code
        if code is None:
            code = 0
        elif not isinstance(code, int):
            print(code, file=sys.stderr)
            code = 1
    _exit(code)  # any other exception: the interpreter's own traceback, exit status and signal


def _exit(code: int) -> None:
    """End a command that finished or called ``sys.exit``, as the interpreter's shutdown does up
    to its last step: wait for the non-daemon threads, run the ``atexit`` handlers (logging,
    wandb, multiprocessing, ``weakref.finalize``), flush stdout and stderr. The last step, tearing
    down every module, is skipped: it would write to each preloaded object, copying the pages the
    child shares with the server (0.5 s a launch), and nothing of a command's output is left to
    it."""
    import atexit
    import threading

    threading._shutdown()
    atexit._run_exitfuncs()
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):
            code = code or 120  # what the interpreter returns when the final flush fails
    os._exit(code & 0xFF)


def serve(path: str) -> None:
    """The server: preload, then fork a child per request until the test side closes."""
    import importlib

    for name in PRELOAD:
        try:
            importlib.import_module(name)
        except ImportError:
            pass
    # Into the permanent generation: a child's collections, and its interpreter's shutdown, then
    # leave the preloaded heap alone instead of touching every object's header and so copying
    # the server's ~850 MB page by page (1.3 s of each launch went there; docs/performance.md).
    gc.collect()
    gc.freeze()
    threads = os.listdir("/proc/self/task")
    if len(threads) > 1:
        print(f"threaded: {len(threads)} threads after the imports", flush=True)
        return
    listener = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    listener.bind(path)
    listener.listen(64)
    wake_r, wake_w = os.pipe()
    os.set_blocking(wake_w, False)
    signal.set_wakeup_fd(wake_w)
    signal.signal(signal.SIGCHLD, lambda *_: None)
    sel = selectors.DefaultSelector()
    sel.register(listener, selectors.EVENT_READ, "accept")
    sel.register(wake_r, selectors.EVENT_READ, "child")
    children: dict[int, socket.socket] = {}
    parent = os.getppid()
    print("ready", flush=True)
    while os.getppid() == parent:  # a test process killed outright leaves no server behind
        for key, _ in sel.select(timeout=1.0):
            if key.data == "accept":
                conn, _ = listener.accept()
                try:
                    request, fds = _recv_request(conn)
                except (EOFError, ValueError):
                    conn.close()
                    continue
                sys.stdout.flush()
                sys.stderr.flush()
                pid = os.fork()
                if pid == 0:
                    sel.close()
                    for sock in (listener, conn, *children.values()):
                        sock.close()
                    for fd in (wake_r, wake_w):
                        os.close(fd)
                    signal.set_wakeup_fd(-1)
                    _child(request, fds)
                    return  # to the interpreter's shutdown, as a finished ``python -m``
                for fd in fds:
                    os.close(fd)
                conn.sendall(f"pid {pid}\n".encode())
                children[pid] = conn
                sel.register(conn, selectors.EVENT_READ, pid)
            elif key.data == "child":
                os.read(wake_r, 4096)
                while True:  # also the children killed below, whose test side is gone
                    try:
                        pid, status = os.waitpid(-1, os.WNOHANG)
                    except ChildProcessError:
                        break
                    if pid == 0:
                        break
                    conn = children.pop(pid, None)
                    if conn is not None:
                        sel.unregister(conn)
                        try:
                            conn.sendall(f"exit {os.waitstatus_to_exitcode(status)}\n".encode())
                        except OSError:
                            pass
                        conn.close()
            else:  # the test side closed before its child ended: as if its process were gone
                pid = key.data
                if not key.fileobj.recv(1):
                    sel.unregister(key.fileobj)
                    key.fileobj.close()
                    children.pop(pid, None)
                    try:
                        os.kill(pid, signal.SIGKILL)
                    except ProcessLookupError:
                        pass
    for pid in children:
        try:
            os.kill(pid, signal.SIGKILL)
        except ProcessLookupError:
            pass


class ForkedProcess:
    """The part of ``subprocess.Popen`` the tests use, for a child of the fork server."""

    def __init__(self, conn: socket.socket, args: list[str], stdout, stderr, text: bool):
        self.args = args
        self._conn = conn
        self._buf = b""
        self.returncode: int | None = None
        self.pid = int(self._line().split()[1])
        self.stdout = os.fdopen(stdout, "r" if text else "rb") if stdout is not None else None
        self.stderr = os.fdopen(stderr, "r" if text else "rb") if stderr is not None else None

    def _line(self, timeout: float | None = None) -> str:
        self._conn.settimeout(timeout)
        while b"\n" not in self._buf:
            chunk = self._conn.recv(256)
            if not chunk:
                raise RuntimeError("the fork server went away")
            self._buf += chunk
        line, self._buf = self._buf.split(b"\n", 1)
        return line.decode()

    def _status(self, timeout: float | None) -> None:
        try:
            self.returncode = int(self._line(timeout).split()[1])
        except (TimeoutError, BlockingIOError):
            return
        self._conn.close()

    def poll(self) -> int | None:
        if self.returncode is None:
            self._status(0)
        return self.returncode

    def wait(self, timeout: float | None = None) -> int:
        if self.returncode is None:
            self._status(timeout)
            if self.returncode is None:
                raise subprocess.TimeoutExpired(self.args, timeout)
        return self.returncode

    def send_signal(self, sig: int) -> None:
        if self.poll() is None:
            os.kill(self.pid, sig)

    def terminate(self) -> None:
        self.send_signal(signal.SIGTERM)

    def kill(self) -> None:
        self.send_signal(signal.SIGKILL)

    def communicate(self, timeout: float | None = None):
        deadline = None if timeout is None else time.monotonic() + timeout
        streams = [s for s in (self.stdout, self.stderr) if s is not None]
        chunks: dict[int, list[bytes]] = {s.fileno(): [] for s in streams}
        sel = selectors.DefaultSelector()
        for s in streams:
            sel.register(s.fileno(), selectors.EVENT_READ)
        while sel.get_map():
            left = None if deadline is None else deadline - time.monotonic()
            if left is not None and left <= 0:
                sel.close()
                raise subprocess.TimeoutExpired(self.args, timeout)
            for key, _ in sel.select(left):
                data = os.read(key.fd, 1 << 16)
                if data:
                    chunks[key.fd].append(data)
                else:
                    sel.unregister(key.fd)
        sel.close()
        self.wait(None if deadline is None else max(deadline - time.monotonic(), 0.01))
        out = []
        for s in (self.stdout, self.stderr):
            if s is None:
                out.append(None)
                continue
            data = b"".join(chunks[s.fileno()])
            # as subprocess's text mode reads it: locale encoding, universal newlines
            out.append(io.TextIOWrapper(io.BytesIO(data)).read() if "b" not in s.mode else data)
            s.close()
        return tuple(out)


class ForkServer:
    """One server per test process, started on first use."""

    def __init__(self, env: dict[str, str], tmp: Path):
        self.env = env
        self.path = str(tmp / f"fork-{os.getpid()}.sock")
        self.proc: subprocess.Popen | None = None

    def _start(self) -> None:
        if os.path.exists(self.path):
            os.unlink(self.path)
        self.log = Path(self.path).with_suffix(".log")
        with self.log.open("wb") as log:
            self.proc = subprocess.Popen(
                [sys.executable, "-c", f"import forkserver; forkserver.serve({self.path!r})"],
                env={**self.env, "PYTHONPATH": os.pathsep.join(
                    [str(Path(__file__).parent), self.env["PYTHONPATH"]])},
                stdout=subprocess.PIPE, stdin=subprocess.DEVNULL, stderr=log)
        line = self.proc.stdout.readline()
        if line.strip() != b"ready":
            raise RuntimeError(f"the fork server did not start: {line!r}\n"
                               f"{self.log.read_text()[-3000:]}")

    def popen(self, module: str, args: list[str], *, cwd, env: dict[str, str],
              capture: bool = True, text: bool = True,
              sigint_ignored: bool | None = None) -> ForkedProcess:
        """``python -m module *args``; ``sigint_ignored`` None: as this process has it."""
        if self.proc is None or self.proc.poll() is not None:
            self._start()
        conn = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        conn.connect(self.path)
        theirs = [os.open(os.devnull, os.O_RDONLY)]
        read_ends: list[int | None] = []
        for fd in (1, 2):
            if capture:
                r, w = os.pipe()
                theirs.append(w)
                read_ends.append(r)
            else:
                theirs.append(os.dup(fd))
                read_ends.append(None)
        if sigint_ignored is None:
            sigint_ignored = signal.getsignal(signal.SIGINT) is signal.SIG_IGN
        request = {"module": module, "args": list(args), "cwd": str(cwd), "env": env,
                   "sigint_ignored": sigint_ignored}
        conn.sendmsg([json.dumps(request).encode() + b"\n"],
                     [(socket.SOL_SOCKET, socket.SCM_RIGHTS, array.array("i", theirs))])
        for fd in theirs:
            os.close(fd)
        return ForkedProcess(conn, [sys.executable, "-m", module, *args], read_ends[0],
                             read_ends[1], text)

    def close(self) -> None:
        if self.proc is not None and self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait()
        if os.path.exists(self.path):
            os.unlink(self.path)
