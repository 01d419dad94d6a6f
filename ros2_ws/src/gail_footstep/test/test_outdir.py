"""commands.outdir: a command writes only into a new, empty or its own folder, and deletes only
what it wrote."""

import subprocess
import sys

import pytest

from gail_footstep.commands.outdir import MARKER, OutDirError, adopt_unmarked, claim, owner


def test_a_new_or_empty_folder_is_created_and_marked(tmp_path):
    out = claim(tmp_path / "a" / "b", "demo")
    assert out.is_dir() and owner(out) == "demo"
    (tmp_path / "empty").mkdir()
    assert owner(claim(tmp_path / "empty", "record")) == "record"


def test_a_foreign_folder_is_refused_and_left_as_it_was(tmp_path):
    (tmp_path / "notes.txt").write_text("mine")
    with pytest.raises(OutDirError, match=r"not empty and not an earlier `gail-footstep demo` output"):
        claim(tmp_path, "demo", replace=True)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["notes.txt"]
    # another command's folder is foreign too
    other = claim(tmp_path / "rec", "record")
    (other / "ep.json").write_text("{}")
    with pytest.raises(OutDirError):
        claim(other, "demo", replace=True)
    assert (other / "ep.json").exists()


def test_force_writes_into_a_foreign_folder_and_deletes_nothing(tmp_path):
    (tmp_path / "notes.txt").write_text("mine")
    out = claim(tmp_path, "demo", force=True, replace=True)
    assert (out / "notes.txt").read_text() == "mine" and owner(out) is None  # not marked: not ours


def test_replace_empties_only_the_commands_own_folder(tmp_path):
    out = claim(tmp_path / "demo", "demo")
    (out / "bag").mkdir()
    (out / "bag" / "x.mcap").write_bytes(b"1")
    (out / "climb.gif").write_bytes(b"2")
    again = claim(out, "demo", replace=True)
    assert sorted(p.name for p in again.iterdir()) == [MARKER]
    kept = claim(tmp_path / "keep", "record")
    (kept / "a").write_text("1")
    assert (claim(kept, "record") / "a").exists()  # without replace its own files stay


def test_demo_refuses_a_foreign_out_with_one_line_and_exit_2(tmp_path):
    (tmp_path / "thesis.tex").write_text("years of work")
    res = subprocess.run(
        [sys.executable, "-m", "gail_footstep.cli", "demo", "--out", str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert res.returncode == 2, res.stderr
    lines = [ln for ln in res.stderr.splitlines() if ln.strip() and not ln.startswith("pybullet build time")]
    assert len(lines) == 1 and lines[0].startswith(f"gail-footstep demo: --out {tmp_path}: not empty"), res.stderr
    assert (tmp_path / "thesis.tex").read_text() == "years of work"


def test_an_unmarked_folder_of_only_the_commands_files_is_adopted(tmp_path):
    old = tmp_path / "old_demo"
    (old / "bag").mkdir(parents=True)
    (old / "climb.gif").write_bytes(b"1")
    assert adopt_unmarked(old, "demo", ("bag", "climb.gif")) and owner(old) == "demo"
    mixed = tmp_path / "mixed"
    mixed.mkdir()
    (mixed / "climb.gif").write_bytes(b"1")
    (mixed / "notes.txt").write_text("mine")
    assert not adopt_unmarked(mixed, "demo", ("bag", "climb.gif")) and owner(mixed) is None


def test_an_old_train_run_folder_is_adopted_and_a_foreign_one_refused(tmp_path):
    from argparse import Namespace

    from gail_footstep.commands.outdir import claim_for

    run = tmp_path / "run"
    (run / "tb").mkdir(parents=True)
    for name in ("config.json", "checkpoint.pt", "policy.pt", "metrics.json"):
        (run / name).write_text("x")
    assert owner(claim_for(Namespace(out=str(run)), "train")) == "train"
    assert (run / "checkpoint.pt").exists()  # adopted, nothing removed (--resume continues it)
    (tmp_path / "notes.txt").write_text("mine")
    with pytest.raises(OutDirError, match="not an earlier `gail-footstep train` output"):
        claim_for(Namespace(out=str(tmp_path), force=False), "train")
