"""The scripted expert footstep planner (privileged world geometry)."""
