"""The Unitree H1: constants and model, kinematics, URDF export, the robot motion record."""
