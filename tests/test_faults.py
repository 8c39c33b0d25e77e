"""Fault tolerance with real processes: one writer per run and sweep folder, a dead sweep
worker costs only its own trial, SIGTERM / SIGINT stop `train` with a checkpoint and an exact
resume, a full disk is one line with the last good checkpoint kept."""

from __future__ import annotations

import csv
import errno
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import torch

from lsacpid import config
from lsacpid.storage.lock import LOCK_FILE, folder_lock
from lsacpid.training import episodes, runner, session

sys.path.insert(0, str(Path(__file__).parent))
from conftest import CLI_MAIN, PATIENCE_S, job_processes, start_paused  # noqa: E402
from test_runner import RUNS, contents, rows, run4, tiny_cfg, without_wall  # noqa: E402,F401 - run4: the uninterrupted run, tiny_cfg: a fixture
from test_sweep import TINY as SWEEP_TINY  # noqa: E402

CLI = [sys.executable, "-c", CLI_MAIN]


def wait_for(predicate, proc: subprocess.Popen | None = None, what: str = "") -> None:
    deadline = time.monotonic() + PATIENCE_S
    while not predicate():
        assert time.monotonic() < deadline, f"timed out waiting for {what}"
        assert proc is None or proc.poll() is None, f"process ended early waiting for {what}: " + (
            proc.stderr.read() if proc.stderr else "")
        time.sleep(0.05)


def n_rows(path: Path) -> int:
    return len(rows(path)) if path.is_file() else 0


def holder_pid(folder: Path) -> int | None:
    try:
        text = (folder / LOCK_FILE).read_text()
    except OSError:
        return None
    fields = dict(line.split(": ", 1) for line in text.splitlines() if ": " in line)
    return int(fields["pid"]) if "pid" in fields else None


