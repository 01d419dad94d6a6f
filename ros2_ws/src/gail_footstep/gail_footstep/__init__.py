"""GAIL footstep planning for a simulated ANYmal-like quadruped: gait, expert, bags, learning, evaluation."""
