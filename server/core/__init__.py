"""The solver core: robot model, PCC kinematics, dual quaternions, tendons, code generation
and the compiled PDQ solver. Imports neither Zenoh nor Rerun (casadi only to build)."""