def _default_sigint() -> None:
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def start_train(*args: str) -> subprocess.Popen:
    """``lsacpid train ARGS`` in a child process, with SIGINT's default disposition: a test suite
    started in the background by a non-interactive shell (``make test &``) has SIGINT ignored,
    its children inherit that, and train rightly leaves an ignored SIGINT ignored."""
    return subprocess.Popen([*CLI, "train", *args, "--no-progress"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, preexec_fn=_default_sigint)


# ---------------------------------------------------------------- locks


def test_lock_is_exclusive_reentrant_and_leaves_no_trace(tmp_path):
    folder = tmp_path / "new" / "run"
    with folder_lock(folder, "run folder"):
        assert holder_pid(folder) == os.getpid()
        with folder_lock(folder, "run folder"):  # the same process again: re-entrant
            pass
        assert (folder / LOCK_FILE).is_file()
        code = f"from lsacpid.storage.lock import folder_lock\nwith folder_lock({str(folder)!r}, 'run folder'): pass"
        other = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
        assert other.returncode != 0 and f"run folder {folder} is in use by pid {os.getpid()}" in other.stderr
    assert not (tmp_path / "new").exists()  # created for the lock, removed with it


def test_second_train_on_a_run_folder_is_refused_and_a_stale_lock_taken_over(tmp_path, run4, tiny_cfg):
    """Two `train --resume` on one run folder: the second is one line naming the holder, exit 2,
    nothing changed; after a kill -9 of the holder its lock is stale and the next one goes on."""
    run_dir = tmp_path / "run"
    runner.train(tiny_cfg("run.episodes=1"), run_dir, progress=False)
    first = start_train("--resume", str(run_dir), "run.episodes=4")
    try:
        wait_for(lambda: holder_pid(run_dir) == first.pid, first, "the first train to lock")
        first.send_signal(signal.SIGSTOP)  # hold it still, so that "nothing changed" is checkable
        before = contents(run_dir)
        second = subprocess.run([*CLI, "train", "--resume", str(run_dir), "run.episodes=4"],
                                capture_output=True, text=True, timeout=PATIENCE_S)
        assert second.returncode == 2, second.stderr
        lines = second.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith(f"error: run folder {run_dir} is in use by pid {first.pid} on host ")
        assert contents(run_dir) == before
        first.send_signal(signal.SIGKILL)
    finally:
        first.send_signal(signal.SIGCONT)
        first.kill()
        first.wait()
    assert holder_pid(run_dir) == first.pid  # the dead holder's record is still there: stale
    runner.train(tiny_cfg("run.episodes=4"), run_dir, resume=True, progress=False)  # takes the stale lock over
    assert not (run_dir / LOCK_FILE).exists()
    assert without_wall(rows(run_dir / "metrics.csv")) == without_wall(rows(run4 / "metrics.csv"))


def test_second_sweep_launcher_on_one_sweep_folder_is_refused(tmp_path):
    """The same sweep-lambda started twice: the second is one line naming the first, exit 2,
    and changes nothing; the first finishes every trial with no ERROR.txt anywhere."""
    args = [*CLI, "sweep-lambda", "algo.lam=0,1", *SWEEP_TINY, "--seeds", "1", "--workers", "2",
            "--root", str(tmp_path), "--name", "same"]
    sweep_dir = tmp_path / "same"
    first = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        wait_for(lambda: holder_pid(sweep_dir) == first.pid, first, "the first sweep to lock")
        trial_dirs = [sweep_dir / "algo.lam=0__seed=0", sweep_dir / "algo.lam=1__seed=0"]
        wait_for(lambda: all(n_rows(d / "metrics.csv") for d in trial_dirs), first, "both trials to train")
        stopped = [first.pid, *job_processes(first.pid)]
        for pid in stopped:
            os.kill(pid, signal.SIGSTOP)
        before = contents(sweep_dir)
        second = subprocess.run(args, capture_output=True, text=True, timeout=PATIENCE_S)
        assert contents(sweep_dir) == before
        for pid in stopped:
            os.kill(pid, signal.SIGCONT)
        assert second.returncode == 2, second.stdout + second.stderr
        lines = second.stderr.strip().splitlines()
        assert len(lines) == 1 and f"sweep folder {sweep_dir} is in use by pid {first.pid}" in lines[0]
        out, err = first.communicate(timeout=PATIENCE_S)
    finally:
        first.kill()
    assert first.returncode == 0, out + err
    trials = {r["trial_id"]: r for r in _csv(sweep_dir / "trials.csv")}
    assert [r["status"] for r in trials.values()] == ["done", "done"]
    assert not list(sweep_dir.rglob("ERROR.txt")) and not (sweep_dir / LOCK_FILE).exists()


def _csv(path: Path) -> list[dict]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


# ---------------------------------------------------------------- a dead sweep worker


def test_a_killed_worker_costs_only_its_own_trial(tmp_path):
    """Three trials on three workers, --retries 1: one worker killed once (kill -9, as the
    out-of-memory killer does) is started again from its last checkpoint (its rows up to then,
    wall_s included, are kept) and finishes; one killed twice fails with its retry spent; the
    third is untouched. trials.csv records the attempts."""
    overrides = [o for o in SWEEP_TINY if not o.startswith("run.episodes")] + ["run.episodes=12", "env.max_steps=60"]
    sweep_dir = tmp_path / "kill"
    args = [*CLI, "sweep-lambda", "algo.lam=0,1,2", *overrides, "--seeds", "1", "--workers", "3",
            "--retries", "1", "--root", str(tmp_path), "--name", "kill"]
    once, twice, other = (sweep_dir / f"algo.lam={lam}__seed=0" for lam in (1, 2, 0))
    driver = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        first = {}
        for d in (once, twice):  # each worker is paused once it has trained 2 episodes, so that
            # a fast trial cannot finish before the slower one gets there (a race on a loaded CI)
            wait_for(lambda d=d: n_rows(d / "metrics.csv") >= 2 and holder_pid(d), driver, f"{d.name} to train")
            first[d] = holder_pid(d)
            os.kill(first[d], signal.SIGSTOP)
        assert set(first.values()) <= set(job_processes(driver.pid))
        for pid in first.values():
            os.kill(pid, signal.SIGKILL)
        kept = rows(once / "metrics.csv")
        wait_for(lambda: holder_pid(twice) not in (None, first[twice]), driver, "the retry of the second victim")
        os.kill(holder_pid(twice), signal.SIGKILL)
        out, err = driver.communicate(timeout=PATIENCE_S)
    finally:
        driver.kill()
    assert driver.returncode == 1, out + err
    trials = {r["trial_id"]: r for r in _csv(sweep_dir / "trials.csv")}
    assert (trials[other.name]["status"], trials[other.name]["attempts"]) == ("done", "1")
    assert (trials[once.name]["status"], trials[once.name]["attempts"]) == ("done", "2")
    assert (trials[twice.name]["status"], trials[twice.name]["attempts"]) == ("failed", "2")
    for victim in (once, twice):
        assert f"retrying {victim.name}: worker process died (killed by SIGKILL" in err
    assert (twice / "ERROR.txt").read_text().startswith("worker process died (killed by SIGKILL")
    final = rows(once / "metrics.csv")
    assert [int(r["episode"]) for r in final] == list(range(1, 13))
    checkpointed = len(kept) - 1  # the row after the last checkpoint may be redone
    assert final[:checkpointed] == kept[:checkpointed]


# ---------------------------------------------------------------- SIGTERM / SIGINT


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_a_signal_stops_train_with_a_checkpoint_and_resume_is_exact(tmp_path, run4, sig, tiny):
    """A real `lsacpid train` process gets SIGTERM (a scheduler's preemption) or SIGINT
    (Ctrl-C) mid-run: one line, exit 128 + signal, a checkpoint at the episode it stopped at;
    the resumed run's metrics and evaluations equal an uninterrupted run's (but wall_s)."""
    run_dir = tmp_path / "stopped"
    # checkpoint_every=100: only the stop (and the budget's end) writes one. The child stops
    # itself after row 1; the signal waits for it to go on (SIGCONT), so it lands in episode 2
    # however fast episodes are.
    train = ["train", *tiny, *RUNS, "run.episodes=4", "run.checkpoint_every=100", f"run.out_dir={tmp_path}",
             "run.name=stopped", "--no-progress"]
    proc = start_paused(CLI_MAIN, rows=1, args=train, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    proc.send_signal(sig)
    proc.send_signal(signal.SIGCONT)
    _, err = proc.communicate(timeout=PATIENCE_S)
    assert proc.returncode == 128 + sig, err
    episode = n_rows(run_dir / "metrics.csv")
    assert 1 <= episode <= 2, "stopped too late: nothing tested"
    assert err.strip().splitlines()[-1] == (f"stopped at episode {episode}, checkpoint written; "
                                            f"continue with `lsacpid train --resume {run_dir}`")
    state = torch.load(run_dir / "checkpoints" / "latest.pt", weights_only=True)
    assert state["episode"] == episode
    runner.train(config.load_run_config(run_dir), run_dir, resume=True, progress=False)
    assert without_wall(rows(run_dir / "metrics.csv")) == without_wall(rows(run4 / "metrics.csv"))
    assert rows(run_dir / "eval.csv") == rows(run4 / "eval.csv")


def test_a_stop_at_an_evaluation_episode_postpones_it_to_the_resume(tmp_path, run4, monkeypatch, tiny_cfg):
    """SIGTERM during episode 2, after which an evaluation is due (run.eval_every=2): the stop
    does not wait for it; the resume runs it first, and eval.csv equals the uninterrupted one."""
    original = episodes.run_episode
    calls = []

    def episode_with_sigterm(env, agent, seed, *, learn):
        calls.append(learn)
        if learn and calls.count(True) == 2:
            os.kill(os.getpid(), signal.SIGTERM)  # handled by train: episode 2 still ends
        return original(env, agent, seed, learn=learn)

    run_dir = tmp_path / "stop2"
    handler = signal.getsignal(signal.SIGTERM)  # SIG_DFL, or the test runner's own (pytest-xdist's workers)
    monkeypatch.setattr(runner, "run_episode", episode_with_sigterm)
    with pytest.raises(session.TrainingStopped) as stop:
        runner.train(tiny_cfg("run.episodes=4", "run.checkpoint_every=100"), run_dir, progress=False)
    assert (stop.value.signum, stop.value.episode) == (signal.SIGTERM, 2)
    assert calls == [True, True]  # no evaluation after the stop request
    assert signal.getsignal(signal.SIGTERM) is handler  # handlers put back
    assert n_rows(run_dir / "eval.csv") == 0
    assert torch.load(run_dir / "checkpoints" / "latest.pt", weights_only=True)["eval_pending"] is True
    monkeypatch.setattr(runner, "run_episode", original)
    runner.train(tiny_cfg("run.episodes=4", "run.checkpoint_every=100"), run_dir, resume=True, progress=False)
    assert without_wall(rows(run_dir / "metrics.csv")) == without_wall(rows(run4 / "metrics.csv"))
    assert rows(run_dir / "eval.csv") == rows(run4 / "eval.csv")


# ---------------------------------------------------------------- a full disk


def _valid_files(run_dir: Path) -> None:
    """No temporary file left, every CSV row whole, the checkpoint readable."""
    assert not [p for p in run_dir.rglob(".*.tmp")]
    for name in ("metrics.csv", "eval.csv"):
        text = (run_dir / name).read_text()
        assert text.endswith("\n") and all(None not in r.values() for r in rows(run_dir / name))


def test_a_failed_checkpoint_write_is_one_line_and_keeps_the_last_good_one(tmp_path, run4, monkeypatch, tiny_cfg):
    """ENOSPC from a patched writer while episode 3's checkpoint is written (torch.save reports
    it as a RuntimeError raised while handling the OSError, as a full tmpfs makes it do)."""
    from lsacpid.storage import checkpoint as ckpt_module

    real_save, saves = torch.save, []

    def save_until_full(obj, f, *args, **kwargs):
        saves.append(obj.get("episode"))
        if obj.get("episode") == 3:
            f.write(b"partial bytes")
            try:
                raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
            except OSError:
                raise RuntimeError("[enforce fail at inline_container.cc] unexpected pos") from None
        return real_save(obj, f, *args, **kwargs)

    monkeypatch.setattr(ckpt_module.torch, "save", save_until_full)
    run_dir = tmp_path / "full"
    with pytest.raises(session.TrainingWriteError) as err:
        runner.train(tiny_cfg("run.episodes=4", "run.eval_every=0"), run_dir, progress=False)
    latest = run_dir / "checkpoints" / "latest.pt"
    assert str(err.value) == (f"cannot write {latest}: No space left on device; the last good checkpoint is "
                              f"{latest} (episode 2); continue with `lsacpid train --resume {run_dir}` once it "
                              "can be written")
    monkeypatch.setattr(ckpt_module.torch, "save", real_save)
    assert torch.load(latest, weights_only=True)["episode"] == 2
    _valid_files(run_dir)


def _unshare_tmpfs_refused() -> str:
    """Why ``unshare -rm`` cannot mount a small tmpfs here ("" if it can)."""
    if not sys.platform.startswith("linux") or shutil.which("unshare") is None:
        return "no unshare (util-linux) on this system"
    probe = subprocess.run(["unshare", "-rm", "sh", "-c", "mount -t tmpfs -o size=64k tmpfs /tmp"],
                           capture_output=True, text=True, timeout=60, check=False)
    return "" if probe.returncode == 0 else f"exit {probe.returncode}: {probe.stderr.strip()}"


_UNSHARE_REFUSED = _unshare_tmpfs_refused()


@pytest.mark.skipif(bool(_UNSHARE_REFUSED), reason=f"needs unshare -rm to mount a small tmpfs, refused here ({_UNSHARE_REFUSED})")
def test_a_full_disk_is_one_line_and_a_resume_on_a_larger_one_is_exact(tmp_path, run4, tiny):
    """`lsacpid train` into a tiny tmpfs (a user and mount namespace of its own): one line
    naming the file and the cause, exit 1, the last good checkpoint kept; the folder copied to
    a larger disk resumes to the uninterrupted run's metrics."""
    mnt, saved = tmp_path / "mnt", tmp_path / "saved"
    mnt.mkdir()
    # two checkpoints of these runs fit in 160 KiB, the buffer then grows past it
    train = " ".join([*CLI[:2], repr(CLI[2]), "train", *tiny, *RUNS, "run.episodes=4", f"run.out_dir={mnt}",
                      "run.name=full", "--no-progress"])
    resume = " ".join([*CLI[:2], repr(CLI[2]), "train", "--resume", f"{mnt}/full", "--no-progress"])
    ro = tmp_path / "read_only"  # then the same disk read-only: the resume cannot even lock
    script = (f"mount -t tmpfs -o size=160k tmpfs {mnt} && {train}; rc=$?; cp -a {mnt}/full {saved}; "
              f"mount -o remount,ro {mnt} && {resume} 2> {ro}.err; echo $? > {ro}.rc; exit $rc")
    done = subprocess.run(["unshare", "-rm", "sh", "-c", script], capture_output=True, text=True, timeout=PATIENCE_S)
    assert done.returncode == 1, done.stdout + done.stderr
    assert Path(f"{ro}.rc").read_text().strip() == "1"
    assert Path(f"{ro}.err").read_text() == (f"error: cannot write {mnt}/full/.lock: Read-only file system; the "
                                             f"last good checkpoint is {mnt}/full/checkpoints/latest.pt; continue "
                                             f"with `lsacpid train --resume {mnt}/full` once it can be written\n")
    line = done.stderr.strip()
    assert "\n" not in line and line.startswith(f"error: cannot write {mnt}/full/") and \
        ": No space left on device; " in line, line
    episodes = n_rows(saved / "metrics.csv")
    assert episodes < 4, "the disk never filled: nothing tested"
    if "the last good checkpoint is" in line:
        good = torch.load(saved / "checkpoints" / "latest.pt", weights_only=True)["episode"]
        assert f"checkpoints/latest.pt (episode {good})" in line and good <= episodes
    _valid_files(saved)
    target = tmp_path / "full"
    saved.rename(target)
    runner.train(config.load_run_config(target), target, resume=True, progress=False)
    assert without_wall(rows(target / "metrics.csv")) == without_wall(rows(run4 / "metrics.csv"))


def test_a_disk_fault_outside_train_is_one_line_and_exit_1(tmp_path, monkeypatch):
    """The sweep driver's own tables on a full disk: one line naming the file, exit 1 (a fault
    of the machine, not of the input: that stays exit 2)."""
    from typer.testing import CliRunner

    from lsacpid.cli import app
    from lsacpid.experiments import sweep

    def full(sweep_dir, results):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(sweep_dir / "trials.csv"))

    monkeypatch.setattr(sweep, "write_tables", full)
    args = ["sweep-lambda", "algo.lam=0", *SWEEP_TINY, "--seeds", "1", "--root", str(tmp_path),
            "--name", "full"]
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 1, result.output
    assert result.output.strip().splitlines()[-1] == f"error: {tmp_path / 'full' / 'trials.csv'}: No space left on device"


def test_resume_removes_the_temporary_files_a_kill_left(tmp_path, tiny_cfg):
    """A kill -9 in the middle of an atomic write leaves its hidden temporary file (as large as
    a checkpoint); the next train in the folder, holding its lock, removes them."""
    run_dir = tmp_path / "run"
    runner.train(tiny_cfg("run.episodes=1"), run_dir, progress=False)
    left = [run_dir / "checkpoints" / ".latest.pt.k9x2ab.tmp", run_dir / ".metrics.csv.q1w2e3.tmp"]
    for p in left:
        p.write_bytes(b"torn")
    runner.train(tiny_cfg("run.episodes=2"), run_dir, resume=True, progress=False)
    assert not any(p.exists() for p in left)
    assert n_rows(run_dir / "metrics.csv") == 2


def test_a_worker_dead_after_its_done_marker_is_a_finished_trial(tmp_path):
    """A worker killed between writing DONE.json and replying finished its trial: the driver
    takes the marker's result and puts no ERROR.txt beside it (two markers in one folder)."""
    from lsacpid.experiments.sweep_trials import expand_trials, failed_result
    from lsacpid.storage import rundir

    trial = expand_trials(["algo.lam=0", *SWEEP_TINY], 1, tmp_path)[0]
    run_dir = Path(trial.run_dir)
    run_dir.mkdir()
    rundir.write_done(run_dir, {"trial_id": trial.trial_id, "status": "done"})
    assert failed_result(trial, "worker process died (killed by SIGKILL)", 1)["status"] == "done"
    assert not rundir.has_error(run_dir)
