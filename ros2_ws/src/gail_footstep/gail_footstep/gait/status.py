"""The /gait_status JSON body (core: no message types). One place for its keys: the
swing_controller_node publishes it in a std_msgs/String (gail_footstep.conversions.gait_status_msg),
the in-process recorder writes the same body to bags, and gail_footstep.data reads the set
boundaries back from it."""

from __future__ import annotations

import json
import math


def _finite(v):
    """JSON has no NaN/inf: non-finite floats become None (recursively)."""
    if isinstance(v, float):
        return v if math.isfinite(v) else None
    if isinstance(v, dict):
        return {k: _finite(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_finite(x) for x in v]
    return v


def gait_status_body(status: dict, t_s: float, ready: bool, events: list[dict], plans_refused: int) -> dict:
    """The /gait_status JSON object, built from StepController.status() plus the node's own fields:

    {"t": sim time [s] of the tick, "ready": the controller has state and accepts plans,
     "phase": "survey"|"idle"|"shift"|"swing"|"settle", "swing_leg": "LF"|...|"" (none),
     "set_index": index of the running (or last started) set, -1 before the first,
     "busy": a set (or the start-up survey) is running, "set_complete": this tick completed a set,
     "completed_sets": count, "last_completed_set": index (-1: none), "touchdowns": count,
     "plans_refused": malformed or ill-timed plans refused so far,
     "events": the controller's events of this tick (dicts with "event": "survey" | "survey_done" |
               "swing" | "touchdown" | "set_complete" | "set_cut" | "refused" | "plan_refused";
               touchdowns carry leg, set, t, p_world_foot [m, odom], target, early, timeout;
               set_complete and survey_done carry t [s])}
    """
    return {
        "t": round(float(t_s), 6),
        "ready": bool(ready),
        "phase": status["phase"],
        "swing_leg": status["swing_leg"],
        "set_index": int(status["set"]),
        "busy": bool(status["busy"]),
        "set_complete": any(e.get("event") == "set_complete" for e in events),
        "completed_sets": int(status["completed_sets"]),
        "last_completed_set": int(status["last_completed_set"]),
        "touchdowns": int(status["touchdowns"]),
        "plans_refused": int(plans_refused),
        "events": _finite(list(events)),
    }


def gait_status_json(status: dict, t_s: float, ready: bool, events: list[dict], plans_refused: int) -> str:
    """gait_status_body as compact JSON text (the String's data)."""
    return json.dumps(gait_status_body(status, t_s, ready, events, plans_refused), separators=(",", ":"))
