"""The teaching session and its web server, against hand-computed answers (no ROS).

The map: a floor at z = 0 known everywhere, with a 0.17 m step up at x = 0.50 m. The robot stands in
its nominal stance with yaw 0: feet at x = +-0.4513, y = +-0.246, z = 0.031 (the foot radius), so
(feasibility.rules.step_range with back_step 0.04, max_foot_step 0.44, same-side gap 0.20, span
slack 0.03, half length 0.4513):
  LH's step range = [-0.4513 - 0.04, min(-0.4513 + 0.44, 0.4513 - 0.20)] = [-0.4913, -0.0113];
  after LH steps to -0.25, LF's = [max(0.4513 - 0.04, -0.25 + 0.20), min(0.4513 + 0.44, -0.25 +
  2 * 0.4513 + 0.03)] = [0.4113, 0.6826].
The staircase fitted to the map puts the up-edge one cell past the first row of the step
(MapTerrainConfig.rise_offset_cells): at 0.52, so the edge margin of 0.08 refuses (0.44, 0.60).
A target's z on a known cell is the map's height + the foot radius + 0.01 (TargetHeightConfig).
"""

from __future__ import annotations

import json
import threading
import urllib.error
import urllib.request

import numpy as np
import pytest

from gail_footstep.teach import session as session_module
from gail_footstep.teach.session import TeachSession
from gail_footstep.teach.web import TeachServer, WebConfig

N, RES = 200, 0.02
EDGE_X = 0.50
FEET = np.array([[0.4513, 0.246, 0.031], [0.4513, -0.246, 0.031], [-0.4513, 0.246, 0.031], [-0.4513, -0.246, 0.031]])
LF, RF, LH, RH = range(4)


def step_map(nan: bool = False) -> np.ndarray:
    x = -2.0 + (np.arange(N) + 0.5) * RES  # cell centres of a map centred at (0, 0)
    e = np.where(x[:, None] >= EDGE_X, 0.17, 0.0) * np.ones((1, N))
    return np.full_like(e, np.nan) if nan else e


def idle_session(elevation: np.ndarray | None = None) -> TeachSession:
    s = TeachSession()
    s.update_map(step_map() if elevation is None else elevation, (0.0, 0.0), 5.0, RES)
    s.update_robot(np.array([0.0, 0.0, 0.45]), 0.0, FEET)
    s.update_status({"t": 5.0, "ready": True, "busy": False, "completed_sets": 0, "events": []}, FEET)
    return s


def test_a_pick_outside_the_step_range_is_refused_and_one_inside_passes():
    s = idle_session()
    assert s.idle
    far_back = s.pick(LH, -0.55)  # below -0.4913
    assert far_back.status == "refused" and far_back.reason.startswith("step range")
    assert s.pick(LH, -0.25).status == "ok"


def test_a_pick_within_the_edge_margin_of_the_mapped_step_is_refused():
    s = idle_session()
    s.pick(LH, -0.25)
    near_edge = s.pick(LF, 0.47)  # in LF's range [0.4113, 0.6826], 0.05 m before the edge at 0.52
    assert near_edge.status == "refused" and near_edge.reason.startswith("edge"), near_edge
    assert s.candidate(LF, 0.46).status == "refused"  # 0.06 m before it
    assert s.candidate(LF, 0.43).status == "ok"  # 0.09 m before it
    assert s.candidate(LF, 0.62).status == "ok"  # on the step, 0.10 m past it


def test_step_sends_nothing_while_a_pick_is_refused_then_the_set_decoded_like_a_policy_action():
    s = idle_session()
    s.pick(LH, -0.25)
    s.pick(LF, 0.47)
    targets, reason = s.step()
    assert targets is None and reason.startswith("refused by the verifier: LF: edge"), reason
    assert s.undo() == LF and s.undo() == LH and s.undo() is None
    s.pick(LH, -0.25)
    targets, reason = s.step()
    assert reason == ""
    # LH: x as picked, y = its nominal y (symmetric stance, yaw 0), z = floor 0 + radius 0.031 + 0.01
    np.testing.assert_allclose(targets[LH], [-0.25, 0.246, 0.041], atol=2e-3)
    np.testing.assert_allclose(targets[[LF, RF, RH]], FEET[[LF, RF, RH]], atol=1e-9)  # the others keep their feet
    assert not s.idle and s.picks == {}
    assert s.step() == (None, "the controller is still executing the last set")
    s.update_status({"t": 6.0, "ready": True, "busy": True, "completed_sets": 0, "events": []})
    assert not s.idle


def test_a_pick_within_five_mm_keeps_the_foot_and_bad_legs_or_x_name_the_field():
    s = idle_session()
    assert s.pick(LH, -0.4513 + 0.003).status == "keep" and LH not in s.picks
    with pytest.raises(ValueError, match="leg"):
        s.pick(7, 0.0)
    with pytest.raises(ValueError, match="x"):
        s.pick(LH, float("nan"))


def test_no_staircase_fitted_leaves_the_set_unverified_and_sendable(monkeypatch):
    # With the feet filling the rows under them a fit nearly always exists; here it is refused.
    monkeypatch.setattr(session_module.MapTerrain, "from_map", classmethod(lambda cls, *a, **k: None))
    s = idle_session(step_map(nan=True))
    assert s.pick(LH, -0.25).status == "unverified"
    targets, reason = s.step()
    assert targets is not None and reason == ""
    assert s.sent[-1]["check"] == "unverified"


