"""The client library (`RobotClient`), the haptic client and the load test. Needs only
eclipse-zenoh, protobuf and numpy: no casadi, no rerun-sdk."""
