"""The safety layer (learning.safety): the verifier's checks against hand-built sets, its choice
among a policy's proposals, its counts; the policy's proposals; the null control; and the rule that
the deployed policy path does not import the scripted expert."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
import torch

from gail_footstep.feasibility import CrawlReplay, MapTerrain, safe_intervals
from gail_footstep.learning.safety import SafetyLayer, VerifierConfig, verify_set
from test_map_terrain import R, perfect_map, staircase, start_feet


def _floor_sets():
    """(feet, a set that passes): the stance with its front feet at 1.3513 and hind feet at 0.4487 on
    the floor (first riser at 1.5, fitted up-edge 1.52); the hind feet 0.1 m on, the front 0.05 m."""
    feet = start_feet(0.9)
    ok = feet.copy()
    ok[2:, 0] += 0.1
    ok[:2, 0] += 0.05
    return feet, ok


def _check(targets, feet, E, centre=(1.5, 0.0)):
    layer = SafetyLayer("verifier")
    terrain = MapTerrain.from_map(E, centre, feet)
    replay = CrawlReplay(terrain, layer.rules)
    return verify_set(targets, feet, terrain, layer.rules, replay, safe_intervals(terrain, layer.rules.edge_margin_m))


def test_verifier_passes_a_floor_stride_and_names_each_broken_rule():
    E = perfect_map(staircase())
    feet, ok = _floor_sets()
    assert _check(ok, feet, E).ok
    # LF 5 cm before the fitted edge (< 8 cm): the crawl order is LH LF RH RF, so LF is the first to fail
    edge = ok.copy()
    edge[0, 0] = 1.47
    c = _check(edge, feet, E)
    assert not c.ok and c.leg == 0 and c.reason.startswith("edge")
    # LF past its side's span: at most LH (0.549 after its step) + 2 x 0.4513 + 0.03 = 1.482
    wide = ok.copy()
    wide[0, 0] = 1.49
    c = _check(wide, feet, E)
    assert not c.ok and c.leg == 0 and c.reason.startswith("step range")
    # LH 0.5 m forward: beyond max_foot_step_m 0.44 (and the same-side gap to LF)
    far = ok.copy()
    far[2, 0] = feet[2, 0] + 0.5
    c = _check(far, feet, E)
    assert not c.ok and c.leg == 2 and c.reason.startswith("step range")
    # every foot kept: nothing to check, the set passes
    assert _check(feet, feet, E).ok


def test_verifier_refuses_a_front_foot_three_risers_above_the_hind_feet():
    # Hind feet on the floor at x 1.35, front feet on the second tread (z 0.34, x 1.95); LF asked
    # onto the third tread (x 2.25, z 0.51): 0.51 above the hind feet > max_front_over_hind_m 0.45,
    # while the step (0.30 m), the span (<= 1.35 + 0.903 + 0.03) and the tread's safe part
    # ([2.2, 2.32] around the fitted edges) allow it.
    E = perfect_map(staircase())
    feet = np.array([[1.95, 0.246, 0.34 + R], [1.95, -0.246, 0.34 + R], [1.35, 0.246, R], [1.35, -0.246, R]])
    t = feet.copy()
    t[0] = [2.25, 0.246, 0.51 + R]
    c = _check(t, feet, E)
    assert not c.ok and c.leg == 0 and c.reason.startswith("stance rules")


def test_layer_sends_the_first_passing_proposal_and_counts_what_it_changed():
    E = perfect_map(staircase())
    feet, good = _floor_sets()
    bad = good.copy()
    bad[0, 0] = 1.47
    layer = SafetyLayer("verifier")
    sent, outcome = layer.choose([bad, good], feet, E, (1.5, 0.0))
    assert outcome == "chosen" and np.array_equal(sent, good)
    sent, outcome = layer.choose([good, bad], feet, E, (1.5, 0.0))
    assert outcome == "passed" and np.array_equal(sent, good)
    sent, outcome = layer.choose([bad], feet, E, (1.5, 0.0))
    assert outcome == "held" and np.array_equal(sent, feet)
    st = layer.stats.to_dict()
    assert st["sets"]["chosen"] == 1 and st["sets"]["passed"] == 1 and st["sets"]["held"] == 1
    # 12 footholds; changed: LF in the chosen set (1.47 -> 1.4013: 0.0687 m) and all four in the held
    # one (LF 1.47 -> 1.3513: 0.1187 m, RF 0.05 m, the hind feet 0.1 m; nominal x 0.4513)
    assert st["footholds"] == 12 and st["footholds_changed"] == 5
    np.testing.assert_allclose(sorted(st["moves_m"]), [0.05, 0.0687, 0.1, 0.1, 0.1187], atol=1e-4)
    assert st["move_median_m"] == pytest.approx(0.1, abs=1e-4) and st["changed_fraction"] == pytest.approx(5 / 12)
    # mode none: the most likely set as it is, unchecked
    none = SafetyLayer("none")
    assert none.choose([bad, good], feet, E, (1.5, 0.0))[1] == "unchecked"
    # a map that knows nothing: the only known level is the floor under the feet, which the fit
    # continues, so the set 3 cm before the (unseen) riser passes; the verifier knows what the map knows
    sent, outcome = layer.choose([bad, good], feet, np.full((200, 200), np.nan), (1.5, 0.0))
    assert outcome == "passed" and np.array_equal(sent, bad)
    with pytest.raises(ValueError, match="safety"):
        SafetyLayer("guard")
    # max_holds holds in a row: no more samples until a set passes
    tight = SafetyLayer("verifier", VerifierConfig(max_holds=2))
    assert tight.samples == 16
    for _ in range(2):
        tight.choose([bad], feet, E, (1.5, 0.0))
    assert tight.holds == 2 and tight.samples == 0
    tight.choose([good], feet, E, (1.5, 0.0))
    assert tight.holds == 0 and tight.samples == 16
    with pytest.raises(ValueError, match="samples"):
        VerifierConfig(samples=-1)


def _bins_payload(bias_x: torch.Tensor) -> dict:
    """A per_leg_bins policy file whose output ignores its input: the last layer's bias is bias_x
    (n bins) and 0 for z."""
    from gail_footstep.commands.null_policy import null_payload
    from gail_footstep.learning.observation import ViewConfig

    p = null_payload(torch.zeros(10, 8), ViewConfig().to_dict())
    n = bias_x.numel()
    sd = dict(p["actor_critic"])
    b = sd["actor_enc.mlp.4.bias"].clone()
    b[:n] = bias_x
    sd["actor_enc.mlp.4.bias"] = b
    return {**p, "actor_critic": sd}


def test_proposals_start_with_the_mode_and_follow_the_likelihood():
    from gail_footstep.learning.models.distributions import FootstepBins
    from gail_footstep.learning.observation import ViewConfig, feet_vector, policy_view
    from gail_footstep.learning.policy import FootstepPolicy

    bins = FootstepBins()
    bias = torch.full((bins.n,), -5.0)
    bias[bins.index(torch.tensor(0.10))] = 2.0  # mode: every leg steps 10 cm
    bias[bins.index(torch.tensor(0.20))] = 1.5
    pol = FootstepPolicy(_bins_payload(bias), safety="verifier")
    feet = start_feet(0.8)
    view = policy_view(
        perfect_map(staircase()), (1.5, 0.0), feet.mean(0) + [0, 0, 0.5], feet_vector(feet, feet.mean(0))
    )
    props = pol.proposals(view, 16)
    np.testing.assert_allclose(
        props[0][0::2], 0.10, atol=1e-6
    )  # x of each leg (the normaliser: mean 0, std 1e-3 floor)
    with torch.no_grad():
        dist = pol.ac.distribution({k: torch.as_tensor(v)[None] for k, v in view.items()})
        logp = [float(dist.log_prob(pol.ac.act_norm(torch.as_tensor(a, dtype=torch.float32)[None]))) for a in props[1:]]
    assert all(a >= b - 1e-6 for a, b in zip(logp, logp[1:])) and len(props) > 2
    pol.reset()
    again = pol.proposals(view, 16)
    pol.reset()
    assert all(np.array_equal(a, b) for a, b in zip(again, pol.proposals(view, 16)))  # reseeded: the same draws
    assert ViewConfig().n_x == view["map"].shape[1]


def test_null_control_steps_the_mean_step_whatever_it_sees():
    from gail_footstep.commands.null_policy import null_payload
    from gail_footstep.learning.observation import ViewConfig, feet_vector, policy_view
    from gail_footstep.learning.policy import FootstepPolicy

    # demonstrations: every leg's dx is 0 or 0.2 m, equally often over 80 values: mean 0.1 m, std
    # (unbiased) 0.1 sqrt(80 / 79)
    a = torch.zeros(20, 8)
    a[::2, 0::2] = 0.2
    p = null_payload(a, ViewConfig().to_dict())
    assert p["null"]["mean_dx_m"] == pytest.approx(0.1, abs=1e-6)
    assert p["null"]["std_dx_m"] == pytest.approx(0.1 * np.sqrt(80 / 79), abs=1e-6)
    pol = FootstepPolicy(p, safety="none")
    g = staircase()
    for x in (0.6, 1.2):  # two different states, the same action
        feet = start_feet(x)
        base = feet.mean(0) + [0, 0, 0.5]
        act = pol.action(policy_view(perfect_map(g), (1.5, 0.0), base, feet_vector(feet, base)))
        np.testing.assert_allclose(act[0::2], 0.1, atol=1e-6)
        np.testing.assert_allclose(act[1::2], 0.0, atol=1e-6)


def test_the_deployed_policy_path_does_not_import_the_expert():
    code = ("import sys, gail_footstep.nodes.footstep_policy_node, gail_footstep.learning.policy; "
            "bad = sorted(m for m in sys.modules if m.startswith('gail_footstep.expert')); "
            "print(bad); sys.exit(1 if bad else 0)")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, f"footstep_policy_node imports the expert: {r.stdout.strip()} {r.stderr[-500:]}"
