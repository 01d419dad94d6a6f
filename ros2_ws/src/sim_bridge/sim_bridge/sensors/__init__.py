"""Sensors: the analytic laser scanner (laser.py) and contact forces."""
