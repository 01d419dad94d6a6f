"""Expert-labelled physics states (learning.utils.physics_collect, `gail-footstep collect`): the DART
perturbation against hand values, and short physics episodes driven by the expert and by a learner
that never moves."""

from __future__ import annotations

import json
import os

import numpy as np
import pytest

from gail_footstep.learning.utils.physics_collect import (
    EXPERT, LEARNER, CollectConfig, collect_episode, perturb_targets,
)
from sim_bridge.worlds.spec import load_suite

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "..", "..", ".."))
SMOKE = os.path.join(ROOT, "worlds", "smoke.yaml")


class _Flat:
    """A flat floor at z = 0.1 (height_at only)."""

    @staticmethod
    def height_at(x, y):
        return 0.1


def test_perturbation_moves_only_stepping_legs_and_puts_them_on_the_surface():
    feet = np.array([[1.0, 0.25, 0.131], [1.0, -0.25, 0.131], [0.1, 0.25, 0.131], [0.1, -0.25, 0.131]])
    targets = feet.copy()
    targets[0, 0] += 0.2  # LF steps, the others stay
    out = perturb_targets(targets, feet, _Flat(), np.random.default_rng(3), noise_x_m=0.03, keep_prob=0.0,
                          foot_radius_m=0.031)
    rng = np.random.default_rng(3)
    rng.random()  # LF's keep draw (keep_prob 0: stepped), then its x noise
    dx = rng.normal(0.0, 0.03)
    assert out[0, 0] == pytest.approx(1.2 + dx) and out[0, 2] == pytest.approx(0.131)
    np.testing.assert_array_equal(out[1:], feet[1:])
    kept = perturb_targets(targets, feet, _Flat(), np.random.default_rng(0), noise_x_m=0.03, keep_prob=0.999999,
                           foot_radius_m=0.031)
    np.testing.assert_array_equal(kept, feet)
    with pytest.raises(ValueError, match="keep_prob"):
        CollectConfig(keep_prob=1.0)


@pytest.mark.slow
def test_expert_and_still_learner_episodes_are_labelled_by_the_expert():
    world = load_suite(SMOKE).worlds[0]
    arrays, stats = collect_episode(world, 0, CollectConfig(max_sim_time_s=14.0))
    n = stats["sets"]
    assert n >= 2 and stats["by_expert"] == n and stats["by_learner"] == 0
    assert arrays["map_elevation"].shape == (n, 200, 200) and arrays["action"].shape == (n, 8)
    # the label is the expert's plan: action = targets - feet (x, z per leg); executed = the plan
    d = arrays["targets"] - arrays["p_feet"]
    np.testing.assert_allclose(arrays["action"], d[:, :, [0, 2]].reshape(n, 8), atol=1e-9)
    np.testing.assert_array_equal(arrays["sent"], arrays["targets"])
    assert set(arrays["executed"].tolist()) == {EXPERT}
    # A learner that keeps every foot: after takeover_after_sets (3) sets without progress the
    # expert executes one, so learner and expert alternate 3 : 1; every state has the expert's label.
    still = lambda E, c, p, yaw, feet: np.asarray(feet, dtype=float).copy()  # noqa: E731
    arrays, stats = collect_episode(world, 0, CollectConfig(beta=0.0, max_sim_time_s=14.0), learner=still)
    ex = arrays["executed"].tolist()
    assert ex[:4] == [LEARNER, LEARNER, LEARNER, EXPERT] and stats["takeovers"] >= 1
    assert stats["by_learner"] == ex.count(LEARNER) and not stats["learner_only"]
    with pytest.raises(ValueError, match="learner"):
        collect_episode(world, 0, CollectConfig(beta=0.5))


@pytest.mark.slow
def test_collect_command_resumes_and_refuses_a_foreign_folder(tmp_path):
    from gail_footstep.cli import main

    out = tmp_path / "c"
    argv = ["collect", "--suite", SMOKE, "--out", str(out), "--max-sim-time", "6"]
    assert main(argv) == 0
    log = json.loads((out / "collect.json").read_text())
    (name,) = log["episodes"]
    assert (out / "episodes" / name).is_file() and log["episodes"][name]["sets"] >= 1
    assert main(argv) == 0  # nothing left to run: the episode file is kept
    assert len(json.loads((out / "collect.json").read_text())["runs"]) == 2
    (tmp_path / "other").mkdir()
    (tmp_path / "other" / "notes.txt").write_text("mine")
    assert main(["collect", "--suite", SMOKE, "--out", str(tmp_path / "other")]) == 2
    assert (tmp_path / "other" / "notes.txt").read_text() == "mine"


def test_collect_on_ray_writes_the_episodes_of_one_process(tmp_path):
    """collect --ray (a local Ray instance): the episode files come back into --out, equal array by
    array to a run in this process with the same seeds."""
    import numpy as np

    from gail_footstep.cli import main

    files = {}
    for how in ("inproc", "ray"):
        out = tmp_path / how
        extra = ["--ray", "--jobs", "2"] if how == "ray" else []
        assert main(["collect", "--suite", SMOKE, "--out", str(out), "--episodes", "2", "--max-sim-time", "6",
                     "--seed", "3", *extra]) == 0
        files[how] = sorted((out / "episodes").glob("*.npz"))
    assert [f.name for f in files["ray"]] == [f.name for f in files["inproc"]] and len(files["ray"]) == 2
    for a, b in zip(files["inproc"], files["ray"]):
        with np.load(a) as za, np.load(b) as zb:
            assert za.files == zb.files
            for k in za.files:
                np.testing.assert_array_equal(za[k], zb[k], err_msg=k)
