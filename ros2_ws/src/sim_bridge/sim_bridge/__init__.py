"""sim_bridge: PyBullet simulation of an ANYmal-like quadruped on staircases."""
