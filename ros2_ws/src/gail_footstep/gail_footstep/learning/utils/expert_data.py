"""Expert fixtures: run an env's scripted expert and save (view, action) pairs as a .npz.

Stands in for the bag dataset (issue 5) in tests and until bags exist; the arrays are
view_map (N, 2, n_x, n_y) (absent without a map), view_feet (N, F), action (N, A), episode (N,),
world (N,) str. The expert's episode is cut when it stalls (no base progress in `stall_sets`
sets; a known limitation of the scripted expert at some flight tops) or fails.
"""

from __future__ import annotations

import numpy as np


def _arrays(rows: list) -> dict:
    """The module doc's arrays from (obs, action, episode, world) rows."""
    out = {"view_feet": np.array([o["feet"] for o, _, _, _ in rows], np.float32).reshape(len(rows), -1),
           "action": np.array([a for _, a, _, _ in rows], np.float32).reshape(len(rows), -1),
           "episode": np.array([e for _, _, e, _ in rows], np.int64), "world": np.array([w for _, _, _, w in rows])}
    if rows and "map" in rows[0][0]:
        out["view_map"] = np.array([o["map"] for o, _, _, _ in rows], np.float32)
    return out


def collect_expert_pairs(env, episodes: int, seed: int = 0, stall_sets: int = 3, worlds: list | None = None,
                         noise_std: np.ndarray | float = 0.0) -> dict:
    """Arrays (module doc) from `episodes` expert episodes of env (reset seeds seed + i).

    noise_std > 0 (per action coordinate, [m]): DART-style noise injection (Laskey et al. 2017):
    the executed action is the expert's plus N(0, noise_std^2) (rng seeded by `seed`; the clean
    action when the noisy set is infeasible), the recorded label is always the expert's clean
    action, so the pairs cover the states a slightly wrong learner drifts into."""
    rows = []  # (obs, expert action, episode, world)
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
        rows.extend((o, a, i, info.get("world", "")) for o, a in buf)
    return _arrays(rows)


def save_view_npz(path: str, arrays: dict) -> str:
    np.savez_compressed(path, **arrays)
    return path


def collect_dagger_pairs(env, act_fn, episodes: int, seed: int = 0, worlds: list | None = None, beta: float = 0.0,
                         stall_sets: int = 3, progress: bool = False) -> tuple[dict, dict]:
    """(arrays as collect_expert_pairs, stats) from `episodes` episodes driven by a learner (DAgger,
    Ross, Gordon & Bagnell 2011): in every state the learner visits, the label is the scripted
    expert's action (env.expert_action()); the executed action is the learner's, act_fn(obs), or,
    with probability beta (rng seeded by `seed`), the expert's. The expert takes over one set
    where the learner's set is infeasible (terminated; the fast env is left unchanged by a refused
    set: a takeover) and after stall_sets learner sets in a row that moved the base less than
    1 cm (a stall takeover), so an episode goes on past the learner's mistakes and covers the
    whole world. It ends when the expert is done, when a set the expert runs fails (that pair
    dropped) or stall_sets of them in a row make no progress, or at the env's truncation. stats:
    sets, takeovers, stall_takeovers, expert_sets (beta), learner_success (episodes that reached
    the goal with the learner alone), episodes."""
    rows = []  # (obs, expert action, episode, world)
    rng = np.random.default_rng(seed)
    stats = {"episodes": int(episodes), "sets": 0, "takeovers": 0, "stall_takeovers": 0, "expert_sets": 0,
             "learner_success": 0}
    it = range(episodes)
    if progress:
        from tqdm import tqdm

        it = tqdm(it, desc="dagger episodes", unit="ep")
    for i in it:
        options = {"world": worlds[i % len(worlds)]} if worlds else None
        obs, info = env.reset(seed=seed + i, options=options)
        stuck, expert_stuck, buf, took_over, success = 0, 0, [], False, False
        while True:
            a = env.expert_action()
            if a is None:
                success = not took_over
                break
            buf.append((obs, a))
            x0 = float(env.p_base[0])
            stats["sets"] += 1
            by_expert = stuck >= stall_sets or rng.random() < beta
            if by_expert:
                stats["stall_takeovers" if stuck >= stall_sets else "expert_sets"] += 1
                obs2, r, term, trunc, info = env.step(a)
            else:
                obs2, r, term, trunc, info = env.step(np.asarray(act_fn(obs), dtype=np.float32))
                if term:  # the learner's set is refused: the expert's from the same state
                    stats["takeovers"] += 1
                    by_expert = True
                    obs2, r, term, trunc, info = env.step(a)
            took_over |= by_expert
            obs = obs2
            if term:
                buf.pop()
                break
            moved = float(env.p_base[0]) - x0 >= 0.01
            if by_expert:
                stuck, expert_stuck = 0, (0 if moved else expert_stuck + 1)
                if expert_stuck >= stall_sets:
                    break
            else:
                stuck = 0 if moved else stuck + 1
            if trunc:
                success = bool(info.get("success")) and not took_over
                break
        stats["learner_success"] += int(success)
        rows.extend((o, a, i, info.get("world", "")) for o, a in buf)
    return _arrays(rows), stats
