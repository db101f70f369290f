"""The simulator's feel semantics: novel terrains feel like the known terrain the method should relate them to."""

from __future__ import annotations

import numpy as np

from workbench.ingest.features import FeatureConfig, window_features
from workbench.sim.proprio import JOINT_NAMES
from workbench.sim.simulate import SimConfig, plan, proprioception

CFG = FeatureConfig()


def windows(scenario: str, seed: int, lighting: str = "day", duration: float = 16.0) -> np.ndarray:
    """Stats + PSD features of 2 s windows every 0.5 s, from the signals sampled at the sensors' rates."""
    sim = plan(SimConfig(scenario, duration=duration, seed=seed, lighting=lighting), textured=False)
    sig = proprioception(sim)
    rate = sim.config.robot.master_rate_hz
    out = []
    for end in np.arange(3.0, sim.duration, 0.5):
        fast = np.rint(np.arange(end - 2, end, 1 / CFG.inertial_rate_hz) * rate).astype(int)
        slow = np.rint((np.arange(end - 2, end, 1 / CFG.slow_rate_hz) + 0.013) * rate).astype(int)
        inertial = np.column_stack([sig.ang_vel[fast, 0], sig.ang_vel[fast, 1], sig.lin_acc[fast, 2]])
        contact = sig.contact[slow] == 1
        slip = (np.linalg.norm(sig.slip_vel[slow], axis=2) * contact).sum(1) / np.maximum(contact.sum(1), 1)
        feet = np.column_stack([sig.pen_mean[slow], contact.mean(1), slip])
        out.append(window_features(inertial, np.hstack([sig.joint_pos[slow], sig.joint_vel[slow]]), feet, CFG))
    return np.array(out)


def test_feel_semantics():
    known = {name: windows(name, seed) for seed, name in enumerate(("concrete", "grass", "marble_rocks"))}
    mean = np.vstack(list(known.values())).mean(0)
    scale = np.mean([w.std(0) for w in known.values()], 0) + 1e-6  # within-terrain spread
    centroid = {name: ((w - mean) / scale).mean(0) for name, w in known.items()}

    def dists(w: np.ndarray) -> dict[str, float]:
        c = ((w - mean) / scale).mean(0)
        return {name: float(np.linalg.norm(c - k) / np.sqrt(len(c))) for name, k in centroid.items()}


    def nearest(w):
        return min((d, n) for n, d in dists(w).items())[1]

    assert nearest(windows("pebble_pavement", 10)) == "concrete"
    assert nearest(windows("bush", 11)) == "marble_rocks"
    assert nearest(windows("grass", 12, lighting="night")) == "grass"
    assert nearest(windows("concrete", 13)) == "concrete"
    between_known = max(np.linalg.norm(centroid[a] - centroid[b]) / np.sqrt(len(centroid[a]))
                        for a in centroid for b in centroid if a < b)
    assert min(dists(windows("mud", 14)).values()) > between_known


def test_signals_follow_terrain_physics():
    grass = proprioception(plan(SimConfig("grass", duration=6.0, seed=2), textured=False))
    concrete = proprioception(plan(SimConfig("concrete", duration=6.0, seed=2), textured=False))
    rocks = proprioception(plan(SimConfig("marble_rocks", duration=6.0, seed=2), textured=False))
    assert 0.02 <= np.median(grass.pen_mean) <= 0.04, "feet sink 2-4 cm in grass"
    assert np.median(concrete.pen_mean) < 0.005
    assert rocks.lin_acc[:, 2].std() > 2 * concrete.lin_acc[:, 2].std(), "rocks vibrate more"
    assert rocks.joint_effort.std(0).mean() > concrete.joint_effort.std(0).mean()
    assert len(JOINT_NAMES) == 12 and JOINT_NAMES[2] == "front_left_knee"
    # The trot: diagonal feet share contact, and strides come at about 2 Hz.
    assert np.mean(concrete.contact[:, 0] == concrete.contact[:, 3]) > 0.95
    assert np.mean(concrete.contact[:, 0] == concrete.contact[:, 1]) < 0.3
    f = np.fft.rfftfreq(len(concrete.joint_pos), 1 / 200)
    spec = np.abs(np.fft.rfft(concrete.joint_pos[:, 1] - concrete.joint_pos[:, 1].mean()))
    assert 1.5 <= f[np.argmax(spec[1:]) + 1] <= 2.5


def test_a_standing_robot_has_every_foot_down_and_a_still_body():
    """`robot.stand_first`: the seconds a log records before the robot walks. Standing, the four feet are in
    contact, the joints hold still and the body only shakes with sensor noise; then the walk goes on unchanged."""
    from dataclasses import replace

    from workbench.sim import robot

    sim = plan(SimConfig("pebble_pavement", duration=6.0, seed=3), textured=False)
    rate = sim.config.robot.master_rate_hz
    walk = sim.trajectory
    traj = robot.stand_first(walk, 3.0, sim.config.robot)
    n = int(3.0 * rate)
    assert traj.standing is not None and traj.standing[:n].all() and not traj.standing[n:].any()
    assert len(traj.t) == len(walk.t) + n and traj.t[n] == 3.0 and np.all(np.diff(traj.t) > 0)
    assert np.all(traj.x[:n] == walk.x[0]) and np.all(traj.speed[:n] == 0) and np.array_equal(traj.x[n:], walk.x)
    sig = proprioception(replace(sim, trajectory=traj, duration=float(traj.t[-1])))
    stand, walking = slice(20, n - 20), slice(n + int(rate), None)
    assert (sig.contact[stand] == 1).all() and (sig.contact[walking] == 2).any()
    assert sig.lin_acc[stand, 2].std() < 0.1 < sig.lin_acc[walking, 2].std()
    assert np.abs(np.diff(sig.joint_pos[stand], axis=0)).max() < 0.02  # noise only: no gait
    assert np.abs(sig.slip_dist[stand]).max() == 0
    assert robot.stand_first(walk, 0.0, sim.config.robot) is walk
