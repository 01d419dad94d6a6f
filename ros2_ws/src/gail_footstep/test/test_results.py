"""`gail-footstep results` (the README's table) and shipped-policy names, against hand-built inputs."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from gail_footstep.commands import results
from gail_footstep.commands.results import BEGIN, END, rewrite_block, table
from gail_footstep.learning.policy import SHIPPED_POLICIES, resolve_policy_path


ROOT = Path(__file__).resolve().parents[4]


def _rec(traversed, ascended, descended, fell, stalled=False):
    return {"traversed": traversed, "ascended": ascended, "descended": descended, "fell": fell, "stalled": stalled}


def test_table_puts_the_report_first_and_counts_the_layers_changes():
    evals = {
        ("gail", "none"): {"worlds": [_rec(False, True, False, True), _rec(True, True, None, False)],
                           "summary": {"edge_distance_p01_m": 0.031}},
        ("gail", "verifier"): {"worlds": [_rec(True, True, True, False), _rec(False, False, None, False, True)],
                               "summary": {"edge_distance_p01_m": 0.06, "footholds_changed_fraction": 0.125,
                                           "foothold_move_median_m": 0.0342}},
        ("null", "verifier"): {"worlds": [_rec(False, False, False, False, True), _rec(False, False, None, True)],
                               "summary": {"edge_distance_p01_m": None, "footholds_changed_fraction": 0.5,
                                           "foothold_move_median_m": 0.1}},
        ("expert", "-"): {"worlds": [_rec(True, True, True, False), _rec(True, True, None, False)],
                          "summary": {"edge_distance_p01_m": 0.0754}},
    }
    errors = {"gail": {"kind": "foothold_median_cm", "value": 2.345, "pairs": 10}}
    md = table(evals, errors, "worlds/test.yaml", "inproc", 3)
    rows = [line for line in md.splitlines() if line.startswith("| ")][1:]
    assert rows[0].startswith("| the report (Gazebo, ROS 1; human demonstrations) | none | 4/7")
    # descended counts only the world that goes down (None elsewhere): 0 of 1
    assert rows[1] == "| gail | none | **1/2** | 1/2 | 0/2 | 2/2 | 0/1 | 0 % (none) | 3.1 cm | 2.3 cm (median) |"
    assert rows[2] == ("| gail | verifier (veto only) | **1/2** | 0/2 | 1/2 | 1/2 | 1/1 | 12 % (3.4 cm) | 6.0 cm "
                       "| 2.3 cm (median) |")
    assert rows[3].startswith(
        "| null control (constant mean step, sees nothing) | verifier (veto only) | **0/2** | 1/2 | 1/2"
    )
    assert rows[3].endswith("| 50 % (10.0 cm) | - | - |")
    assert rows[4] == "| scripted expert (privileged geometry) | - | **2/2** | 0/2 | 0/2 | 2/2 | 1/1 | - | 7.5 cm | - |"
    assert "3 episodes per world" in md


def test_parse_run_names_the_layer():
    from gail_footstep.commands.results import parse_run

    assert parse_run("gail:none") == ("gail", "none") and parse_run("bc") == ("bc", "verifier")
    assert parse_run("expert") == ("expert", "-")
    with pytest.raises(SystemExit, match="none or verifier"):
        parse_run("gail:guard")


def test_rewrite_block_replaces_only_the_marked_text(tmp_path):
    readme = tmp_path / "README.md"
    readme.write_text(f"# title\nbefore\n{BEGIN}\nold table\n{END}\nafter\n")
    rewrite_block(str(readme), "new table\n")
    assert readme.read_text() == f"# title\nbefore\n{BEGIN}\nnew table\n{END}\nafter\n"
    (tmp_path / "plain.md").write_text("no block\n")
    with pytest.raises(ValueError, match="plain.md"):
        rewrite_block(str(tmp_path / "plain.md"), "x")


def test_resolve_policy_path_finds_shipped_names_and_names_them_when_missing(tmp_path):
    share = tmp_path / "share"
    (share / "policies").mkdir(parents=True)
    (share / "policies" / "gail.pt").write_bytes(b"x")
    (share / "policies" / "run7").mkdir()
    (share / "policies" / "run7" / "policy.pt").write_bytes(b"y")
    assert resolve_policy_path("gail", str(share)) == os.path.join(share, "policies", "gail.pt")
    assert resolve_policy_path("run7", str(share)) == os.path.join(share, "policies", "run7", "policy.pt")
    own = tmp_path / "mine.pt"
    own.write_bytes(b"z")
    assert resolve_policy_path(str(own), str(share)) == str(own)
    with pytest.raises(FileNotFoundError) as err:
        resolve_policy_path("no-such-policy", str(share))
    assert all(name in str(err.value) for name in SHIPPED_POLICIES)


@pytest.mark.parametrize("name", SHIPPED_POLICIES)
def test_every_shipped_policy_is_installed_and_loads_with_weights_only(name):
    import torch

    from gail_footstep.learning.joint_policy import policy_mode
    from gail_footstep.learning.runners.checkpoint import load_policy

    path = resolve_policy_path(name)
    assert os.path.getsize(path) < 2.5e6, f"{path}: shipped policies must stay small"
    payload = load_policy(path)
    assert policy_mode(payload) == ("joint" if name.endswith("-joint") else "footstep")
    assert payload["algo"] == name.split("-")[0]
    if name == "null":  # the null control: a policy whose output ignores its input
        sd = payload["actor_critic"]
        assert payload["actor"] == "per_leg_bins" and not sd["actor_enc.mlp.4.weight"].any()
        assert not sd["actor_enc.local.4.weight"].any() and not sd["actor_enc.local.4.bias"].any()
    torch.load(path, weights_only=True)  # what load_policy does, asserted directly


def test_the_table_names_each_policy_file_by_its_sha256(tmp_path):
    f = tmp_path / "p.pt"
    f.write_bytes(b"abc")
    # sha256("abc") = ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad
    assert results.fingerprint_line({"gail": str(f)}) == "Policy files: `gail` sha256 ba7816bf8f01."


def test_the_readme_results_block_measured_the_shipped_policy_files():
    """The README's table is regenerated (`make results`) whenever a shipped footstep policy changes:
    its fingerprint line names the SHA-256 of each file it measured."""
    import re

    text = (ROOT / "README.md").read_text()
    block = text.split(results.BEGIN, 1)[1].split(results.END, 1)[0]
    found = dict(re.findall(r"`([\w-]+)` sha256 ([0-9a-f]{12})", block))
    for name in ("gail", "bc", "null"):
        assert name in found, f"README.md results block: no fingerprint of {name}.pt (run `make results`)"
        path = ROOT / "ros2_ws/src/gail_footstep/policies" / f"{name}.pt"
        assert found[name] == results.fingerprint(str(path)), \
            f"README.md results block measured another {name}.pt than the shipped one (run `make results`)"
