"""lsacpid.storage.archive: a study's finished results saved without training state and restored
into a fresh folder, where the sweep skips every finished trial and the tests read back."""

import shutil

import pytest
from typer.testing import CliRunner

from lsacpid.cli import app
from lsacpid.experiments.sweep import run_sweep
from lsacpid.storage import archive, rundir
from lsacpid.storage.lock import LOCK_FILE
from test_sweep import TINY

#: TINY with an evaluation, so that each trial has the best.pt its tests load.
EVALUATED = [o for o in TINY if not o.startswith("run.eval_every")] + ["run.eval_every=1", "run.eval_episodes=1"]


def _files(top):
    return {p.relative_to(top).as_posix() for p in top.rglob("*") if p.is_file()}


def test_a_saved_study_restores_into_a_fresh_folder_where_nothing_is_trained_again(tmp_path):
    study = tmp_path / "paper"
    run_sweep(["algo.lam=0,1", *EVALUATED], seeds=1, sweep_dir=study / "lam", workers=1)
    trial = study / "lam" / "algo.lam=1__seed=0"
    tested = CliRunner().invoke(app, ["test", str(trial), "--episodes", "1"])
    assert tested.exit_code == 0, tested.output
    # what a session cut off leaves: a trial mid-training, a lock
    unfinished = study / "lam" / "algo.lam=0__seed=0"
    (unfinished / rundir.DONE_FILE).unlink()
    (study / "lam" / LOCK_FILE).write_text("pid\n")

    assert archive.main(["save", str(study), str(tmp_path / "archive")]) == 0
    saved = _files(tmp_path / "archive")
    assert "lam/algo.lam=1__seed=0/checkpoints/best.pt" in saved
    assert "lam/algo.lam=1__seed=0/checkpoints/latest.pt" not in saved  # the replay buffer
    assert not any(f.startswith("lam/algo.lam=0__seed=0/") for f in saved)  # could not resume
    assert "lam/.lock" not in saved and "lam/sweep.yaml" in saved
    assert any(f.startswith("lam/algo.lam=1__seed=0/test_") for f in saved)
    assert archive.save(study, tmp_path / "archive") == (0, len(saved))  # a second save copies nothing

    fresh = tmp_path / "fresh"
    assert archive.restore(tmp_path / "archive", fresh) == (len(saved), 0)
    again = run_sweep(["algo.lam=0,1", *EVALUATED], seeds=1, sweep_dir=fresh / "lam", workers=1)
    assert again.skipped == ["algo.lam=1__seed=0"] and again.ran == ["algo.lam=0__seed=0"]
    retest = CliRunner().invoke(app, ["test", str(fresh / "lam" / "algo.lam=1__seed=0"), "--episodes", "1"])
    assert retest.exit_code == 0 and "cached" in retest.output, retest.output


def test_save_mirrors_rewritten_files_and_restore_never_changes_a_study_file(tmp_path, capsys):
    study, store = tmp_path / "study", tmp_path / "archive"
    (study / "runs").mkdir(parents=True)
    (study / "trials.csv").write_text("a\n")
    (study / "runs" / rundir.CONFIG_FILE).write_text("seed: 0\n")  # a run of its own, no best.pt
    (study / "runs" / rundir.CHECKPOINT_DIR).mkdir()
    rundir.latest_checkpoint(study / "runs").write_bytes(b"state")
    assert archive.save(study, store) == (3, 0)  # latest.pt kept: it is what its tests load
    (study / "trials.csv").write_text("a\nb\n")
    assert archive.save(study, store) == (1, 2)
    assert (store / "trials.csv").read_text() == "a\nb\n"

    target = tmp_path / "target"
    target.mkdir()
    (target / "trials.csv").write_text("other\n")
    assert archive.main(["restore", str(store), str(target)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and "trials.csv exists with other contents" in err and err.count("\n") == 1
    assert _files(target) == {"trials.csv"} and (target / "trials.csv").read_text() == "other\n"
    shutil.rmtree(target)
    assert archive.restore(store, target) == (3, 0)


@pytest.mark.parametrize("action", ["save", "restore"])
def test_a_missing_source_is_one_line_and_exit_2(tmp_path, capsys, action):
    assert archive.main([action, str(tmp_path / "nothing"), str(tmp_path / "out")]) == 2
    assert capsys.readouterr().err.count("\n") == 1 and not (tmp_path / "out").exists()
