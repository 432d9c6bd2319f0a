"""Client side (importable without casadi)."""
