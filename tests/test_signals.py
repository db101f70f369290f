"""SIGTERM ends a command as Ctrl-C does: a non-zero exit, one line on stderr, and nothing half-written."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest


def test_sigterm_during_simulate_leaves_nothing(tmp_path):
    out = tmp_path / "walk.mcap"
    proc = subprocess.Popen([sys.executable, "-m", "workbench", "simulate", "grass", "--duration", "60", "--out",
                             str(out), "--quiet"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60
    while not any(p.name.startswith(".walk.mcap.partial") for p in tmp_path.iterdir()):
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline, "the recording was never started"
        time.sleep(0.05)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 128 + signal.SIGTERM, err
    assert err.strip().splitlines() == ["workbench simulate: terminated"], err
    assert list(tmp_path.iterdir()) == []  # neither the recording nor its partial file


# Four shards of 3+ s each on two workers: a command that waited for its workers (the queued shards too) would
# take at least one more shard's time to stop; one that stops them takes well under a second.
LONG_S = 40.0
STOPPED_WITHIN_S = 5.0  # on an idle machine; 2.5 s flaked beside a second worker


def _children(pid: int) -> list[int]:
    kids = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:  # the process ended while we looked
            continue
        if int(fields[1]) == pid:
            kids.append(int(stat.parent.name))
    return kids


def _running(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"  # a zombie has ended; only its exit status waits to be collected


def _ingest_with_two_workers(tmp_path, logs):
    out = tmp_path / "DS"
    # As from a terminal: SIGINT at its default in the command. A test run started in the background of a
    # non-interactive shell (`.ci/run &`) has SIGINT ignored, which a child inherits (and Python keeps): Ctrl-C
    # would then rightly do nothing, and the ingest ran on to its end. Handled here, the child starts at SIG_DFL.
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        proc = subprocess.Popen([sys.executable, "-m", "workbench", "ingest", *map(str, logs), "--terrain",
                                 "concrete", "--out", str(out), "--jobs", "2", "--quiet"], stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True, start_new_session=True)
    finally:
        signal.signal(signal.SIGINT, previous)
    deadline = time.monotonic() + 120
    while len(_children(proc.pid)) < 2 or not any(p.name.startswith(".DS.incomplete") for p in tmp_path.iterdir()):
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline, "the workers never started"
        time.sleep(0.05)
    time.sleep(0.5)  # both workers are reading their logs
    return proc, _children(proc.pid)


def _one_shard_s(log: Path, folder: Path) -> float:
    """How long one of these shards takes to make here and now (in this process, no interpreter start)."""
    from workbench.cli import main

    t0 = time.monotonic()
    assert main(["ingest", str(log), "--terrain", "concrete", "--out", str(folder / "one"), "--quiet"]) == 0
    return time.monotonic() - t0


@pytest.mark.parametrize("how", ["sigterm", "ctrl-c"])
def test_stopping_a_parallel_ingest_stops_its_workers(tmp_path_factory, make_recording, how):
    logs = [make_recording("concrete", duration=LONG_S, seed=s) for s in (1, 2)] * 2
    # Stopping must take less than one shard (what waiting for the queued ones would add at the least), measured
    # under the machine's load of the moment: beside CI's second worker a stop once took 14.5 s against 5 s.
    limit = max(STOPPED_WITHIN_S, _one_shard_s(logs[0], tmp_path_factory.mktemp("baseline")))
    tmp_path = tmp_path_factory.mktemp("stopped")
    proc, workers = _ingest_with_two_workers(tmp_path, logs)
    t0 = time.monotonic()
    if how == "sigterm":
        proc.send_signal(signal.SIGTERM)
    else:  # a terminal sends SIGINT to the whole foreground process group, workers included
        os.killpg(proc.pid, signal.SIGINT)
    gone = None  # when the workers had ended: told apart from the command's own exit if this is slow
    while proc.poll() is None and time.monotonic() - t0 < 60:
        if gone is None and not any(_running(pid) for pid in workers):
            gone = time.monotonic() - t0
        time.sleep(0.01)
    _, err = proc.communicate(timeout=60)
    took = time.monotonic() - t0
    assert took < limit, (f"the command waited for its workers' shards: {took:.1f} s (its workers ended after "
                          f"{'?' if gone is None else f'{gone:.1f}'} s), one shard {limit:.1f} s; stderr: {err!r}")
    code, word = (128 + signal.SIGTERM, "terminated") if how == "sigterm" else (130, "interrupted")
    assert proc.returncode == code, err
    assert err.strip().splitlines() == [f"workbench ingest: {word}"], err  # no worker tracebacks
    assert [pid for pid in workers if _running(pid)] == []
    assert list(tmp_path.iterdir()) == []  # neither the dataset nor the workers' shards
