"""Typestores for ROS1 and ROS2 with the message types the workbench reads and writes, spot_msgs included."""

from __future__ import annotations

from functools import cache
from importlib import resources

from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

# spot_msgs ships with the package because many logs (bags especially) lack its definitions.
SPOT_MSGS = ("TerrainState", "FootState", "FootStateArray")

# The ROS1 store that rosbags ships has no tf2_msgs; /tf and /tf_static need it.
_TF_MESSAGE = "geometry_msgs/TransformStamped[] transforms\n"


def spot_msg_text(name: str) -> str:
    return resources.files("workbench.ros").joinpath("msg", f"{name}.msg").read_text()


@cache
def typestore(ros_version: int) -> Typestore:
    """The typestore for ROS1 (noetic) or ROS2 (humble), with spot_msgs and tf2_msgs registered."""
    if ros_version not in (1, 2):
        raise ValueError(f"ros_version must be 1 or 2, not {ros_version}")
    store = get_typestore(Stores.ROS1_NOETIC if ros_version == 1 else Stores.ROS2_HUMBLE)
    types = {}
    for name in SPOT_MSGS:
        types.update(get_types_from_msg(spot_msg_text(name), f"spot_msgs/msg/{name}"))
    if "tf2_msgs/msg/TFMessage" not in store.fielddefs:
        types.update(get_types_from_msg(_TF_MESSAGE, "tf2_msgs/msg/TFMessage"))
    store.register(types)
    return store
