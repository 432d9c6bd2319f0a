"""`pdq-ros2`: one robot of a pdqik server as a ROS 2 face over DDS (Cyclone DDS, as
rmw_cyclonedds_cpp speaks it), optionally recorded as a rosbag2 in MCAP.

    pdq-ros2 --robot-id paper3 [--record out/session.mcap] [--seconds S] [--json PATH]

Subscribes a geometry_msgs/msg/PoseStamped target on <ns>/target (default /pdq/<robot>) and
publishes sensor_msgs/msg/JointState on <ns>/joint_states (theta, phi per section, rad) and
<ns>/cable_states (one per cable, m), the reached tip on <ns>/tip_pose, the status on
/diagnostics and the section frames on /tf (README: ROS 2). The domain is $ROS_DOMAIN_ID;
discovery follows $ROS_AUTOMATIC_DISCOVERY_RANGE but defaults to LOCALHOST, and $CYCLONEDDS_URI
is applied last, as rmw_cyclonedds_cpp does. Stops on Ctrl-C, SIGTERM or after --seconds.
"""

from __future__ import annotations

import argparse
import json
import logging
import signal
import sys
import threading
from pathlib import Path

from pdqik.client.errors import ClientError
from pdqik.client.ros2.bridge import BridgeOptions, Ros2Bridge
from pdqik.client.ros2.dds import Discovery, discovery_from_environment
from pdqik.common.cli import EXIT_FAILURE, EXIT_OK, add_standard_arguments, configure_logging
from pdqik.proto.errors import ProtocolError
from pdqik.proto.ros2.names import RosNaming, check_domain, domain_from_environment
from pdqik.proto.transport import add_zenoh_arguments, options_from_args
from pdqik.proto.zenoh_logging import init_zenoh_logging

PROGRAM = "pdq-ros2"
_log = logging.getLogger("pdqik.client")


def build_parser() -> argparse.ArgumentParser:
    """Flags of `pdq-ros2`."""
    p = argparse.ArgumentParser(
        prog=PROGRAM, description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    add_standard_arguments(p)
    p.add_argument("--robot-id", default="paper3", help="robot to serve to ROS 2 (default: paper3)")
    p.add_argument(
        "--namespace", default=None, metavar="NS", help="ROS namespace of its topics (default /pdq/<robot>)"
    )
    p.add_argument(
        "--frame-prefix",
        default=None,
        metavar="PREFIX",
        help="prefix of frame ids and joint names (default <robot>_)",
    )
    p.add_argument(
        "--domain-id",
        type=int,
        default=None,
        metavar="N",
        help="ROS domain id, 0..232 (default $ROS_DOMAIN_ID, else 0)",
    )
    p.add_argument(
        "--discovery",
        choices=[d.value for d in Discovery],
        default=None,
        help="DDS discovery range: localhost (loopback only), subnet (multicast, ROS 2's own default) "
        "or off (default: $ROS_AUTOMATIC_DISCOVERY_RANGE, else localhost)",
    )
    p.add_argument(
        "--tf-every", type=int, default=10, metavar="N", help="publish /tf with every Nth answer (default 10)"
    )
    p.add_argument(
        "--record",
        type=Path,
        default=None,
        metavar="FILE.mcap",
        help="record targets, answers and status as a rosbag2 (MCAP)",
    )
    p.add_argument(
        "--seconds",
        type=float,
        default=0.0,
        metavar="S",
        help="stop after S seconds, 0 = on Ctrl-C (default)",
    )
    p.add_argument(
        "--server-timeout",
        type=float,
        default=5.0,
        metavar="S",
        help="wait this long for the server, s (default 5)",
    )
    p.add_argument(
        "--json", type=Path, default=None, metavar="PATH", help="write the bridge's counters (JSON) at exit"
    )
    add_zenoh_arguments(p)
    return p


def options_of(args: argparse.Namespace) -> BridgeOptions:
    """The bridge's settings of parsed flags.

    Raises:
        ProtocolError: a name, the domain or a Zenoh setting is not allowed.
    """
    if args.tf_every < 1 or args.seconds < 0 or args.server_timeout < 0:
        raise ProtocolError(
            f"--tf-every {args.tf_every} (>= 1), --seconds {args.seconds} and --server-timeout "
            f"{args.server_timeout} (>= 0) out of range"
        )
    domain = check_domain(args.domain_id) if args.domain_id is not None else domain_from_environment()
    discovery = Discovery(args.discovery) if args.discovery else discovery_from_environment()
    return BridgeOptions(
        robot_id=args.robot_id,
        naming=RosNaming.default(args.robot_id, args.namespace, args.frame_prefix),
        domain_id=domain,
        discovery=discovery,
        transport=options_from_args(args, role="client"),
        tf_every=args.tf_every,
        record=args.record,
        server_timeout_s=args.server_timeout,
    )


def main(argv: list[str] | None = None) -> int:
    """Entry point of `pdq-ros2`; returns the process exit code (pdqik.common.cli)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    configure_logging(args.log_level, PROGRAM)
    init_zenoh_logging()
    try:
        options = options_of(args)
    except ProtocolError as exc:
        parser.error(str(exc))
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    try:
        bridge = Ros2Bridge(options)
    except (ClientError, ProtocolError) as exc:
        _log.error("%s", exc)
        return EXIT_FAILURE
    naming = options.naming
    _log.info(
        "serving %s to ROS 2 over DDS: domain %d, discovery %s, "
        "%s/{target,joint_states,cable_states,tip_pose}, %s, %s",
        options.robot_id,
        options.domain_id,
        options.discovery.value,
        naming.namespace,
        naming.diagnostics_topic,
        naming.tf_topic,
    )
    try:
        stop.wait(args.seconds if args.seconds > 0 else None)
    finally:
        recorded = bridge.close()
    stats = bridge.stats()
    if recorded is not None:
        _log.info("recorded %d messages to %s", stats["recorded_messages"], recorded)
    print(json.dumps(stats))
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(stats, indent=2) + "\n", encoding="utf-8")
    return EXIT_OK


if __name__ == "__main__":
    sys.exit(main())
