"""`gail-footstep record --via inproc` writes one bag per episode and a manifest; failed episodes
are left out of datasets by default."""

from __future__ import annotations

import json

import pytest
from rosbags.rosbag2 import Reader

from gail_footstep.cli import main as cli_main
from gail_footstep.data import dataset as ds
from sim_bridge.worlds.spec import resolve_suite_path


def test_record_two_short_episodes_manifest_and_dataset(tmp_path):
    out = tmp_path / "demos"
    suite = str(resolve_suite_path("smoke.yaml"))
    # 3 s of sim time: far too short to traverse, so both episodes are failures.
    assert (
        cli_main(
            [
                "record",
                "--suite",
                suite,
                "--out",
                str(out),
                "--episodes",
                "2",
                "--seed",
                "10",
                "--max-sim-time",
                "3",
                "--map-rate",
                "2",
                "--via",
                "inproc",
                "--scan",
            ]
        )
        == 0
    )
    manifest = json.loads((out / "manifest.json").read_text())
    eps = manifest["episodes"]
    assert [e["seed"] for e in eps] == [10, 11] and len({e["bag"] for e in eps}) == 2
    for e in eps:
        assert e["ok"] is False and e["outcome"]["traversed"] is False
        with Reader(out / e["bag"]) as r:
            counts = {t: i.msgcount for t, i in r.topics.items()}
        assert counts == e["message_counts"]
        assert (
            counts["/joint_states"] == 300 and counts["/elevation_map"] == 7 and counts["/scan"] == 121
        )  # t = 0.01 .. 3.0 s: maps at 0, 0.5, .. 3.0; scans every 25 ms
    with pytest.raises(ds.BagError, match="no bags to read"):
        ds.build_dataset([out], cache_dir=None)
    assert len(ds.expand_inputs([out], include_failed=True)) == 2
    assert cli_main(["record", "--suite", suite, "--out", str(out)]) == 2  # never overwrites


def test_random_start_draws_from_the_suite_start_ranges_by_seed():
    from gail_footstep.commands.record import random_start
    from sim_bridge.worlds.spec import load_suite

    world = load_suite("worlds/train.yaml").worlds[0]
    edge = float(world.segments[0].length)
    starts = [random_start(world, seed).start for seed in range(50)]
    assert all(0.6 - 1e-9 <= edge - s.x <= 1.0 + 1e-9 for s in starts)  # 0.6-1.0 m before the first edge
    assert all(abs(s.y) <= 0.1 and abs(s.yaw) <= 0.2 for s in starts)
    assert random_start(world, 7) == random_start(world, 7)  # the episode seed decides
    assert len({(s.x, s.y, s.yaw) for s in starts}) == 50
    assert random_start(world, 7).segments == world.segments and random_start(world, 7).name == world.name


def test_recorded_sets_are_the_experts_plans(tmp_path):
    """An in-process recording writes /gait_status, the dataset takes the controller's sets from it,
    and the expert's next set, replanned from each stored state on the world's exact geometry,
    gives the recorded action: each label is the plan the expert made (a touchdown lands within
    ~1 mm of its target). The touchdown rule's labels on the same bag are further off (~1 cm here:
    its state feet are measured after they rolled forward, and a set that keeps a foot merges with
    the next)."""
    import numpy as np

    from gail_footstep.data.extract import ExtractConfig
    from gail_footstep.expert.planner import ExpertPlanner
    from sim_bridge.robot.transforms import yaw_from_quat
    from sim_bridge.worlds.geometry import TerrainGeometry
    from sim_bridge.worlds.spec import load_suite

    out = tmp_path / "demos"
    suite = str(resolve_suite_path("smoke.yaml"))
    assert (
        cli_main(
            [
                "record",
                "--suite",
                suite,
                "--out",
                str(out),
                "--max-sim-time",
                "30",
                "--map-rate",
                "1",
                "--via",
                "inproc",
            ]
        )
        == 0
    )
    arrays, summary = ds.build_dataset([out], cache_dir=None, include_failed=True)
    assert summary.set_rules == {"gait_status": 1} and summary.pairs >= 3, summary.line("footstep")
    planner = ExpertPlanner(TerrainGeometry.from_spec(load_suite(suite).worlds[0]))

    def replan_error(arrays) -> np.ndarray:
        err = []
        for i in range(len(arrays["action"])):
            # the feet the planner measured: footholds_odom (controller rule) or base + feet (both rules)
            feet = arrays["footholds_odom"][i].astype(float)
            feet[:, [0, 2]] = arrays["base_pose"][i, [0, 2]] + arrays["feet"][i].reshape(4, 2)
            nxt = planner.next_set(feet, float(yaw_from_quat(arrays["base_pose"][i, 3:7].astype(float))))
            err.append(np.linalg.norm((nxt - feet)[:, [0, 2]] - arrays["action"][i].reshape(4, 2), axis=1))
        return np.concatenate(err)

    err = replan_error(arrays)
    assert np.median(err) < 0.003 and np.mean(err < 0.01) >= 0.9, np.round(err, 4)
    by_td, _ = ds.build_dataset(
        [out], "footstep", ExtractConfig(sets_from="touchdowns"), cache_dir=None, include_failed=True
    )
    assert np.median(replan_error(by_td)) > 0.005


