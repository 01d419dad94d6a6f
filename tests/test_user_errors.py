"""A user's mistake (a missing or corrupt file, a bad suite, world or policy) is one line on stderr
naming the thing and the problem, exit code 2, no traceback; `--debug` shows the traceback."""

from __future__ import annotations

import os
import subprocess

import pytest


def _run(args: list[str], cwd) -> subprocess.CompletedProcess:
    return subprocess.run(
        ["gail-footstep", *args], capture_output=True, text=True, timeout=180, cwd=cwd, env=os.environ.copy()
    )


def _lines(stderr: str) -> list[str]:
    return [ln for ln in stderr.splitlines() if ln.strip() and not ln.startswith("pybullet build time")]


CASES = [
    (["evaluate", "--suite", "smoke", "--policy", "{tmp}/nope.pt", "--json", "{tmp}/x.json"], "nope.pt"),
    (["evaluate", "--suite", "smoke", "--policy", "{tmp}/junk.pt", "--json", "{tmp}/x.json"], "junk.pt"),
    (["evaluate", "--suite", "nosuch", "--json", "{tmp}/x.json"], "suite 'nosuch' not found"),
    (["evaluate", "--suite", "smoke", "--worlds", "nowhere", "--json", "{tmp}/x.json"], "no world 'nowhere'"),
    (["evaluate", "--suite", "{tmp}/junk.pt", "--json", "{tmp}/x.json"], "must be a mapping"),
    (["record", "--suite", "nosuch", "--out", "{tmp}/rec"], "suite 'nosuch' not found"),
    (["record", "--suite", "smoke", "--worlds", "nowhere", "--out", "{tmp}/rec"], "no world 'nowhere'"),
    (["record", "--suite", "smoke", "--out", "{tmp}/foreign"], "not an earlier `gail-footstep record` output"),
    (["record", "--suite", "smoke", "--out", "{tmp}/recorded"], "manifest.json exists"),
    (["dataset", "--bags", "{tmp}/nobags", "--out", "{tmp}/d.npz"], "nobags: does not exist"),
    (["demo", "--out", "{tmp}/foreign"], "not empty and not an earlier `gail-footstep demo` output"),
    (["train", "--bags", "{tmp}/junk.pt", "--out", "{tmp}/foreign"], "not an earlier `gail-footstep train` output"),
    (["results", "--out", "{tmp}/foreign"], "not an earlier `gail-footstep results` output"),
    (["dagger", "--bags", "{tmp}/junk.pt", "--out", "{tmp}/foreign"], "not an earlier `gail-footstep dagger` output"),
]


@pytest.mark.parametrize("args, needle", CASES, ids=[" ".join(c[0][:2]) + f" {i}" for i, c in enumerate(CASES)])
def test_a_bad_input_is_one_line_and_exit_2(tmp_path, args, needle):
    (tmp_path / "junk.pt").write_text("junk\n")
    (tmp_path / "foreign").mkdir()
    (tmp_path / "foreign" / "notes.txt").write_text("mine")
    (tmp_path / "recorded").mkdir()
    (tmp_path / "recorded" / "manifest.json").write_text("{}")
    res = _run([a.replace("{tmp}", str(tmp_path)) for a in args], tmp_path)
    lines = _lines(res.stderr)
    assert res.returncode == 2, res.stdout[-2000:] + res.stderr[-2000:]
    assert len(lines) == 1 and needle in lines[0] and "Traceback" not in res.stderr, res.stderr
    assert lines[0].startswith(f"gail-footstep {args[0]}"), lines[0]
    assert (tmp_path / "foreign" / "notes.txt").read_text() == "mine"  # nothing of the user's is touched


def test_debug_shows_the_traceback(tmp_path):
    res = _run(["evaluate", "--debug", "--suite", "smoke", "--policy", f"{tmp_path}/nope.pt", "--json", "x.json"],
               tmp_path)
    assert res.returncode != 0 and "Traceback" in res.stderr and "FileNotFoundError" in res.stderr
