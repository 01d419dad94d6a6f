"""Footstep environments (Gymnasium API): the contract, the fast kinematic env, the physics env, a toy env,
the checker."""

__all__ = ["base", "checker", "fast", "feasibility", "toy"]
