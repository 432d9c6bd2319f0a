"""The server: the solver core (``core``), the 1 kHz process (``runtime``) and the Rerun
side (``viewer``)."""
