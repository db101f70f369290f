"""Every output error is one line: where the OS refuses an output, a temporary or a report (EPERM or EACCES under
/sys although we are root and the permission bits allow it, EROFS on a read-only mount, ENOTDIR under a regular
file, ENOSPC on a full filesystem), every command that writes names the path and the errno text, exits 1 and leaves
nothing behind.

What the OS refuses at once is found before any work (a file is made and removed where the output goes); a full
disk only when the bytes are written, so those tests run the command until it writes. The mounts are real
(tmpfs); without the privilege to make them the tests that need them are skipped."""

from __future__ import annotations

import errno
import os
import shutil
import subprocess
from pathlib import Path

import pytest

from tests.cli_helpers import invoke, one_line_error, run

ROOT = Path(__file__).resolve().parents[2]
RECORDING = ROOT / "recordings" / "concrete_day.mcap"


def _mount(target: Path, options: str) -> bool:
    target.mkdir()
    res = subprocess.run(["mount", "-t", "tmpfs", "-o", options, "tmpfs", str(target)], capture_output=True)
    return res.returncode == 0


@pytest.fixture(scope="module")
def mounts(tmp_path_factory):
    """(a read-only tmpfs, a full one: a filler file took its every block)."""
    root = tmp_path_factory.mktemp("mounts")
    ro, full = root / "ro", root / "full"
    if not _mount(ro, "size=1m,ro"):
        pytest.skip("cannot mount a tmpfs here (needs root and CAP_SYS_ADMIN)")
    if not _mount(full, "size=256k"):
        subprocess.run(["umount", str(ro)])
        pytest.skip("cannot mount a tmpfs here (needs root and CAP_SYS_ADMIN)")
    try:
        with open(full / "filler", "wb") as f:
            while True:
                f.write(b"\0" * 4096)
                f.flush()
    except OSError as e:
        assert e.errno == errno.ENOSPC
    yield ro, full
    for m in (ro, full):
        subprocess.run(["umount", str(m)])


@pytest.fixture(scope="module")
def inputs(tmp_path_factory) -> dict[str, Path]:
    """Stand-ins for the inputs of commands that refuse their output before they read any input."""
    root = tmp_path_factory.mktemp("inputs")
    prefs = root / "prefs.toml"
    prefs.write_text('order = ["concrete", "grass"]\n')
    (root / "model").mkdir()
    (root / "dataset").mkdir()
    return {"prefs": prefs, "model": root / "model", "dataset": root / "dataset"}


def argvs(out: Path, i: dict[str, Path]) -> dict[str, list]:
    """Each command that writes, with its output at `out` (a name the command accepts there)."""
    m, d = i["model"], i["dataset"]
    return {
        "simulate": ["simulate", "concrete", "--out", out / "x.mcap"],
        "ingest": ["ingest", RECORDING, "--out", out / "ds"],
        "merge": ["merge", d, "--out", out / "ds"],
        "train": ["train", d, "--preferences", i["prefs"], "--out", out / "model"],
        "adapt --out": ["adapt", m, "--known", d, "--novel", d, "--out", out / "plus"],
        "adapt --report": ["adapt", m, "--known", d, "--novel", d, "--dry-run", "--report", out / "r.json"],
        "label": ["label", m, "--cluster", "novel-1", "--as", "concrete", "--out", out / "plus"],
        "export": ["export", m, "--out", out / "export"],
        "evaluate --json": ["evaluate", "--model", m, "--known", d, "--json", out / "e.json"],
        "evaluate --rrd": ["evaluate", "--model", m, "--known", d, "--rrd", out / "e.rrd"],
        "evaluate --work": ["evaluate", "--model", m, "--known", d, "--work", out / "work"],
        "review": ["review", RECORDING, "--model", m, "--out", out / "r.rrd"],
    }


COMMANDS = list(argvs(Path("x"), {"prefs": Path(), "model": Path(), "dataset": Path()}))


def _refused(res, cmd: str, folder: Path, reason: str) -> str:
    line = one_line_error(res)
    assert res.returncode == 1
    assert line == f"workbench {cmd.split()[0]}: error: {folder}: cannot write there ({reason})"
    return line


@pytest.mark.parametrize("cmd", COMMANDS)
def test_under_sys_as_root_the_os_refuses_and_it_is_one_line(cmd, inputs):
    if os.geteuid() != 0 or not os.access("/sys", os.W_OK):
        pytest.skip("needs root: /sys is refused by the OS, not by the permission bits, only then")
    argv = argvs(Path("/sys"), inputs)[cmd]
    # EACCES or EPERM, as the kernel answers for sysfs: the line quotes whichever it is.
    line = one_line_error(invoke(*argv))
    assert line.startswith(f"workbench {cmd.split()[0]}: error: /sys: cannot write there (")
    assert line[line.index("(") + 1:-1] in (os.strerror(errno.EACCES), os.strerror(errno.EPERM))


