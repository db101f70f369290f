import numpy as np
import pytest

from workbench.evaluate.closed_loop import LoopConfig, run_trial
from workbench.evaluate.deploy import deploy, record, walked
from workbench.evaluate.metrics import path_length
from workbench.evaluate.worlds import build
from workbench.ros.reader import open_recording
from workbench.sim import robot
from workbench.sim.simulate import LATENCY, START_NS


@pytest.fixture(scope="module")
def env2():
    return build("2-N", route_fraction=0.3)


def test_from_commands_passes_through_the_executed_poses(env2):
    sim = env2.sim
    trial = run_trial(env2.course, None, seed=3)
    traj = robot.from_commands(trial.start, trial.commands, LoopConfig().control_dt, sim.config.robot)
    assert len(trial.commands) == len(trial.path) - 1
    per = round(LoopConfig().control_dt * sim.config.robot.master_rate_hz)
    # Held commands integrated at the IMU rate land within a centimetre of the planner's exact arcs.
    at_steps = np.stack([traj.x, traj.y], 1)[::per]
    assert np.abs(at_steps - trial.path[: len(at_steps)]).max() < 0.01
    assert traj.t[-1] == pytest.approx(trial.duration_s - 1 / sim.config.robot.master_rate_hz)
    assert np.allclose(traj.speed[::per], trial.commands[:, 0])


def test_a_deployment_is_a_recording_of_the_walk_driven(env2, tmp_path):
    sim = env2.sim
    trial = run_trial(env2.course, None, seed=11)
    out = record(env2, trial, seed=11, loop=LoopConfig(), out=tmp_path / "deployment.mcap")
    topics = sim.config.recorded_topics()
    with open_recording(out) as rec:
        counts = {t.name: t.count for t in rec.topics}
        odom = [(m.log_time_ns, m.msg.pose.pose.position.x, m.msg.pose.pose.position.y)
                for m in rec.messages(topics.odom)]
        assert rec.metadata["workbench.simulation"]["lighting"] == "night"
    t0 = START_NS
    t = np.array([o[0] - t0 for o in odom]) / 1e9 - LATENCY["odom"]
    xy = np.array([o[1:] for o in odom])
    # The odometry follows the driven path: at each control step, the pose the planner executed.
    steps = np.arange(len(trial.path)) * LoopConfig().control_dt
    inside = steps <= t[-1]
    est = np.stack([np.interp(steps[inside], t, xy[:, k]) for k in (0, 1)], 1)
    assert np.abs(est - trial.path[inside]).max() < 0.03
    assert counts[topics.camera] == pytest.approx(15 * trial.duration_s, abs=2)
    assert counts[topics.imu] == pytest.approx(200 * trial.duration_s, abs=3)


def test_deploy_reports_what_it_walked(env2, tmp_path):
    d = deploy(env2, None, seed=11, loop=LoopConfig(), out=tmp_path / "d.mcap")
    assert d.reached_goal and (tmp_path / "d.mcap").is_file()
    assert set(d.walked_m) <= set(env2.sim.world.terrains)
    assert sum(d.walked_m.values()) > 1.0


def test_walked_splits_a_path_by_terrain(env2):
    w = env2.sim.world
    start = np.asarray(env2.start[:2])
    path = np.array([start, start + [0.5, 0.0], start + [0.5, 0.5]])
    m = walked(w, path)
    assert sum(m.values()) == pytest.approx(path_length(path), abs=1e-6)


def test_a_deployment_recording_starts_with_the_robot_standing(env2, tmp_path):
    """As a driver records a robot: it stands at the start for standstill_s, then walks what the trial drove."""
    trial = run_trial(env2.course, None, seed=11)
    out = record(env2, trial, seed=11, loop=LoopConfig(), out=tmp_path / "d.mcap", standstill_s=3.0)
    topics = env2.sim.config.recorded_topics()
    with open_recording(out) as rec:
        odom = np.array([(m.msg.header.stamp.sec + m.msg.header.stamp.nanosec * 1e-9,
                          m.msg.pose.pose.position.x, m.msg.pose.pose.position.y) for m in rec.messages(topics.odom)])
        counts = {t.name: t.count for t in rec.topics}
    t = odom[:, 0] - START_NS / 1e9
    still = t < 3.0 - 1e-6
    assert np.abs(odom[still, 1:] - trial.path[0]).max() < 1e-9 and still.sum() >= 59
    # After it, the odometry is the driven path, 3 s later.
    steps = 3.0 + np.arange(len(trial.path)) * LoopConfig().control_dt
    inside = steps <= t[-1]
    est = np.stack([np.interp(steps[inside], t, odom[:, k]) for k in (1, 2)], 1)
    assert np.abs(est - trial.path[inside]).max() < 0.03
    assert counts[topics.imu] == pytest.approx(200 * (trial.duration_s + 3.0), abs=3)


def test_an_off_route_walk_is_as_long_as_asked(tmp_path):
    """The supplement's and the data-budget bench's walks: L metres (or S seconds) of walking after the standstill,
    on the terrain's own ground."""
    from workbench.evaluate.deploy import off_route_walk

    w = off_route_walk("bush", "night", 7, tmp_path / "w.mcap", metres=3.0, standstill_s=2.0)
    assert set(w["walked_m"]) == {"bush"} and w["walked_m"]["bush"] == pytest.approx(3.0, abs=0.02)
    with open_recording(tmp_path / "w.mcap") as rec:
        odom = np.array([(m.log_time_ns, m.msg.pose.pose.position.x) for m in rec.messages("/odom")])
        assert rec.metadata["workbench.simulation"]["lighting"] == "night"
    t = (odom[:, 0] - START_NS) / 1e9
    assert np.ptp(odom[t < 1.9, 1]) == 0 and np.ptp(odom[t > 2.5, 1]) > 1.0
    assert t[-1] == pytest.approx(w["duration_s"], abs=0.1) and w["duration_s"] > 2.0
    s = off_route_walk("bush", "day", 7, tmp_path / "s.mcap", seconds=4.0)
    assert s["duration_s"] == pytest.approx(4.0, abs=0.01) and 1.0 < s["walked_m"]["bush"] < 4.8
    with pytest.raises(ValueError, match="exactly one"):
        off_route_walk("bush", "day", 7, tmp_path / "x.mcap")
