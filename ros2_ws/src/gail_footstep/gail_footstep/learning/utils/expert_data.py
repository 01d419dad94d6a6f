"""Expert fixtures: run an env's scripted expert and save (view, action) pairs as a .npz.

Stands in for the bag dataset (issue 5) in tests and until bags exist; the arrays are
view_map (N, 2, n_x, n_y) (absent without a map), view_feet (N, F), action (N, A), episode (N,),
world (N,) str. The expert's episode is cut when it stalls (no base progress in `stall_sets`
sets; a known limitation of the scripted expert at some flight tops) or fails.
"""

from __future__ import annotations

import numpy as np


def collect_expert_pairs(env, episodes: int, seed: int = 0, stall_sets: int = 3, worlds: list | None = None,
                         noise_std: np.ndarray | float = 0.0) -> dict:
    """Arrays (module doc) from `episodes` expert episodes of env (reset seeds seed + i).

    noise_std > 0 (per action coordinate, [m]): DART-style noise injection (Laskey et al. 2017):
    the executed action is the expert's plus N(0, noise_std^2) (rng seeded by `seed`; the clean
    action when the noisy set is infeasible), the recorded label is always the expert's clean
    action, so the pairs cover the states a slightly wrong learner drifts into."""
    maps, feet, acts, eps, names = [], [], [], [], []
    rng = np.random.default_rng(seed)
    noise = np.broadcast_to(np.asarray(noise_std, dtype=float), (np.asarray(env.action_space.shape).prod(),))
    for i in range(episodes):
        options = {"world": worlds[i % len(worlds)]} if worlds else None
        obs, info = env.reset(seed=seed + i, options=options)
        stuck, buf = 0, []
        while True:
            a = env.expert_action()
            if a is None:
                break
            buf.append((obs, a))
            x0 = float(getattr(env, "p_base", np.zeros(1))[0])
            if np.any(noise > 0.0):
                obs2, r, term, trunc, info = env.step(a + rng.normal(0.0, 1.0, a.shape) * noise)
                if term:  # an infeasible noisy set changes nothing in the fast env: run the clean one
                    obs2, r, term, trunc, info = env.step(a)
                obs = obs2
            else:
                obs, r, term, trunc, info = env.step(a)
            if term:
                buf.pop()  # the failing set is not a demonstration
                break
            stuck = stuck + 1 if hasattr(env, "p_base") and float(env.p_base[0]) - x0 < 0.01 else 0
            if stuck >= stall_sets:
                del buf[-stall_sets:]
                break
            if trunc:
                break
        for o, a in buf:
            if "map" in o:
                maps.append(o["map"])
            feet.append(o["feet"])
            acts.append(a)
            eps.append(i)
            names.append(info.get("world", ""))
    out = {"view_feet": np.array(feet, np.float32), "action": np.array(acts, np.float32),
           "episode": np.array(eps, np.int64), "world": np.array(names)}
    if maps:
        out["view_map"] = np.array(maps, np.float32)
    return out


def save_view_npz(path: str, arrays: dict) -> str:
    np.savez_compressed(path, **arrays)
    return path
