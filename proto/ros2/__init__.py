"""What both ROS 2 faces share (the DDS bridge ``pdq-ros2`` and the server's rmw_zenoh face): the
ROS 2 names, types, hashes and QoS profiles of our topics (names.py), the CDR encoding of the
messages (cdr.py), the ROS messages of one answer in SI units (messages.py), rmw_zenoh's key
expressions and attachment (rmw_zenoh.py). Nothing here imports cyclonedds or rosbags: the server
needs neither.
"""
