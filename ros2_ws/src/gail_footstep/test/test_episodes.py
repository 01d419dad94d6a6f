"""Several episodes per world: the start-pose jitter and evaluate's --episodes checks."""

import argparse
import json
import os

import numpy as np
import pytest

from gail_footstep.commands import evaluate
from gail_footstep.evaluation.episodes import StartJitter, episode_world
from sim_bridge.worlds.spec import load_suite

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "..", "..", ".."))
SUITE = os.path.join(ROOT, "worlds", "test.yaml")


def test_episode_zero_is_the_suite_world_and_others_stay_within_the_jitter():
    world = load_suite(SUITE).world("up03_r200t304s7")  # start (1.03, 0, 0)
    assert episode_world(world, 0, 3) is world
    jitter = StartJitter(0.05, 0.02, 0.01)
    starts = np.array([[episode_world(world, k, 3, seed=7, jitter=jitter).start.x - 1.03,
                        episode_world(world, k, 3, seed=7, jitter=jitter).start.y,
                        episode_world(world, k, 3, seed=7, jitter=jitter).start.yaw] for k in range(1, 40)])
    assert np.all(np.abs(starts) <= [0.05, 0.02, 0.01])
    # uniform over the box: 39 draws use most of it, and no two episodes share a start
    assert np.all(np.abs(starts).max(axis=0) > [0.04, 0.016, 0.008])
    assert len({tuple(s) for s in np.round(starts, 9)}) == 39
    # only the start changes
    w1 = episode_world(world, 1, 3, seed=7, jitter=jitter)
    assert w1.name == world.name and w1.segments == world.segments and w1.width == world.width


def test_episode_jitter_is_reproducible_and_depends_on_seed_and_world():
    suite = load_suite(SUITE)
    world = suite.world("down01_r176t339s4")
    a = episode_world(world, 2, 1, seed=0).start
    assert episode_world(world, 2, 1, seed=0).start == a
    assert episode_world(world, 2, 1, seed=1).start != a
    assert episode_world(world, 2, 4, seed=0).start != a
    with pytest.raises(ValueError, match="episode"):
        episode_world(world, -1, 1)
    with pytest.raises(ValueError, match="y_m"):
        StartJitter(y_m=-0.1)


def _args(**kw):
    parser = argparse.ArgumentParser()
    evaluate.add_arguments(parser)
    argv = ["--suite", SUITE, "--json", "/nonexistent/out.json"]
    for k, v in kw.items():
        argv += [f"--{k.replace('_', '-')}", str(v)]
    return parser.parse_args(argv)


def test_episodes_need_a_positive_count():
    with pytest.raises(SystemExit, match=">= 1"):
        evaluate.run(_args(episodes=0))


def test_a_jittered_episode_goes_to_the_graph_as_a_one_world_suite(tmp_path):
    """--via ros --episodes N: the nodes read their world from a suite file, so an episode with a
    jittered start gets a one-world copy of the suite with that start; episode 0 the suite itself."""
    from gail_footstep.commands.evaluate import one_world_suite
    from gail_footstep.evaluation.episodes import episode_world
    from sim_bridge.worlds.spec import load_suite

    suite = load_suite(SUITE)
    w0 = suite.world("up00_r160t277s3")
    assert one_world_suite(SUITE, w0, str(tmp_path)) == SUITE
    w1 = episode_world(w0, 1, 0, seed=0)
    path = one_world_suite(SUITE, w1, str(tmp_path))
    copy = load_suite(path)
    assert list(copy.names) == ["up00_r160t277s3"] and copy.world("up00_r160t277s3").start == w1.start != w0.start
    assert copy.world("up00_r160t277s3").segments == w0.segments


