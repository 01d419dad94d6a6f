"""Bags -> one .npz of training pairs, with a per-bag cache keyed by the bag's bytes (core, no rclpy).

Arrays written (N pairs, M maps, H = W = 200 for the project's maps; float32 unless noted;
np.load(path, allow_pickle=False) reads them all):

  both modes
    map_elevation   (M, H, W)  map z [m] in odom, NaN = unknown; row r along x, column c along y
    map_variance    (M, H, W)  per-cell variance [m^2], NaN = unknown
    map_centre_xy   (M, 2)     odom x, y of the map centre [m]
    map_stamp_s     (M,)       float64 header stamp of the map [s]
    map_index       (N,)       int64: pair i uses map row map_index[i]
    action          footstep (N, 8) / joint (N, 12), see gail_footstep.data.extract
    t_s             (N,)       float64 stamp of the state [s]
    episode         (N,)       int64 index into bag_paths
    bag_paths       (B,)       str, the bags in input order
    bag_world, bag_suite (B,)  str; bag_seed (B,) int64 (-1 unknown): from the recording's metadata
    bag_demonstrator (B,)  str: "expert" or "human" (the manifest's word, else the bag's metadata)
    bag_set_rule    (B,)       str, footstep mode: "gait_status" or "touchdowns", the bag's set rule
  footstep mode (M == N, map_index == arange(N))
    feet            (N, 8)     (p_odom_foot - p_odom_base) x, z per leg LF RF LH RH [m]
    base_pose       (N, 7)     p_odom_base xyz [m], q_odom_base xyzw
    footholds_odom  (N, 4, 3)  the footholds F_k of the set ending at t_s [m] (the feet measured at t_s
                               with the controller's sets, the touchdowns with the contact rule)
    next_footholds_odom (N, 4, 3)  F_{k+1}; action = (F_{k+1} - F_k)[:, :, (x, z)]
    set_index       (N,)       int64: k, the set's number within its bag
  joint mode (maps deduplicated, M <= N)
    joints          (N, 4, 12) joint positions [rad], JOINT_NAMES order, oldest first

Cache: one entry per bag and mode, <cache_dir>/<key>.npz, key = SHA-256 over the cache format
version, the mode, the ExtractConfig, and for every file of the bag (sorted) its name, size and
the SHA-256 of its bytes. Changing a bag's content, the rules or their parameters gives a new key;
renaming or moving the bag directory does not. Default cache_dir: ~/.cache/gail_footstep/datasets
(or $XDG_CACHE_HOME/gail_footstep/datasets).
"""

from __future__ import annotations

import hashlib
import json
import os
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from gail_footstep.data.bagread import BagError, classify, read_bag
from gail_footstep.data.extract import ExtractConfig, footstep_pairs, joint_pairs

CACHE_VERSION = 2
MODES = ("footstep", "joint")
MANIFEST = "manifest.json"


def default_cache_dir() -> Path:
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "gail_footstep" / "datasets"


def expand_inputs(paths: list[str | Path], include_failed: bool = False) -> list[Path]:
    """Bag paths; a directory holding a `gail-footstep record` manifest.json becomes its episodes'
    bags in manifest order, failed episodes (ok: false) left out unless include_failed."""
    return [p for p, _who in expand_with_demonstrators(paths, include_failed)]


def expand_with_demonstrators(paths: list[str | Path], include_failed: bool = False) -> list[tuple[Path, str]]:
    """expand_inputs with who demonstrated each bag as its manifest says ("demonstrator" of the
    episode, else of the manifest, else "expert": `record` manifests before the field); "" for a
    bag given directly (its own metadata then decides, _extract_one)."""
    out: list[tuple[Path, str]] = []
    for p in map(Path, paths):
        manifest = p / MANIFEST
        if p.is_dir() and manifest.is_file() and not (p / "metadata.yaml").exists():
            try:
                doc = json.loads(manifest.read_text())
                episodes = doc["episodes"]
                default = str(doc.get("demonstrator", "expert"))
            except (ValueError, KeyError, TypeError, AttributeError) as exc:
                raise BagError(manifest, f"not a recording manifest: {exc}") from None
            for ep in episodes:
                if ep.get("ok") or include_failed:
                    out.append((p / ep["bag"], str(ep.get("demonstrator", default))))
        else:
            out.append((p, ""))
    return out


