"""Worlds: suite files (spec.py), exact terrain geometry (geometry.py), PyBullet bodies (builder.py)."""
