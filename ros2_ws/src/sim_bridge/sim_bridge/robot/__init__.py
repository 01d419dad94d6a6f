"""The robot model: dimensions (model.py), URDF (urdf.py), leg kinematics (kinematics.py)."""
