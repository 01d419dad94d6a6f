"""Checkpoints and the final policy file: atomic writes, weights_only loads, clear errors.

Both files hold only tensors, numbers, strings, lists and dicts, so torch.load(weights_only=True)
reads them. Keys: "format" (CHECKPOINT_FORMAT or POLICY_FORMAT), "version" (FORMAT_VERSION), then
the payload. A file of another format or version, or one that cannot be read, raises
CheckpointError naming the file and the problem.
"""

from __future__ import annotations

import os
import tempfile

import torch

CHECKPOINT_FORMAT = "gail_footstep.checkpoint"
POLICY_FORMAT = "gail_footstep.policy"
FORMAT_VERSION = 1


class CheckpointError(RuntimeError):
    """A checkpoint or policy file that cannot be used."""


def save_atomic(obj: dict, path: str) -> str:
    """torch.save to a temporary file in the same folder, fsync, then os.replace: a kill leaves
    either the old file or the new one, never a torn one."""
    folder = os.path.dirname(os.path.abspath(path))
    os.makedirs(folder, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=".tmp_", suffix=".pt", dir=folder)
    try:
        with os.fdopen(fd, "wb") as f:
            torch.save(obj, f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return path


def _load(path: str, fmt: str) -> dict:
    try:
        obj = torch.load(path, map_location="cpu", weights_only=True)
    except FileNotFoundError:
        raise CheckpointError(f"{path}: no such file") from None
    except Exception as exc:
        raise CheckpointError(
            f"{path}: not a readable torch file ({type(exc).__name__}: {exc}); corrupt or truncated?"
        ) from None
    if not isinstance(obj, dict) or obj.get("format") != fmt:
        got = obj.get("format") if isinstance(obj, dict) else type(obj).__name__
        raise CheckpointError(f"{path}: expected format {fmt!r}, got {got!r}")
    if obj.get("version") != FORMAT_VERSION:
        raise CheckpointError(
            f"{path}: format version {obj.get('version')!r}, this code reads version {FORMAT_VERSION}; "
            "retrain or use the matching gail_footstep version"
        )
    return obj


def load_checkpoint(path: str) -> dict:
    """A training checkpoint (runner state) or CheckpointError."""
    return _load(path, CHECKPOINT_FORMAT)


def load_policy(path: str) -> dict:
    """A final policy file (RUN/policy.pt) or CheckpointError."""
    return _load(path, POLICY_FORMAT)
