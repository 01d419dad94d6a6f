"""Output folders the commands own: a command writes only into a folder that is new, empty, or
its own earlier output, and deletes nothing it did not write.

A folder a command made holds MARKER, a small JSON file naming the command. A non-empty folder
without it (a user's home, the repository, another tool's output) is refused with one line, unless
the user passes --force, and then nothing in it is deleted.
"""

from __future__ import annotations

import fnmatch
import json
import shutil
from pathlib import Path

MARKER = ".gail-footstep-output"


class OutDirError(RuntimeError):
    """A folder a command must not write into; the message is the one line to show."""


def owner(path: Path) -> str | None:
    """The command that made `path` (its MARKER), or None."""
    try:
        return str(json.loads((Path(path) / MARKER).read_text())["command"])
    except (OSError, ValueError, KeyError, TypeError):
        return None


def claim(path: str | Path, command: str, force: bool = False, replace: bool = False) -> Path:
    """Make `path` this command's output folder and return it.

    - missing or empty: created, marked;
    - marked by `command`: kept; with replace=True its contents are removed first (they are this
      command's own earlier output);
    - anything else: OutDirError, unless force (then it is written into and nothing is removed).
    """
    out = Path(path)
    if out.exists() and not out.is_dir():
        raise OutDirError(f"--out {out}: exists and is not a folder")
    mine = owner(out) == command
    if out.is_dir() and any(out.iterdir()) and not mine and not force:
        raise OutDirError(
            f"--out {out}: not empty and not an earlier `gail-footstep {command}` output (no {MARKER}); "
            "pick a new folder or pass --force (nothing is deleted)"
        )
    if mine and replace:  # the marker goes too and is written again below
        for child in out.iterdir():
            if child.is_dir() and not child.is_symlink():
                shutil.rmtree(child)
            else:
                child.unlink()
    out.mkdir(parents=True, exist_ok=True)
    if owner(out) is None and not any(p.name != MARKER for p in out.iterdir()):
        (out / MARKER).write_text(json.dumps({"command": command}) + "\n")
    return out


def adopt_unmarked(path: str | Path, command: str, names: tuple[str, ...]) -> bool:
    """Mark a folder as `command`'s when it holds nothing but the files that command writes
    (`names`, fnmatch patterns): its output from before the marker existed. True when it was
    marked here."""
    out = Path(path)
    if not out.is_dir() or owner(out) is not None:
        return False
    present = {p.name for p in out.iterdir()}
    if not present or not all(any(fnmatch.fnmatchcase(n, pat) for pat in names) for n in present):
        return False
    (out / MARKER).write_text(json.dumps({"command": command}) + "\n")
    return True


OUTPUTS = {
    "demo": ("bag", "logs", "evaluation.json", "footsteps.png", "elevation_map.png", "climb.gif"),
    "train": ("config.json", "checkpoint.pt", "policy.pt", "metrics.json", "tb", "dataset*.npz", "*.tmp*"),
    "results": ("*.json", "*.log", "*.png", "*.md", "*.npz", "heldout*"),
    "record": ("logs", "manifest.json.tmp"),
    "teach": ("logs", "manifest.json.tmp"),
    "dagger": ("round[0-9]*", "dagger.npz", "dagger.json", "policy.pt", "dataset*.npz"),
}
"""What each command writes into its --out, for adopting its output from before the marker."""


def add_force_argument(parser) -> None:
    """--force: write into a non-empty --out that is not this command's (nothing is deleted)."""
    parser.add_argument(
        "--force", action="store_true", help="write into a non-empty --out that is not this command's (deletes nothing)"
    )


def claim_for(args, command: str, replace: bool = False) -> Path:
    """claim(args.out, command, replace=replace) after adopting the command's unmarked earlier
    output; the OutDirError is the CLI's one line."""
    adopt_unmarked(args.out, command, OUTPUTS[command])
    return claim(args.out, command, force=getattr(args, "force", False), replace=replace)
