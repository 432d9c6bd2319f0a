"""The 1 kHz server process: options, the loop, one service per robot, the responder, the
compiled wire codec of the hot messages, telemetry and real-time settings."""
