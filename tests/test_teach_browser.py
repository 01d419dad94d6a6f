"""A person teaches through the page in a real headless Chromium: `gail-footstep teach` on the smoke
world, three sets clicked on the side view, a refused click, End episode; then the touchdowns, the
/footstep_plan messages on DDS and the bag's pairs are checked against the clicks."""

from __future__ import annotations

import json
import os
import shutil
import socket
import subprocess
import time
import urllib.request

import numpy as np
import pytest
import rclpy
from geometry_msgs.msg import PoseArray
from playwright.sync_api import sync_playwright
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor

from helpers.browser import launch
from gail_footstep.data.dataset import build_dataset
from sim_bridge.nodes.spinner import Spinner
from sim_bridge.processes import stop_group, wait_for

SETS = 3
STEP_AHEAD_M = 0.12
"""The test's person aims each moving foot this far ahead of where it stands [m]."""
MIN_STEP_M = 0.04
TOUCHDOWN_TOLERANCE_M = 0.02


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def choose(strip: list[dict], foot_x: float) -> float | None:
    """The person's pick: among the candidates the verifier passes at least MIN_STEP_M ahead, the
    one nearest STEP_AHEAD_M ahead, taken from the middle of its run of passing candidates (a click
    lands on a pixel, a few mm off); None: keep the foot."""
    ok = [c["x"] for c in strip if c["status"] == "ok" and c["x"] - foot_x >= MIN_STEP_M]
    if not ok:
        return None
    x = min(ok, key=lambda v: abs(v - foot_x - STEP_AHEAD_M))
    xs = [c["x"] for c in strip]
    i = xs.index(x)
    if 0 < i < len(xs) - 1 and not (strip[i - 1]["status"] == "ok" and strip[i + 1]["status"] == "ok"):
        inner = [v for v in ok if xs.index(v) not in (0, len(xs) - 1)
                 and strip[xs.index(v) - 1]["status"] == "ok" and strip[xs.index(v) + 1]["status"] == "ok"]
        if inner:
            x = min(inner, key=lambda v: abs(v - foot_x - STEP_AHEAD_M))
    return x


def state(page) -> dict:
    return page.evaluate("window.teach.state")


def click_at(page, leg: int, x: float) -> dict:
    """Select the leg, click the side view at x; returns the page's reply for the pick."""
    page.click(f"#leg-{leg}")
    page.evaluate("window.teach.lastReply = null")
    px, py = page.evaluate(f"window.teach.sidePx({x})")
    page.mouse.click(px, py)
    page.wait_for_function("() => window.teach.lastReply !== null", timeout=10_000)
    return page.evaluate("window.teach.lastReply")