def test_manifests_say_who_demonstrated_each_bag(tmp_path):
    """A teach manifest marks its episodes human; a record manifest expert (its top-level field, or
    nothing at all in manifests written before the field); a bag given directly is left to its own
    metadata ("")."""
    import json

    from gail_footstep.data import dataset as ds

    teach, record, old = tmp_path / "teach", tmp_path / "record", tmp_path / "old"
    for d in (teach, record, old):
        d.mkdir()
    episode = {"world": "w", "episode": 0, "seed": 0, "ok": True}
    (teach / "manifest.json").write_text(json.dumps({"demonstrator": "human", "episodes": [
        {**episode, "bag": "w/ep000", "demonstrator": "human"}, {**episode, "bag": "w/ep001", "ok": False}]}))
    (record / "manifest.json").write_text(json.dumps({"demonstrator": "expert", "episodes": [
        {**episode, "bag": "w/ep000", "demonstrator": "expert"}]}))
    (old / "manifest.json").write_text(json.dumps({"episodes": [{**episode, "bag": "w/ep000"}]}))
    listed = ds.expand_with_demonstrators([teach, record, old, tmp_path / "bare_bag"])
    assert [(p.relative_to(tmp_path).as_posix(), who) for p, who in listed] == [
        ("teach/w/ep000", "human"), ("record/w/ep000", "expert"), ("old/w/ep000", "expert"), ("bare_bag", "")]
    assert ds.expand_inputs([teach], include_failed=True) == [teach / "w/ep000", teach / "w/ep001"]


def test_record_jobs_two_and_ray_give_the_manifest_and_bags_of_jobs_one(tmp_path):
    """Two worker processes, and two Ray tasks on a local Ray instance, record the same episodes in
    the same order, with equal records and bags of equal message counts (in process the episode is
    deterministic per seed); the Ray tasks' bags come back into --out."""
    suite = str(resolve_suite_path("smoke.yaml"))
    manifests = {}
    for how in ("1", "2", "ray"):
        out = tmp_path / f"jobs_{how}"
        extra = ["--jobs", "2", "--ray"] if how == "ray" else ["--jobs", how]
        assert cli_main(["record", "--suite", suite, "--out", str(out), "--episodes", "3", "--seed", "5",
                         "--max-sim-time", "6", "--via", "inproc", *extra]) == 0
        manifests[how] = json.loads((out / "manifest.json").read_text())["episodes"]
        for ep in manifests[how]:  # every bag is in --out and readable, with the counts the manifest says
            with Reader(out / ep["bag"]) as r:
                assert {t: i.msgcount for t, i in r.topics.items()} == ep["message_counts"]

    def comparable(ep: dict) -> dict:
        outcome = {k: v for k, v in ep["outcome"].items() if k != "wall_time_s"}
        return {**ep, "outcome": outcome, "bytes": None}

    assert [e["seed"] for e in manifests["2"]] == [5, 6, 7]
    assert [comparable(e) for e in manifests["2"]] == [comparable(e) for e in manifests["1"]]
    assert [comparable(e) for e in manifests["ray"]] == [comparable(e) for e in manifests["1"]]
    assert manifests["1"][0]["outcome"]["touchdowns"] > 0  # 6 s: the survey and the first steps