def test_the_controllers_touchdowns_and_refusals_reach_the_session():
    s = idle_session()
    s.pick(LH, -0.25)
    s.step()
    s.update_status({"t": 7.0, "ready": True, "busy": False, "completed_sets": 0, "plans_refused": 1, "events": [
        {"event": "touchdown", "leg": "LH", "t": 6.9, "p_world_foot": [-0.251, 0.246, 0.03]}]})
    assert s.idle and s.controller_refusals == 1  # a refused set does not leave the page waiting
    assert s.touchdowns == [{"leg": "LH", "x": -0.251, "y": 0.246, "z": 0.03, "t": 6.9}]
    with pytest.raises(ValueError):  # a malformed status changes nothing (teach_node counts it)
        s.update_status({"t": "soon", "ready": False, "busy": True, "completed_sets": 9, "events": []})
    with pytest.raises(ValueError):
        s.update_status({"t": 8.0, "ready": True, "busy": False, "completed_sets": 0, "events": [
            {"event": "touchdown", "leg": "LF", "p_world_foot": ["a", 0, 0]}]})
    assert s.t == 7.0 and s.idle and len(s.touchdowns) == 1


def test_undo_set_takes_the_last_completed_set_back_once_and_only_when_idle():
    s = idle_session()
    assert s.undo_set() == (None, "no set completed yet")
    s.pick(LH, -0.25)
    s.step()
    assert s.undo_set() == (None, "the controller is still executing a set")
    s.update_status({"t": 8.0, "ready": True, "busy": False, "completed_sets": 1, "last_completed_set": 0,
                     "events": []})
    assert s.undo_set() == (0, "")
    assert s.undo_set() == (None, "set 0 is already taken back")
    assert s.view(with_map=False, with_strips=False)["undone_sets"] == [0]


def test_the_view_has_the_strips_profiles_and_map_the_page_draws():
    s = idle_session()
    view = json.loads(json.dumps(s.view()))  # JSON-ready
    lh = view["strips"][str(LH)]
    xs = np.array([c["x"] for c in lh])
    ok = np.array([c["status"] == "ok" for c in lh])
    # the strip runs from 0.10 behind to 0.45 ahead in 0.02 steps; it passes inside the step range only
    assert xs.min() == pytest.approx(-0.5513, abs=1e-3) and xs.max() == pytest.approx(-0.0113, abs=1e-3)
    assert np.all(ok[xs < -0.4913 - 1e-6] == False)  # noqa: E712
    assert ok[(xs > -0.45) & (xs < -0.10)].all()
    left = view["profiles"]["left"]
    z = np.array([np.nan if v is None else v for v in left["z"]])
    x = left["x0"] + left["dx"] * np.arange(z.size)
    assert np.nanmax(np.abs(z[x < EDGE_X - 0.03])) < 1e-6 and np.allclose(z[x > EDGE_X + 0.03], 0.17)
    assert view["map"]["n"] == N


# ---------------------------------------------------------------------- the web server


@pytest.fixture
def server():
    s = idle_session()
    sent: list[np.ndarray] = []
    commands: list[str] = []
    srv = TeachServer(s, threading.Lock(), WebConfig("127.0.0.1", 0, "secret"), sent.append,
                      lambda name, **fields: commands.append(name),
                      log=lambda m: None)
    srv.start()
    yield srv, sent, commands
    srv.stop()


def call(srv, path: str, body=None, token: str | None = "secret"):
    url = f"http://127.0.0.1:{srv.port}{path}" + (f"?token={token}" if token else "")
    data = None if body is None else (body if isinstance(body, bytes) else json.dumps(body).encode())
    req = urllib.request.Request(url, data, {"Content-Type": "application/json"}, method="POST" if data else "GET")
    try:
        with urllib.request.urlopen(req, timeout=10) as r:
            return r.status, r.read().decode()
    except urllib.error.HTTPError as exc:
        return exc.code, exc.read().decode()


def test_the_server_wants_its_token_and_answers_bad_requests_with_one_line(server):
    srv, sent, commands = server
    assert call(srv, "/", token=None)[0] == 403
    assert call(srv, "/", token="wrong")[0] == 403
    code, page = call(srv, "/")
    assert code == 200 and "teach.js" in page
    code, text = call(srv, "/api/pick", b"not json")
    assert code == 400 and "not JSON" in json.loads(text)["error"]
    code, text = call(srv, "/api/pick", {"leg": 9, "x": 0.1})
    assert code == 400 and json.loads(text)["error"].startswith("pick: leg")
    with pytest.raises(ValueError, match="token"):
        WebConfig("0.0.0.0", 8765, "")


def test_the_server_sends_a_passed_set_and_never_a_refused_one(server):
    srv, sent, commands = server
    assert json.loads(call(srv, "/api/pick", {"leg": LH, "x": -0.25})[1])["status"] == "ok"
    assert json.loads(call(srv, "/api/pick", {"leg": LF, "x": 0.47})[1])["status"] == "refused"
    reply = json.loads(call(srv, "/api/step", {})[1])
    assert reply["sent"] is False and "edge" in reply["reason"] and sent == []
    call(srv, "/api/undo", {})
    assert json.loads(call(srv, "/api/step", {})[1])["sent"] is True
    assert len(sent) == 1 and sent[0][LH, 0] == pytest.approx(-0.25)
    assert json.loads(call(srv, "/api/undo_set", {})[1]) == {"set": None,
                                                              "reason": "the controller is still executing a set"}
    call(srv, "/api/reset", {})
    assert commands == ["reset"]
    state = json.loads(call(srv, "/api/state")[1])
    assert state["sets_sent"] == 1 and state["idle"] is False