@pytest.mark.system
def test_a_person_teaches_three_sets_in_a_real_browser_and_the_bag_holds_them(tmp_path):
    port = free_port()
    domain = 1 + (os.getpid() + 53) % 101
    env = {**os.environ, "ROS_DOMAIN_ID": str(domain), "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
    out = tmp_path / "teach"
    log = open(tmp_path / "teach.log", "w")
    proc = subprocess.Popen(
        ["gail-footstep", "teach", "--suite", "smoke", "--world", "smoke_updown", "--out", str(out),
         "--port", str(port), "--real-time-factor", "0"],
        env=env, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
    context = Context()
    rclpy.init(context=context, domain_id=domain)
    node = rclpy.create_node("teach_test_observer", context=context)
    plans: list[PoseArray] = []
    node.create_subscription(PoseArray, "/footstep_plan", plans.append, 10)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    spinner = Spinner(executor, name="teach_test").start()
    url = f"http://127.0.0.1:{port}/"

    def output() -> str:
        with open(tmp_path / "teach.log", errors="replace") as f:
            return f.read()[-5000:]

    def page_up() -> bool:
        try:
            return urllib.request.urlopen(url, timeout=2).status == 200
        except OSError:
            return proc.poll() is not None

    clicks: list[dict[int, float]] = []
    feet_at_set: list[np.ndarray] = []
    try:
        assert wait_for(page_up, 120.0), output()
        assert proc.poll() is None, output()
        with sync_playwright() as p:
            browser = launch(p)  # fails, with the reason, where the browser cannot start
            try:
                page = browser.new_page(viewport={"width": 1360, "height": 720})
                page.goto(url)
                for k in range(SETS):
                    page.wait_for_function(
                        f"() => {{ const s = window.teach.state; return s && s.idle && s.strips && "
                        f"s.completed_sets === {k} && window.teach.sidePx; }}", timeout=120_000)
                    s = state(page)
                    feet = np.array(s["feet"])
                    feet_at_set.append(feet)
                    picks: dict[int, float] = {}
                    for leg in s["crawl_order"]:
                        s = state(page)  # the strips of the later legs follow the earlier picks
                        x = choose(s["strips"][str(leg)], feet[leg, 0])
                        if x is None:
                            continue
                        reply = click_at(page, leg, x)
                        assert reply.get("status") == "ok", (k, leg, x, reply)
                        picks[leg] = reply["x"]
                        page.wait_for_function(f"() => window.teach.state.picks['{leg}'] !== undefined "
                                               f"&& window.teach.state.strips", timeout=10_000)
                    assert picks, f"set {k}: the verifier passed no step of at least {MIN_STEP_M} m"
                    clicks.append(picks)
                    page.click("#step")
                    page.wait_for_function("() => document.getElementById('message').textContent === 'set sent'",
                                           timeout=10_000)
                page.wait_for_function(f"() => {{ const s = window.teach.state; return s && s.idle && s.strips && "
                                       f"s.completed_sets === {SETS}; }}", timeout=120_000)
                s = state(page)
                # the robot stepped where the person clicked: each moved leg's touchdown in its set
                by_leg: dict[str, list[float]] = {}
                for td in s["touchdowns"]:
                    by_leg.setdefault(td["leg"], []).append(td["x"])
                for k, picks in enumerate(clicks):
                    for leg, x in picks.items():
                        near = [t for t in by_leg[s["legs"][leg]] if abs(t - x) < TOUCHDOWN_TOLERANCE_M]
                        assert near, (k, s["legs"][leg], x, by_leg)
                assert len(plans) == SETS

                # the person takes the last set back: the robot stays, its pair leaves the dataset
                page.click("#undo-set")
                page.wait_for_function(f"() => document.getElementById('message').textContent === "
                                       f"'set {SETS - 1} taken back: no demonstration'", timeout=10_000)

                # a click the verifier refuses is shown as refused and is not sent
                leg = s["crawl_order"][0]
                refused = [c for c in s["strips"][str(leg)] if c["status"] == "refused"]
                assert refused, s["strips"][str(leg)]
                bad = refused[len(refused) // 2]
                reply = click_at(page, leg, bad["x"])
                assert reply["status"] == "refused" and reply["reason"], reply
                page.wait_for_function(f"() => window.teach.state.picks['{leg}'] !== undefined", timeout=10_000)
                assert "refused" in page.inner_text("#message")
                assert page.inner_text("#picks").count("refused") == 1
                screenshot = tmp_path / "teach_page.png"
                page.screenshot(path=str(screenshot))
                if os.environ.get("GAIL_FOOTSTEP_SCREENSHOT"):  # the README's picture (docs/images)
                    shutil.copy(screenshot, os.environ["GAIL_FOOTSTEP_SCREENSHOT"])
                page.click("#step")
                page.wait_for_function("() => document.getElementById('message').textContent.startsWith('not sent')",
                                       timeout=10_000)
                assert "refused by the verifier" in page.inner_text("#message")
                time.sleep(2.0)
                assert len(plans) == SETS, "a refused set reached /footstep_plan"
                assert state(page)["sets_sent"] == SETS
                page.click("#end")
            finally:
                browser.close()
        assert proc.wait(timeout=90) == 0, output()
    finally:
        spinner.stop()
        executor.shutdown()
        node.destroy_node()
        context.try_shutdown()
        stop_group(proc, grace_s=20.0)
        log.close()

    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["demonstrator"] == "human"
    [episode] = manifest["episodes"]
    assert episode["demonstrator"] == "human" and episode["ok"], episode
    arrays, summary = build_dataset([out], cache_dir=None)
    assert list(arrays["bag_demonstrator"]) == ["human"]
    assert summary.pairs == SETS - 1, summary  # the last set was taken back
    for k, picks in enumerate(clicks[:-1]):
        nxt, now = arrays["next_footholds_odom"][k], arrays["footholds_odom"][k]
        np.testing.assert_allclose(now[:, 0], feet_at_set[k][:, 0], atol=0.015)  # the state is the clicked-on feet
        for leg in range(4):
            want = picks.get(leg, now[leg, 0])  # a leg not clicked keeps its foot
            assert abs(nxt[leg, 0] - want) < TOUCHDOWN_TOLERANCE_M, (k, leg, nxt[leg], want)
            assert abs(now[leg, 0] + arrays["action"][k, 2 * leg] - want) < TOUCHDOWN_TOLERANCE_M