def test_jobs_need_a_positive_count_and_ros_graphs_a_domain_each(monkeypatch):
    from gail_footstep.commands.parallel import ros_domain_for_worker

    with pytest.raises(SystemExit, match="--jobs must be >= 1"):
        evaluate.run(_args(jobs=0))
    # the parent keeps its domain; worker k of N takes base + k; none may pass 101
    assert [ros_domain_for_worker(40, k, 3) for k in range(4)] == [40, 41, 42, 43]
    with pytest.raises(ValueError, match="passes 101"):
        ros_domain_for_worker(99, 1, 3)
    monkeypatch.setenv("ROS_DOMAIN_ID", "100")
    with pytest.raises(SystemExit, match="evaluate: --jobs 2 --via ros: ROS_DOMAIN_ID 100 \\+ 2 workers passes 101"):
        evaluate.run(_args(jobs=2, via="ros"))



def test_log_and_trace_dirs_need_the_ros_graph_and_a_policy(tmp_path):
    with pytest.raises(SystemExit, match="--log-dir and --trace-dir need --via ros"):
        evaluate.run(_args(log_dir=tmp_path, via="inproc"))
    with pytest.raises(SystemExit, match="--log-dir and --trace-dir need --via ros"):
        evaluate.run(_args(trace_dir=tmp_path, via="fast", policy="gail"))
    with pytest.raises(SystemExit, match="--trace-dir needs --policy PATH"):
        evaluate.run(_args(trace_dir=tmp_path, via="ros"))

def test_parallel_episodes_give_the_same_records_in_the_same_order(tmp_path):
    """evaluate --jobs 2, and --ray on a local Ray instance of 2 CPUs: the 2 x 2 episodes (8 s of
    sim each) in two processes or two Ray tasks; every record but the wall time equals the serial
    run's, in the same order."""
    out = {}
    for how in ("1", "2", "ray"):
        path = tmp_path / f"jobs_{how}.json"
        args = _args(jobs=2 if how == "ray" else how, episodes=2, max_sim_time=8.0)
        args.json, args.worlds = str(path), ["up00_r160t277s3", "down10_r110t265s3"]
        args.ray = "local" if how == "ray" else None
        assert evaluate.run(args) == 0
        with open(path) as f:
            out[how] = json.load(f)
    strip = {j: [{k: v for k, v in r.items() if k != "wall_time_s"} for r in out[j]["worlds"]] for j in out}
    assert [(r["name"], r["episode"]) for r in strip["1"]] == [
        ("up00_r160t277s3", 0), ("up00_r160t277s3", 1), ("down10_r110t265s3", 0), ("down10_r110t265s3", 1)]
    assert strip["1"] == strip["2"] == strip["ray"]
    assert all(r["touchdowns"] > 0 for r in strip["1"])  # the episodes walked
    assert out["1"]["summary"] == out["2"]["summary"] == out["ray"]["summary"]


def test_an_inprocess_episodes_tick_profile_counts_every_tick_and_only_the_lasers_time_as_laser():
    """evaluation.inproc's TICK_STAGES profile (the bench's graph_ceiling_rtf): 0.5 s of sim at the
    100 Hz control rate are 50 ticks; the laser at 40 Hz (a scan every 10 physics steps of 2.5 ms)
    runs 20 times in them, and `laser` holds time only when a scan callback runs."""
    from dataclasses import replace

    from gail_footstep.evaluation.inproc import TICK_STAGES, EpisodeConfig, run_episode_inproc
    from sim_bridge.physics.runner import resolve_world
    from sim_bridge.physics.simulator import SimConfig
    from sim_bridge.profiling import StageTimes

    world = resolve_world("smoke.yaml", "smoke_updown")
    scans = []
    profiles = {}
    for name, on_scan in (("laser", lambda sim: scans.append(sim.laser_scan())), ("none", None)):
        profiles[name] = StageTimes(TICK_STAGES)
        run_episode_inproc(world, EpisodeConfig(max_sim_time_s=0.5), on_scan=on_scan, profile=profiles[name],
                           sim_config=replace(SimConfig(), laser_enabled=True))
    assert profiles["laser"].ticks == profiles["none"].ticks == 50
    assert len(scans) == 20
    assert profiles["laser"].total_s["laser"] > 0.0 and profiles["none"].total_s["laser"] == 0.0
    for stage in ("state", "controller", "physics", "monitor"):
        assert profiles["none"].total_s[stage] > 0.0, stage


