"""Feasibility of footholds for the crawl: the rules the scripted expert plans with and the safety
verifier checks learned sets with (one module, so that both apply the same rules).

rules.py: FeasibilityConfig, the stance rules and the safe intervals of a terrain; replay.py: the
crawl replay (reach and shank clearance at the base poses the controller moves through);
map_terrain.py: a staircase fitted to the robot's own elevation map, the terrain the verifier
replays on. No ROS, no expert.
"""

from .map_terrain import MapTerrain, MapTerrainConfig
from .replay import CrawlReplay
from .rules import TREAD_CHANGE_M, FeasibilityConfig, in_intervals, rules_mask, safe_intervals, step_range

__all__ = ["FeasibilityConfig", "TREAD_CHANGE_M", "rules_mask", "step_range", "safe_intervals", "in_intervals",
           "CrawlReplay", "MapTerrain", "MapTerrainConfig"]
