"""A rendered camera frame of evaluation world 1 and its BEV, shared by the planning tests."""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
import pytest

from workbench.geometry import planar_pose
from workbench.plan.bev import BevProjector
from workbench.sim.camera import Renderer, lighting
from workbench.sim.simulate import SimConfig, Simulation, plan


@dataclass
class Frame:
    sim: Simulation
    pose: tuple[float, float, float]
    proj: BevProjector
    bev: np.ndarray  # RGB


@pytest.fixture(scope="session")
def env1_frame() -> Frame:
    sim = plan(SimConfig("env1", seed=0))
    rig, bh = sim.config.rig, sim.config.robot.body_height
    renderer = Renderer(sim.world, rig, lighting("day"), bh, np.zeros(1), np.random.default_rng(0))
    pose = (5.0, -2.0, -0.35)  # on the concrete path, facing along it, grass and rocks to the left
    frame = cv2.imdecode(np.frombuffer(renderer.encode(renderer.render(0, *pose, 0.0)), np.uint8), cv2.IMREAD_COLOR)
    proj = BevProjector(rig.camera(), planar_pose(0, 0, 0, bh) @ rig.t_body_optical(bh))
    return Frame(sim, pose, proj, proj.project(cv2.cvtColor(frame, cv2.COLOR_BGR2RGB)))


def to_world(pose, forward, left):
    x, y, yaw = pose
    c, s = np.cos(yaw), np.sin(yaw)
    return x + c * forward - s * left, y + s * forward + c * left
