"""elevation_map: robot-centric elevation mapping with uncertainty (Fankhauser et al. 2014)."""
