"""Typestores for ROS1 and ROS2 with the message types the workbench reads and writes, spot_msgs included."""

from __future__ import annotations

from functools import cache
from importlib import resources

from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

# spot_msgs ships with the package because many logs (bags especially) lack its definitions. The two Spot drivers
# define the same type names differently: spot_msgs type -> the .msg file (under msg/) per driver.
SPOT_MSGS = {
    "spot_ros": {"TerrainState": "TerrainState", "FootState": "FootState", "FootStateArray": "FootStateArray"},
    # spot_ros2's FootState has no terrain estimate: position and contact only.
    "spot_ros2": {"FootState": "FootState.spot_ros2", "FootStateArray": "FootStateArray"},
}

# unitree_go (unitree_ros2), for Go2's /lowstate: type -> the .msg file (under msg/).
UNITREE_GO = {"IMUState": "IMUState", "MotorState": "MotorState", "BmsState": "BmsState", "LowState": "LowState"}

# The ROS1 store that rosbags ships has no tf2_msgs, nor the pre-tf2 tf/tfMessage (the same field); /tf and
# /tf_static need them.
_TF_MESSAGE = "geometry_msgs/TransformStamped[] transforms\n"


def spot_msg_text(name: str) -> str:
    return resources.files("workbench.ros").joinpath("msg", f"{name}.msg").read_text()


@cache
def typestore(ros_version: int, spot_msgs: str = "spot_ros") -> Typestore:
    """The typestore for ROS1 (noetic) or ROS2 (humble), with tf2_msgs, tf/tfMessage, unitree_go and the
    `spot_msgs` driver's spot_msgs (a key of SPOT_MSGS) registered."""
    if ros_version not in (1, 2):
        raise ValueError(f"ros_version must be 1 or 2, not {ros_version}")
    store = get_typestore(Stores.ROS1_NOETIC if ros_version == 1 else Stores.ROS2_HUMBLE)
    types = {}
    for name, file in SPOT_MSGS[spot_msgs].items():
        types.update(get_types_from_msg(spot_msg_text(file), f"spot_msgs/msg/{name}"))
    for name, file in UNITREE_GO.items():
        types.update(get_types_from_msg(spot_msg_text(file), f"unitree_go/msg/{name}"))
    for name in ("tf2_msgs/msg/TFMessage", "tf/msg/tfMessage"):
        if name not in store.fielddefs:
            types.update(get_types_from_msg(_TF_MESSAGE, name))
    store.register(types)
    return store


_SHARED: dict[str, Typestore] = {}  # definitions -> the first typestore of them made in this process (a few)


def shared(store: Typestore) -> Typestore:
    """A typestore of the same definitions as `store`, the one made first in this process: rosbags generates each
    type's deserializer on first use, per typestore, which cost a bag more than reading all its messages once
    did; a worker ingesting many recordings of one robot now generates them once, as MCAP's schemas are."""
    found = _SHARED.setdefault(repr(sorted(store.fielddefs.items())), store)
    while len(_SHARED) > 64:  # a process reading very many kinds of log keeps the latest
        del _SHARED[next(iter(_SHARED))]
    return found
