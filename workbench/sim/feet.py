"""The feet messages a simulated robot publishes: Spot's spot_msgs/FootStateArray, Go2's unitree_go/LowState."""

from __future__ import annotations

from typing import Any

import numpy as np

from .proprio import ProprioSignals

# The signals (ProprioSignals' names, and foot_force below) each kind of feet message is made of; contact is
# sampled (a state, not a level), the rest interpolated.
SIGNALS = {"spot": ("contact", "foot_pos", "ground_mu", "slip_dist", "slip_vel", "contact_normal", "pen_mean",
                    "pen_std"),
           "unitree": ("foot_force",)}
KNEES = [2, 5, 8, 11]  # the knee of each leg in the joint order (FL FR RL RR)


def foot_force(sig: ProprioSignals) -> np.ndarray:
    """(N, 4) Go2's foot force sensor readings (raw units, ~N): the knee's load on a foot in stance, nothing in the
    air; it follows the terrain through the load (sinking in, uneven steps) without new random draws."""
    return np.where(sig.contact == 1, np.clip(-5.0 * sig.joint_effort[:, KNEES], 0, None), 0.0)


def spot_feet(feet: dict[str, np.ndarray], i: int, frame: str) -> dict[str, Any]:
    """FootStateArray of sample `i` (spot_ros2's FootState has no terrain field: the message builder drops it)."""
    def xyz(name: str, k: int) -> dict[str, float]:
        return dict(zip("xyz", feet[name][i].reshape(4, 3)[k]))

    return {"states": [
        {"foot_position_rt_body": xyz("foot_pos", k), "contact": int(feet["contact"][i][k]),
         "terrain": {"ground_mu_est": feet["ground_mu"][i][k], "frame_name": frame,
                     "foot_slip_distance_rt_frame": xyz("slip_dist", k),
                     "foot_slip_velocity_rt_frame": xyz("slip_vel", k),
                     "ground_contact_normal_rt_frame": xyz("contact_normal", k),
                     "visual_surface_ground_penetration_mean": feet["pen_mean"][i][k],
                     "visual_surface_ground_penetration_std": feet["pen_std"][i][k]}}
        for k in range(4)]}


def unitree_lowstate(force: np.ndarray, imu: tuple[np.ndarray, ...], joints: tuple[np.ndarray, ...],
                     t_s: float) -> dict[str, Any]:
    """unitree_go/LowState: foot forces, the body IMU (quaternion w first) and the 12 leg motors."""
    w, a, q = imu
    motors = [{"mode": 1, "q": joints[0][j], "dq": joints[1][j], "tau_est": joints[2][j], "temperature": 35}
              for j in range(len(joints[0]))]
    return {"head": [0xFE, 0xEF], "level_flag": 0xFF, "imu_state": {
                "quaternion": [q[3], q[0], q[1], q[2]], "gyroscope": w, "accelerometer": a, "temperature": 40},
            "motor_state": motors + [None] * (20 - len(motors)),
            "foot_force": np.rint(np.clip(force, 0, 32767)).astype(np.int16), "tick": int(t_s * 1000) & 0xFFFFFFFF}