def test_fast_env_episodes_start_from_their_jittered_poses(tmp_path):
    """evaluate --via fast --episodes 2: episode 1 runs from its jittered start, so its record
    differs from episode 0's (an env built from the suite file alone would replay episode 0)."""
    path = tmp_path / "fast.json"
    args = _args(episodes=2, via="fast", max_sim_time=20)
    args.json, args.worlds = str(path), ["up03_r200t304s7", "down04_r138t341s6"]
    assert evaluate.run(args) == 0
    recs = json.loads(path.read_text())["worlds"]
    by_world = {}
    for r in recs:
        by_world.setdefault(r["name"], []).append(r)
    for name, (e0, e1) in by_world.items():
        assert e0["start"] != e1["start"], name
        keys = ("forward_progress_m", "lateral_drift_m", "min_edge_distance_m")
        assert any(e0[k] != e1[k] for k in keys), (name, [(e0[k], e1[k]) for k in keys])


def test_a_policy_evaluation_counts_the_safety_layers_sets(tmp_path):
    """evaluate --policy gail --via inproc: each record says what the safety layer did with the
    policy's sets and footholds, the summary sums them; --safety none counts every set unchecked."""
    out = {}
    for safety in ("verifier", "none"):
        path = tmp_path / f"{safety}.json"
        args = _args(policy="gail", max_sim_time=14.0)
        args.json, args.worlds, args.safety = str(path), ["up00_r160t277s3"], safety
        assert evaluate.run(args) == 0
        out[safety] = json.loads(path.read_text())
    rec = out["verifier"]["worlds"][0]
    st = rec["safety"]
    assert set(st["sets"]) == {"passed", "chosen", "held", "unverified", "unchecked"} and sum(st["sets"].values()) >= 2
    assert st["sets"]["unchecked"] == 0 and st["footholds"] == 4 * sum(st["sets"].values())
    assert out["verifier"]["summary"]["safety_sets"] == st["sets"] and out["verifier"]["safety"] == "verifier"
    none = out["none"]["worlds"][0]["safety"]
    assert none["sets"]["unchecked"] == sum(none["sets"].values()) >= 2 and none["footholds_changed"] == 0
    assert out["none"]["summary"]["footholds_changed_fraction"] == 0.0
    assert rec["touchdowns"] > 0 and out["none"]["worlds"][0]["touchdowns"] > 0


@pytest.mark.system
def test_parallel_graphs_give_the_serial_records(tmp_path, monkeypatch):
    """evaluate --via ros --jobs 2: two graphs at once, each in its own ROS domain, give the records
    of --jobs 1 (the expert, 2 episodes of 8 s of sim, lockstep) up to the graph's own spread: the
    planner and the mapper are not in the lockstep (a plan starts at the tick it arrives, the
    controller's terrain is the map that arrived last), so two runs differ by a touchdown at most
    and by millimetres of progress (2.8 mm in one measured pair); crosstalk between the graphs
    would double every state message and plan."""
    monkeypatch.setenv("ROS_DOMAIN_ID", str(60 + os.getpid() % 30))
    out = {}
    for jobs in (1, 2):
        path = tmp_path / f"ros_jobs{jobs}.json"
        args = _args(jobs=jobs, episodes=2, max_sim_time=8.0, via="ros")
        args.json, args.worlds = str(path), ["up00_r160t277s3"]
        assert evaluate.run(args) == 0
        out[jobs] = json.loads(path.read_text())["worlds"]
    assert [(r["name"], r["episode"]) for r in out[2]] == [("up00_r160t277s3", 0), ("up00_r160t277s3", 1)]
    for serial, parallel in zip(out[1], out[2]):
        for key in ("traversed", "fell", "stalled", "start"):
            assert serial[key] == parallel[key], (key, serial[key], parallel[key])
        assert serial["touchdowns"] > 0 and abs(serial["touchdowns"] - parallel["touchdowns"]) <= 1
        assert parallel["forward_progress_m"] == pytest.approx(serial["forward_progress_m"], abs=0.03)

