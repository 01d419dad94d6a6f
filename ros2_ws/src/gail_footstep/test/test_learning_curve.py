"""`gail-footstep learning-curve`: the nested draws of whole episodes and its refusals."""

import argparse

import pytest

from gail_footstep.commands import learning_curve as lc


def test_draws_are_nested_and_each_holds_at_least_its_size():
    files = [f"ep{i}.npz" for i in range(10)]
    pairs = [30, 10, 25, 40, 5, 35, 20, 15, 30, 10]  # 220 in all
    sub = lc.draw(files, pairs, [50, 100, 200], seed=3)
    for n, chosen in sub.items():
        held = sum(pairs[files.index(f)] for f in chosen)
        assert held >= n
        # the last file taken was needed: without it the subset holds < n
        assert held - pairs[files.index(chosen[-1])] < n
    assert sub[50] == sub[100][:len(sub[50])] and sub[100] == sub[200][:len(sub[100])]
    assert lc.draw(files, pairs, [50, 100, 200], seed=3) == sub  # same seed, same draw
    assert lc.draw(files, pairs, [200], seed=4)[200] != sub[200]


def test_a_folder_that_is_not_a_collect_folder_is_refused(tmp_path):
    (tmp_path / "episodes").mkdir()
    with pytest.raises(SystemExit, match="not a `gail-footstep collect` folder"):
        lc.episode_files([str(tmp_path)])


def test_sizes_beyond_the_data_are_refused(tmp_path, capsys):
    import numpy as np

    d = tmp_path / "c"
    (d / "episodes").mkdir(parents=True)
    (d / "collect.json").write_text("{}")
    np.savez(d / "episodes" / "a.npz", action=np.zeros((12, 8)))
    args = argparse.Namespace(bags=[str(d)], out=str(tmp_path / "out"), sizes=[500], suite="worlds/val.yaml",
                              algo="bc", episodes=1, jobs=1, seed=0, train_args="", figure=None, via="fast")
    assert lc.run(args) == 2
    assert "--sizes 500 > the 12 pairs" in capsys.readouterr().err
