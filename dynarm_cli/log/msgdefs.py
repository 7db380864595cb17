"""ROS 2 message definitions of the types a dynarm log uses (the ``ros2msg`` schemas)."""

from __future__ import annotations

from functools import cache


@cache
def ros2_msgdef(msgtype: str) -> str:
    """Concatenated ROS 2 ``.msg`` definition of ``msgtype`` (rosbags' ROS 2 Humble typestore)."""
    from rosbags.typesys import Stores, get_typestore

    text: str = get_typestore(Stores.ROS2_HUMBLE).generate_msgdef(msgtype, ros_version=2)[0]
    return text
