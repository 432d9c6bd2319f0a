"""Server side: robot model, kinematics and the compiled PDQ solver."""
