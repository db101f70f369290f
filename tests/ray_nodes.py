"""A Ray cluster of several nodes on this host, started as a user starts machines: `ray start --head` for the head,
then `ray start --address HEAD` for each other node. Each node is its own raylet with its own object store and
worker processes, so a task on the second node reads what the command put in the head's object store through
Ray's object transfer, and imports the workbench itself, as on another machine (only the filesystem is shared).

Used by tests/test_executors_ray.py and bench/ray_evaluate.py. Each node is one `ray start --block` process,
started here in a session of its own and stopped by its id: SIGTERM stops the node's processes (raylet, object
store, workers; the head's GCS), then anything left in its process group is killed. `ray stop` is never run: it
stops every Ray instance of the user on the machine, other commands' included.
"""

from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
STARTED = "Ray runtime started"  # what `ray start` prints once its node has joined the cluster
START_S = 120.0  # the longest a node's start is waited for (a loaded machine takes tens of seconds)
STOP_S = 30.0  # the longest a node's graceful stop is waited for, before its processes are killed
OBJECT_STORE_BYTES = 256 << 20  # per node: the evaluation's worlds and models (tens of MB) and small results


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class Nodes:
    """The head and the other nodes, each of `cpus` CPUs, listening on 127.0.0.1 only, without a dashboard or
    usage statistics. Their workers import the workbench from this checkout (PYTHONPATH), as each machine of a
    cluster has it installed. A context manager: every node is stopped at exit, on error too."""

    def __init__(self) -> None:
        self.tmp = Path(tempfile.mkdtemp(prefix="wb-ray-"))  # short: Ray's socket paths live under it
        self.address = ""
        self._procs: list[subprocess.Popen] = []
        # Not this process's Ray settings: a RayExecutor here sets RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER=0 (its
        # single-machine mode), with which `ray start` refuses to add a node.
        drop = ("RAY_ADDRESS", "RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER", "OMP_NUM_THREADS")
        env = {k: v for k, v in os.environ.items() if k not in drop}
        path = [str(ROOT), *filter(None, env.get("PYTHONPATH", "").split(os.pathsep))]
        self.env = {**env, "PYTHONPATH": os.pathsep.join(dict.fromkeys(path)), "RAY_USAGE_STATS_ENABLED": "0"}

    def __enter__(self) -> Nodes:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def start(self, cpus: int = 1) -> subprocess.Popen:
        """The head (the first call; `address` is then its HOST:PORT) or one more node; returned once it has
        joined. Every port is a free one (Ray's fixed defaults would clash between nodes, and with other Ray
        instances on the machine)."""
        ports = ["--node-manager-port", "--object-manager-port", "--dashboard-agent-listen-port",
                 "--dashboard-agent-grpc-port", "--runtime-env-agent-port", "--metrics-export-port"]
        args = [str(Path(sys.executable).with_name("ray")), "start", "--block", "--node-ip-address", "127.0.0.1",
                "--num-cpus", str(cpus), "--object-store-memory", str(OBJECT_STORE_BYTES), "--disable-usage-stats",
                "--log-style", "record", "--log-color", "false"]
        for p in ports:
            args += [p, str(free_port())]
        if not self.address:
            port = free_port()
            args += ["--head", "--port", str(port), "--include-dashboard", "false", "--temp-dir", str(self.tmp),
                     "--dashboard-port", str(free_port())]  # (a minimal dashboard process runs all the same)
        else:
            args += ["--address", self.address]
        log = self.tmp / f"node-{len(self._procs)}.log"
        with open(log, "wb") as out:
            proc = subprocess.Popen(args, stdout=out, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                    env=self.env, cwd=self.tmp, start_new_session=True)
        self._procs.append(proc)
        t0 = time.monotonic()
        while STARTED not in log.read_text(errors="replace"):
            if proc.poll() is not None or time.monotonic() - t0 > START_S:
                self.stop(proc)
                tail = "\n".join(log.read_text(errors="replace").splitlines()[-15:])
                raise RuntimeError(f"ray start failed ({' '.join(args)}):\n{tail}")
            time.sleep(0.2)
        if not self.address:
            self.address = f"127.0.0.1:{port}"
        return proc

    def stop(self, proc: subprocess.Popen) -> None:
        """Stop one node: its `ray start` process stops what it started; what is left of its group is killed."""
        if proc in self._procs:
            self._procs.remove(proc)
        if proc.poll() is None:
            proc.send_signal(signal.SIGTERM)
            try:
                proc.wait(STOP_S)
            except subprocess.TimeoutExpired:
                pass
        try:
            os.killpg(proc.pid, signal.SIGKILL)  # its own session's group: nothing of anyone else's
        except ProcessLookupError:
            pass
        proc.wait()

    def close(self) -> None:
        """Stop every node, the others before the head."""
        for proc in reversed(list(self._procs)):
            self.stop(proc)
        self.address = ""
        shutil.rmtree(self.tmp, ignore_errors=True)
