"""SIGTERM ends a command as Ctrl-C does: a non-zero exit, one line on stderr, and nothing half-written."""

from __future__ import annotations

import signal
import subprocess
import sys
import time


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