@pytest.mark.parametrize("cmd", COMMANDS)
def test_a_read_only_mount_is_one_line(cmd, inputs, mounts):
    ro, _ = mounts
    _refused(invoke(*argvs(ro, inputs)[cmd]), cmd, ro, os.strerror(errno.EROFS))
    assert os.listdir(ro) == []


@pytest.mark.parametrize("cmd", COMMANDS)
def test_a_path_under_a_regular_file_is_one_line(cmd, inputs, tmp_path):
    file = tmp_path / "a-file"
    file.write_text("")
    _refused(invoke(*argvs(file, inputs)[cmd]), cmd, file, os.strerror(errno.ENOTDIR))
    assert os.listdir(tmp_path) == ["a-file"]


# ----------------------------------------------------------------------------------- a full disk, found writing


def _full_disk(res, cmd: str, out: Path, full: Path) -> None:
    # merge's note that it copies (a tmpfs is another device than the inputs' folder) is not an error line
    err = "".join(line for line in res.stderr.splitlines(True) if not line.startswith("workbench: note: "))
    line = one_line_error(subprocess.CompletedProcess(res.args, res.returncode, res.stdout, err))
    assert res.returncode == 1
    assert line == f"workbench {cmd}: error: {out}: cannot write ({os.strerror(errno.ENOSPC)})"
    assert os.listdir(full) == ["filler"]  # no output, no temporary, no .incomplete folder


@pytest.fixture(scope="module")
def small(make_recording, tmp_path_factory) -> tuple[Path, Path]:
    """A short recording and its dataset."""
    rec = make_recording("concrete", duration=6.0, seed=3)
    ds = tmp_path_factory.mktemp("small") / "ds"
    assert invoke("ingest", rec, "--out", ds, "--quiet").returncode == 0
    return rec, ds


def test_simulate_onto_a_full_disk(mounts):
    full = mounts[1]
    _full_disk(run("simulate", "concrete", "--duration", "3", "--out", full / "x.mcap"), "simulate", full / "x.mcap",
               full)


def test_simulate_a_bag_onto_a_full_disk(mounts):
    full = mounts[1]
    _full_disk(invoke("simulate", "concrete", "--duration", "3", "--out", full / "x.bag"), "simulate",
               full / "x.bag", full)


def test_ingest_onto_a_full_disk(mounts, small):
    full = mounts[1]
    _full_disk(invoke("ingest", small[0], "--out", full / "ds"), "ingest", full / "ds", full)


def test_merge_onto_a_full_disk(mounts, small):
    full = mounts[1]
    _full_disk(invoke("merge", small[1], "--out", full / "ds"), "merge", full / "ds", full)


def test_train_onto_a_full_disk(mounts, known_datasets, prefs_file):
    full = mounts[1]
    res = invoke("train", *known_datasets, "--preferences", prefs_file, "--epochs", "1", "--out", full / "m",
                 "--quiet")
    _full_disk(res, "train", full / "m", full)


def test_export_onto_a_full_disk(mounts, trained_model):
    full = mounts[1]
    _full_disk(invoke("export", trained_model, "--out", full / "export"), "export", full / "export", full)


def test_an_adapt_report_onto_a_full_disk(mounts, trained_model, known_datasets, small):
    full = mounts[1]
    res = invoke("adapt", trained_model, "--known", *known_datasets, "--novel", small[1], "--dry-run",
                 "--report", full / "r.json", "--quiet")
    _full_disk(res, "adapt", full / "r.json", full)


@pytest.mark.xfail(strict=True, reason="the review's default blueprint, which rerun holds in memory for the file, is "
                   "dropped at exit with rerun's own warning line (`Dropping data in MemorySink`) after the error")
def test_a_review_onto_a_full_disk(mounts, trained_model, small):
    full = mounts[1]
    _full_disk(invoke("review", small[0], "--model", trained_model, "--out", full / "r.rrd", "--quiet"), "review",
               full / "r.rrd", full)


def test_an_evaluation_rrd_onto_a_full_disk(mounts, trained_model, known_datasets):
    full = mounts[1]
    res = invoke("evaluate", "--model", trained_model, "--known", *known_datasets, "--env", "1", "--quick",
                 "--methods", "patern-", "--rrd", full / "e.rrd", "--quiet")
    _full_disk(res, "evaluate", full / "e.rrd", full)


def test_an_evaluation_work_folder_on_a_full_disk(mounts, trained_model, known_datasets):
    full = mounts[1]
    res = invoke("evaluate", "--model", trained_model, "--known", *known_datasets, "--env", "1", "--quick",
                 "--methods", "patern-", "--work", full / "work", "--quiet")
    line = one_line_error(res)
    # The first file evaluation writes there is named (a walk it simulates); the work folder is a cache that
    # outlives a run, and holds no partial file.
    assert line.startswith(f"workbench evaluate: error: {full}/work/") and line.endswith(".mcap: cannot write "
                                                                                        f"({os.strerror(errno.ENOSPC)})")
    assert [p for p in full.rglob("*") if p.is_file()] == [full / "filler"]
    shutil.rmtree(full / "work")
