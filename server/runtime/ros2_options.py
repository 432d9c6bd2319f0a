"""Settings of the server's ROS 2 face over rmw_zenoh, and the pdq-server flags that set them.

Off unless ``--ros2-zenoh`` is given: the face then publishes and subscribes rmw_zenoh's keys on
the server's own Zenoh session (ros2_face.py). ``{robot}`` in the namespace and the frame prefix
is each robot's id (as a ROS name token), so one set of flags serves several robots.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass

from pdqik.proto.ros2.names import RosNameError, RosNaming, check_domain, domain_from_environment, ros_token
from pdqik.server.runtime.errors import ServerOptionsError

DEFAULT_NAMESPACE = "/pdq/{robot}"
DEFAULT_FRAME_PREFIX = "{robot}_"


@dataclass(frozen=True, slots=True)
class Ros2FaceOptions:
    """The rmw_zenoh face's settings.

    Attributes:
        enabled: Whether the face runs.
        domain_id: ROS domain id (the first chunk of every key).
        namespace: Namespace of each robot's topics; ``{robot}`` is replaced by its id.
        frame_prefix: Prefix of frame ids and joint names; ``{robot}`` as above.
        tf_every: Publish /tf with every Nth answer (the other topics with every answer).
        targets_per_poll: Most PoseStamped samples taken in per loop poll (the rest wait).
        channel_capacity: PoseStamped samples Zenoh may queue for the loop.
    """

    enabled: bool = False
    domain_id: int = 0
    namespace: str = DEFAULT_NAMESPACE
    frame_prefix: str = DEFAULT_FRAME_PREFIX
    tf_every: int = 10
    targets_per_poll: int = 16
    channel_capacity: int = 64

    def __post_init__(self) -> None:
        try:
            check_domain(self.domain_id)
        except RosNameError as exc:
            raise ServerOptionsError(str(exc)) from None
        if self.tf_every < 1:
            raise ServerOptionsError(f"--ros2-tf-every {self.tf_every}, allowed >= 1 (1: every answer)")
        if self.targets_per_poll < 1 or self.channel_capacity < 1:
            raise ServerOptionsError(
                f"targets_per_poll {self.targets_per_poll} and channel_capacity {self.channel_capacity}: "
                "both must be >= 1"
            )
        self.naming("robot")  # a bad namespace or prefix is a usage error before anything starts

    def naming(self, robot_id: str) -> RosNaming:
        """The ROS names of ``robot_id``.

        Raises:
            ServerOptionsError: the namespace or prefix is not a valid ROS name.
        """
        token = ros_token(robot_id)
        try:
            return RosNaming(
                robot_id,
                self.namespace.replace("{robot}", token),
                self.frame_prefix.replace("{robot}", token),
            )
        except RosNameError as exc:
            raise ServerOptionsError(str(exc)) from None


def add_ros2_arguments(parser: argparse.ArgumentParser) -> None:
    """Adds the face's flags (--ros2-zenoh, --ros2-domain-id, ...) to ``parser``."""
    d = Ros2FaceOptions()
    g = parser.add_argument_group("ROS 2 over rmw_zenoh (README: ROS 2)")
    g.add_argument(
        "--ros2-zenoh",
        action="store_true",
        help="also serve each robot to ROS 2 nodes on rmw_zenoh: PoseStamped targets in, "
        "JointState, cables, tip, /diagnostics and /tf out, on this server's Zenoh session",
    )
    g.add_argument(
        "--ros2-domain-id",
        type=int,
        default=None,
        metavar="N",
        help="ROS domain id, 0..232 (default: $ROS_DOMAIN_ID, else 0)",
    )
    g.add_argument(
        "--ros2-namespace",
        default=d.namespace,
        metavar="NS",
        help="namespace of each robot's topics, {robot} = its id (default %(default)s)",
    )
    g.add_argument(
        "--ros2-frame-prefix",
        default=d.frame_prefix,
        metavar="PREFIX",
        help="prefix of frame ids and joint names, {robot} = its id (default %(default)s)",
    )
    g.add_argument(
        "--ros2-tf-every",
        type=int,
        default=d.tf_every,
        metavar="N",
        help="publish /tf with every Nth answer, the other topics with every one (default %(default)d)",
    )


def ros2_options_from_args(args: argparse.Namespace) -> Ros2FaceOptions:
    """The face's settings of parsed flags.

    Raises:
        ServerOptionsError: a value is not allowed.
    """
    try:
        domain = args.ros2_domain_id if args.ros2_domain_id is not None else domain_from_environment()
    except RosNameError as exc:
        raise ServerOptionsError(str(exc)) from None
    return Ros2FaceOptions(
        enabled=args.ros2_zenoh,
        domain_id=domain,
        namespace=args.ros2_namespace,
        frame_prefix=args.ros2_frame_prefix,
        tf_every=args.ros2_tf_every,
    )