def bag_files(path: Path) -> list[Path]:
    return sorted(f for f in path.rglob("*") if f.is_file()) if path.is_dir() else [path]


def cache_key(path: Path, mode: str, config: ExtractConfig) -> str:
    h = hashlib.sha256()
    h.update(json.dumps({"v": CACHE_VERSION, "mode": mode, "config": asdict(config)}, sort_keys=True).encode())
    for f in bag_files(path):
        h.update(f"{f.relative_to(path) if path.is_dir() else f.name}\0{f.stat().st_size}\0".encode())
        with open(f, "rb") as fh:
            h.update(hashlib.file_digest(fh, "sha256").digest())
    return h.hexdigest()


def atomic_savez(path: Path, arrays: dict) -> None:
    """np.savez to a temporary file beside `path`, then rename: never a half-written file at `path`."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    try:
        with open(tmp, "wb") as f:
            np.savez(f, **arrays)
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


@dataclass
class DatasetSummary:
    bags: int
    cached: int
    messages: int
    steps: int
    sets: int
    pairs: int
    skipped_no_map: int
    seconds: float
    set_rules: dict = field(default_factory=dict)
    demonstrators: dict = field(default_factory=dict)
    """Pairs per demonstrator ("expert", "human")."""

    def line(self, mode: str) -> str:
        unit = "touchdowns" if mode == "footstep" else "samples"
        return (
            f"bags: {self.bags} ({self.cached} from cache), messages: {self.messages}, steps: {self.steps} {unit}, "
            f"sets: {self.sets}, pairs: {self.pairs}, skipped (no map yet): {self.skipped_no_map}, {self.seconds:.2f} s"
            + (
                ""
                if not self.set_rules
                else ", sets from: " + ", ".join(f"{k} ({n} bags)" for k, n in sorted(self.set_rules.items()))
            )
            + ("" if not self.demonstrators else ", pairs by demonstrator: "
               + ", ".join(f"{k} {n}" for k, n in self.demonstrators.items()))
        )


def _extract_one(path: Path, mode: str, config: ExtractConfig) -> dict:
    bag = read_bag(path, mode)
    arrays = footstep_pairs(bag, config) if mode == "footstep" else joint_pairs(bag, config)
    if mode == "footstep":
        arrays["map_index"] = np.arange(len(arrays["action"]), dtype=np.int64)
    meta = bag.metadata
    try:
        seed = int(meta.get("seed", -1))
    except (TypeError, ValueError):
        seed = -1
    arrays["_messages"] = bag.messages
    arrays["_world"] = str(meta.get("world", ""))
    arrays["_suite"] = str(meta.get("suite", ""))
    arrays["_seed"] = seed
    arrays["_demonstrator"] = str(meta.get("demonstrator", "expert"))
    return arrays


def load_bag_pairs(path: Path, mode: str, config: ExtractConfig, cache_dir: Path | None) -> tuple[dict, bool]:
    """The pairs of one bag (from the cache when its key is there); (arrays, from_cache)."""
    classify(path)
    key = cache_key(path, mode, config) if cache_dir is not None else None
    entry = Path(cache_dir) / f"{key}.npz" if key else None
    if entry is not None and entry.is_file():
        try:
            with np.load(entry, allow_pickle=False) as z:
                return {k: z[k] for k in z.files}, True
        except (OSError, ValueError):
            pass  # a damaged cache entry is rebuilt
    arrays = _extract_one(path, mode, config)
    if entry is not None:
        atomic_savez(entry, arrays)
        with np.load(entry, allow_pickle=False) as z:  # same types whether cached or not
            arrays = {k: z[k] for k in z.files}
    return arrays, False


def build_dataset(
    paths: list[str | Path],
    mode: str = "footstep",
    config: ExtractConfig = ExtractConfig(),
    cache_dir: str | Path | None = "default",
    include_failed: bool = False,
) -> tuple[dict[str, np.ndarray], DatasetSummary]:
    """All bags' pairs concatenated (see the module docstring); cache_dir None disables the cache."""
    if mode not in MODES:
        raise ValueError(f"mode: must be one of {MODES}, got {mode!r}")
    t0 = time.perf_counter()
    cache = default_cache_dir() if cache_dir == "default" else (Path(cache_dir) if cache_dir is not None else None)
    listed = expand_with_demonstrators(paths, include_failed)
    bags = [p for p, _who in listed]
    if not bags:
        raise BagError(
            ", ".join(map(str, paths)) or "(no paths)", "no bags to read (a manifest with no successful episodes?)"
        )
    parts, cached = [], 0
    for path in bags:
        arrays, hit = load_bag_pairs(path, mode, config, cache)
        parts.append(arrays)
        cached += hit
    out: dict[str, np.ndarray] = {}
    keys = [k for k in parts[0] if not k.startswith("_") and k != "map_index"]
    shapes = {p["map_elevation"].shape[1:] for p in parts if len(p["map_elevation"])}
    if len(shapes) > 1:
        raise BagError(", ".join(map(str, bags)), f"map shapes differ between bags: {sorted(shapes)}")
    for k in keys:
        vals = [p[k] for p in parts]
        if k in ("map_elevation", "map_variance") and shapes:
            vals = [v.reshape((-1, *next(iter(shapes)))) for v in vals]
        out[k] = np.concatenate(vals, axis=0)
    offsets = np.cumsum([0] + [len(p["map_elevation"]) for p in parts[:-1]])
    out["map_index"] = np.concatenate([p["map_index"] + o for p, o in zip(parts, offsets)]).astype(np.int64)
    out["episode"] = np.concatenate([np.full(len(p["action"]), i, np.int64) for i, p in enumerate(parts)])
    out["bag_paths"] = np.array([str(b) for b in bags])
    out["bag_world"] = np.array([str(p["_world"]) for p in parts])
    out["bag_suite"] = np.array([str(p["_suite"]) for p in parts])
    out["bag_seed"] = np.array([int(p["_seed"]) for p in parts], np.int64)
    # the manifest's word first, else the bag's metadata (cache entries from before the field: expert)
    out["bag_demonstrator"] = np.array([who or str(p.get("_demonstrator", "expert")) for (_b, who), p in
                                        zip(listed, parts)])
    rules = [str(p["_set_rule"]) for p in parts if "_set_rule" in p]
    if rules:
        out["bag_set_rule"] = np.array(rules)
    summary = DatasetSummary(
        bags=len(bags),
        cached=cached,
        messages=int(sum(int(p["_messages"]) for p in parts)),
        steps=int(sum(int(p["_steps"]) for p in parts)),
        sets=int(sum(int(p["_sets"]) for p in parts)),
        pairs=int(len(out["action"])),
        skipped_no_map=int(sum(int(p["_skipped_no_map"]) for p in parts)),
        seconds=time.perf_counter() - t0,
        set_rules={r: rules.count(r) for r in set(rules)},
        demonstrators={str(w): int((out["bag_demonstrator"][out["episode"]] == w).sum())
                       for w in sorted(set(out["bag_demonstrator"]))},
    )
    return out, summary


def write_dataset(out_path: str | Path, arrays: dict[str, np.ndarray]) -> Path:
    out_path = Path(out_path)
    if out_path.suffix != ".npz":
        raise ValueError(f"{out_path}: the output must end in .npz")
    atomic_savez(out_path, arrays)
    return out_path
