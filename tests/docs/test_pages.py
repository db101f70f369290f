"""The tutorials and "Using the workbench from Python" run as written (tests/docs/pages.py), so that they cannot rot;
what they tell the reader is checked against what the commands print and write."""

from __future__ import annotations

import filecmp
import logging

import pytest

from tests.docs.pages import DOCS, ROOT, TUTORIALS, blocks, commands, link_samples, run_page
from workbench.cli import main


def test_every_tutorial_has_commands_the_tests_run():
    pages = sorted(p.name for p in TUTORIALS.glob("*.md") if p.name != "index.md")
    assert pages == ["own-robot.md", "paper.md", "ray.md", "review.md", "train-adapt.md"]
    for name in pages:
        assert any(lang == "sh" and commands(body) for lang, _, body in blocks(TUTORIALS / name)), name


pytestmark = pytest.mark.slow  # each runs the pipeline's commands on the sample logs (10-60 s); CI runs them


def test_own_robot(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    link_samples(tmp_path)
    ran = {argv[0]: out for argv, out in run_page(TUTORIALS / "own-robot.md", tmp_path)}
    assert "/spot/camera/frontleft/image" in ran["inspect"] and "/vectornav" not in ran["inspect"]
    info = ran["info"]  # the page says: joints alone, labeled concrete
    assert "(joints; no feet, inertial)" in info and "terrain   concrete" in info
    assert (tmp_path / "out/tutorial/robot-concrete/info.json").is_file()


def test_ray(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    link_samples(tmp_path)
    ran = run_page(TUTORIALS / "ray.md", tmp_path)
    assert [argv[0] for argv, _ in ran] == ["ingest", "info"]
    # the page's claim: byte for byte what one process writes
    one = tmp_path / "out/tutorial/novel-one"
    assert main(["ingest", "recordings/pebble_pavement_day.mcap", "recordings/bush_day.mcap", "--out", str(one),
                 "--quiet"]) == 0
    jobs = tmp_path / "out/tutorial/novel-jobs"
    files = sorted(p.relative_to(one) for p in one.rglob("*") if p.is_file())
    assert files and files == sorted(p.relative_to(jobs) for p in jobs.rglob("*") if p.is_file())
    assert all(filecmp.cmp(one / f, jobs / f, shallow=False) for f in files)


def test_python_page(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    link_samples(tmp_path)
    namespace: dict = {}
    logger = logging.getLogger("workbench")
    try:
        run_page(DOCS / "python.md", tmp_path, namespace=namespace)
        logger.getChild("ingest").info("a note")  # the page's capture hears the library's loggers
        assert namespace["notes"] == ["a note"]
    finally:  # the page's logging settings are left to this test
        logger.removeHandler(namespace.get("handler"))
        logger.setLevel(logging.NOTSET)
    out = capsys.readouterr().out
    assert "mcap ros2" in out and "/vectornav/IMU" in out
    assert namespace["batch"]["patches"].shape == (16, 4, 64, 64, 3)
    assert namespace["ds"].terrains == ["concrete"]
    assert namespace["summary"] is not None and (tmp_path / "out/python/review.rrd").is_file()
    report = namespace["report"]  # adaptation saw every sample of the novel dataset the page ingested
    assert report.n_novel_samples == namespace["novel"][0].n_samples == len(namespace["load"]("out/python/novel")) > 0
    assert f"of {report.n_novel_samples} samples are visually novel" in out
    assert namespace["model"].meta.training.config["epochs"] == 3


def test_the_readme_tour_is_what_the_parser_takes():
    """The README's five-command tour runs in the tutorials (the same commands, other folders); here its options
    are checked against the parser, so that a renamed option fails."""
    from tests.docs.pages import parse_only

    tour = next(body for lang, _, body in blocks(ROOT / "README.md") if lang == "sh" and "$WB train" in body)
    argvs = commands(tour.replace("$WB ", "workbench "))
    assert [a[0] for a in argvs] == ["mkdir", "inspect", "ingest", "ingest", "ingest", "ingest", "train", "adapt",
                                     "review"]
    for argv in argvs[1:]:
        parse_only(argv)
