"""A person's noise on the expert's labels (learning/demo_noise.py), against what it promises."""

from __future__ import annotations

import json

import numpy as np
import pytest

from gail_footstep.learning.demo_noise import NoiseConfig, perturb_actions

# Two pairs: pair 0 steps LF 0.20 (dz 0.17) and keeps the others; pair 1 steps every leg 0.10.
ACTION = np.array([[0.20, 0.17, 0.0, 0.0, 0.003, 0.0, 0.0, 0.0],
                   [0.10, 0.0, 0.10, 0.0, 0.10, 0.0, 0.10, 0.0]], dtype=np.float32)


def test_without_keeps_every_stepping_leg_moves_two_to_four_cm_and_nothing_else_changes():
    noisy, counts = perturb_actions(ACTION, np.random.default_rng(0), NoiseConfig(0.02, 0.04, keep_prob=0.0))
    assert counts == {"legs_stepping": 5, "kept": 0, "moved": 5}
    moved = np.array([[0, 0], [1, 0], [1, 2], [1, 4], [1, 6]])
    d = np.abs(noisy[moved[:, 0], moved[:, 1]] - ACTION[moved[:, 0], moved[:, 1]])
    assert np.all((d >= 0.02 - 1e-6) & (d <= 0.04 + 1e-6)), d
    same = np.ones(ACTION.shape, bool)
    same[moved[:, 0], moved[:, 1]] = False
    np.testing.assert_array_equal(noisy[same], ACTION[same])  # dz, kept legs (0.003 < 5 mm is a keep)


def test_with_keeps_certain_every_stepping_leg_stays():
    noisy, counts = perturb_actions(ACTION, np.random.default_rng(0), NoiseConfig(keep_prob=1.0))
    assert counts == {"legs_stepping": 5, "kept": 5, "moved": 0}
    np.testing.assert_array_equal(noisy[0], np.array([0, 0, 0, 0, 0.003, 0, 0, 0], np.float32))
    np.testing.assert_array_equal(noisy[1], np.zeros(8))


def test_keeps_come_at_their_rate_signs_are_even_and_the_seed_decides():
    big = np.tile(ACTION[1], (5000, 1))  # 20000 stepping legs
    noisy, counts = perturb_actions(big, np.random.default_rng(3), NoiseConfig(keep_prob=0.15))
    # binomial: 20000 * 0.15 = 3000 +- 3 sqrt(20000 * 0.15 * 0.85) = +- 151
    assert abs(counts["kept"] - 3000) < 151
    dx = (noisy - big)[:, 0::2][noisy[:, 0::2] != 0]
    assert abs(np.mean(dx > 0) - 0.5) < 0.02
    again, _ = perturb_actions(big, np.random.default_rng(3), NoiseConfig(keep_prob=0.15))
    np.testing.assert_array_equal(noisy, again)
    with pytest.raises(ValueError, match="keep_prob"):
        NoiseConfig(keep_prob=1.5)


def test_the_perturb_command_writes_a_collect_folder_with_the_clean_labels_beside(tmp_path):
    from gail_footstep.cli import main as cli_main

    src = tmp_path / "expert"
    (src / "episodes").mkdir(parents=True)
    (src / "collect.json").write_text("{}")
    np.savez(src / "episodes" / "w_s1.npz", action=ACTION, feet=np.zeros((2, 8), np.float32))
    out = tmp_path / "noisy"
    assert cli_main(["perturb", "--bags", str(src), "--out", str(out), "--keep-prob", "0", "--seed", "4"]) == 0
    with np.load(out / "episodes" / "w_s1.npz") as z:
        np.testing.assert_array_equal(z["clean_action"], ACTION)
        assert not np.array_equal(z["action"], ACTION) and z["feet"].shape == (2, 8)
    doc = json.loads((out / "collect.json").read_text())
    assert doc["perturbed"]["moved"] == 5 and doc["perturbed"]["seed"] == 4
    assert cli_main(["perturb", "--bags", str(src), "--out", str(out)]) == 2  # never overwrites
    assert cli_main(["perturb", "--bags", str(tmp_path), "--out", str(tmp_path / "x")]) == 2  # not a collect folder
