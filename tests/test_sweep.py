"""Tests of lsacpid.experiments.sweep (and sweep_trials, sweep_tables, sweep_ray): override expansion, aggregation, and real 2 x 2 sweeps of tiny
training runs (complete, rerun skips, a failing trial does not stop the others), then plotting
the real runs' output."""

import contextlib
import csv
import json
import math
import shutil
import socket
import sys
import threading
import time
from pathlib import Path
from types import SimpleNamespace

import pytest
from typer.testing import CliRunner

from lsacpid.cli import app
from lsacpid.errors import ConfigError, LsacpidError
from lsacpid.experiments import sweep_ray
from lsacpid.experiments.plots import plot_paths
from lsacpid.experiments.sweep import run_sweep
from lsacpid.experiments.sweep_ray import check_ray_address, ray_host_port
from lsacpid.experiments.sweep_tables import aggregate
from lsacpid.experiments.sweep_trials import (
    default_sweep_name,
    expand_trials,
    parse_overrides,
    recorded_overrides,
    resolved_overrides,
)
from lsacpid.storage.rundir import AGGREGATE_CSV, DONE_FILE, ERROR_FILE, TRIALS_CSV, read_sweep_file

# A tiny, fast training run on the short test path: small network, few episodes.
TINY = [
    f"path={Path(__file__).parent / 'fixtures' / 'short_path.yaml'}",
    "run.episodes=2",
    "run.eval_every=0",
    "run.checkpoint_every=1",
    "algo.hidden=16",
    "algo.batch_size=16",
    "algo.buffer_size=2000",
    "algo.warmup_steps=20",
]


def read_csv(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


# ---------------------------------------------------------------- expansion (no training)


def test_parse_overrides_splits_fixed_and_swept():
    fixed, swept = parse_overrides(["algo.lam=0,0.35,1", "run.episodes=3", "x=range(1,4)", "algo=choice(sac,lsac)"])
    assert fixed == ["run.episodes=3"]
    assert swept == [("algo.lam", ["0", "0.35", "1"]), ("x", ["1", "2", "3"]), ("algo", ["sac", "lsac"])]


@pytest.mark.parametrize(
    "overrides, match",
    [
        (["seed=1,2"], "--seeds"),
        (["algo.lam=0", "algo.lam=1"], "twice"),
        (["algo.lam=interval(0,1)"], "enumerated"),
        (["algo.lam=(0"], "bad override"),
    ],
)
def test_parse_overrides_rejects(overrides, match):
    with pytest.raises(ConfigError, match=match):
        parse_overrides(overrides)


def test_expand_trials_is_configs_times_seeds(tmp_path):
    trials = expand_trials(["algo.lam=0,1", "run.episodes=3"], seeds=2, sweep_dir=tmp_path)
    assert [t.trial_id for t in trials] == [
        "algo.lam=0__seed=0", "algo.lam=0__seed=1", "algo.lam=1__seed=0", "algo.lam=1__seed=1",
    ]
    assert trials[3].overrides == ("run.episodes=3", "algo.lam=1", "seed=1")
    assert trials[3].run_dir == str(tmp_path.resolve() / "algo.lam=1__seed=1")
    with pytest.raises(ConfigError, match="seeds"):
        expand_trials([], seeds=0, sweep_dir=tmp_path)


def test_expand_trials_makes_path_and_centre_files_absolute(tmp_path, monkeypatch):
    (tmp_path / "mine.yaml").write_text("x: 1\n")
    (tmp_path / "gains.yaml").write_text("path2: {}\n")
    monkeypatch.chdir(tmp_path)
    centre = expand_trials(["control.centre=gains.yaml"], seeds=1, sweep_dir="s")  # a baseline --save file
    assert centre[0].overrides[0] == f"control.centre={tmp_path.resolve() / 'gains.yaml'}"
    fixed = expand_trials(["path=mine.yaml", "algo.lam=0,1"], seeds=1, sweep_dir="s", config_dir=".")
    assert fixed[0].overrides[0] == f"path={tmp_path.resolve() / 'mine.yaml'}"
    assert fixed[0].config_dir == str(tmp_path.resolve())
    swept = expand_trials(["path=mine.yaml,path2"], seeds=1, sweep_dir="s")
    assert [t.trial_id for t in swept] == ["path=mine.yaml__seed=0", "path=path2__seed=0"]
    assert swept[0].overrides[0] == f"path={tmp_path.resolve() / 'mine.yaml'}" and swept[1].overrides[0] == "path=path2"


def test_sweep_file_records_a_file_in_the_study_relative(tmp_path):
    """A file inside the study folder (the sweep folder's parent) is recorded relative to the
    sweep folder, one outside it absolute; a recorded relative file resolves against the sweep
    folder; other overrides pass unchanged."""
    study = tmp_path / "study"
    overrides = [f"control.centre={study / 'fixed_pid' / 'gains.yaml'}", f"path={tmp_path / 'track.yaml'}",
                 "path=path2", "algo.lam=1", "run.out_dir=x.yaml"]
    recorded = recorded_overrides(overrides, study / "residual")
    assert recorded == ["control.centre=../fixed_pid/gains.yaml", *overrides[1:]]
    assert resolved_overrides(recorded, study / "residual") == [o.replace(str(tmp_path), str(tmp_path.resolve()))
                                                               for o in overrides]


def test_a_study_moved_elsewhere_holds_the_same_sweep(tmp_path):
    """make paper's residual sweep recorded its centre file, inside the study, by its absolute
    path: the study restored into a checkout elsewhere stopped as "holds another sweep". Records
    now compare by the file they resolve to: the moved study continues (its finished trial is
    skipped), and an absolute record of the same file is the same sweep, rewritten relative."""
    study = tmp_path / "here" / "study"
    study.mkdir(parents=True)
    shutil.copy(TINY[0].split("=", 1)[1], study / "track.yaml")
    run_sweep([f"path={study / 'track.yaml'}", *TINY[1:]], seeds=1, sweep_dir=study / "s")
    assert read_sweep_file(study / "s")["seed=0"]["overrides"][0] == "path=../track.yaml"
    moved = tmp_path / "there" / "study"
    moved.parent.mkdir()
    shutil.move(study, moved)
    assert run_sweep([f"path={moved / 'track.yaml'}", *TINY[1:]], seeds=1, sweep_dir=moved / "s").skipped == ["seed=0"]
    sweep_file = moved / "s" / "sweep.yaml"
    sweep_file.write_text(sweep_file.read_text().replace("path=../track.yaml", f"path={moved / 'track.yaml'}"))
    assert run_sweep([f"path={moved / 'track.yaml'}", *TINY[1:]], seeds=1, sweep_dir=moved / "s").skipped == ["seed=0"]
    assert "path=../track.yaml" in sweep_file.read_text()


def test_default_sweep_name_is_stable():
    """Pinned: a rerun in another process (Python's hash() differs per process) or of another
    version finds the sweep folder of the same command."""
    assert default_sweep_name(["algo.lam=0,1"], 2) == "sweep-91ff97ff"
    assert default_sweep_name(["algo.lam=0,1"], 3) == "sweep-8454c69d"


def _result(lam, seed, conv, final, steps, status="done"):
    return {
        "trial_id": f"algo.lam={lam}__seed={seed}", "swept": {"algo.lam": lam, "seed": str(seed)},
        "status": status, "error": "" if status == "done" else "RuntimeError: boom", "lam": float(lam),
        "convergence_episode": conv, "final_success_rate": final, "steps_per_lap": steps,
    }


def test_aggregate_mean_ci_per_lambda_and_failures():
    results = [
        _result("0", 0, 100, 0.8, 300), _result("0", 1, 120, 0.9, 320), _result("0", 2, 110, 0.85, 310),
        _result("1", 0, 80, 0.9, 280), _result("1", 1, math.nan, 0.0, math.nan),
        _result("1", 2, math.nan, math.nan, math.nan, status="failed"),
    ]
    rows = {r["algo.lam"]: r for r in aggregate(results)}
    r0, r1 = rows["0"], rows["1"]
    assert (r0["n_trials"], r0["n_failed"], r0["n_converged"]) == (3, 0, 3)
    assert r0["convergence_episode_mean"] == pytest.approx(110.0)
    # t(0.975, 2) = 4.3027, sd = 10, n = 3
    assert r0["convergence_episode_ci_high"] - 110 == pytest.approx(4.3027 * 10 / math.sqrt(3), abs=1e-3)
    assert (r1["n_trials"], r1["n_failed"], r1["n_converged"]) == (3, 1, 1)
    assert r1["convergence_episode_mean"] == 80 and math.isnan(r1["convergence_episode_ci_low"])
    assert r1["final_success_rate_mean"] == pytest.approx(0.45)
    assert "RuntimeError: boom" in r1["errors"] and r0["errors"] == ""


def test_bad_sweep_input_fails_before_any_trial(tmp_path):
    result = CliRunner().invoke(
        app, ["sweep-lambda", "algo.lam=0,1", "algo.nonsense=3", "--seeds", "1", "--root", str(tmp_path), "--name", "bad"]
    )
    assert result.exit_code == 2
    assert result.output.strip().splitlines()[-1].startswith("error:")
    assert "nonsense" in result.output
    assert not (tmp_path / "bad").exists()


@pytest.mark.parametrize("name", ["../outside", "a/b", ".."])
def test_sweep_name_must_be_a_folder_name(tmp_path, name):
    """--name ../outside (or ..) wrote the sweep outside --root."""
    root = tmp_path / "root"
    result = CliRunner().invoke(app, ["sweep-lambda", *TINY, "--seeds", "1", "--root", str(root), "--name", name])
    assert result.exit_code == 2 and result.stderr.strip().startswith("error: --name must be a folder name")
    assert list(tmp_path.iterdir()) == []


# ---------------------------------------------------------------- real sweeps (tiny training)


def test_sweep_2x2_completes_rerun_skips_and_plots(tmp_path):
    sweep_dir = tmp_path / "lam"
    report = run_sweep(["algo.lam=0,1", *TINY], seeds=2, sweep_dir=sweep_dir, workers=2)
    assert [r["status"] for r in report.results] == ["done"] * 4, [r.get("error") for r in report.results]
    assert len(report.ran) == 4 and not report.skipped
    for r in report.results:
        run_dir = sweep_dir / r["trial_id"]
        assert json.loads((run_dir / DONE_FILE).read_text())["status"] == "done"
        assert (run_dir / "metrics.csv").is_file() and (run_dir / "config.yaml").is_file()
        assert r["episodes"] == 2 and r["updates"] > 0
    rows = read_csv(sweep_dir / AGGREGATE_CSV)
    assert [(r["algo.lam"], float(r["lam"]), r["n_trials"], r["n_failed"]) for r in rows] == [
        ("0", 0.0, "2", "0"), ("1", 1.0, "2", "0"),
    ]
    assert len(read_csv(sweep_dir / TRIALS_CSV)) == 4

    mtimes = {p: p.stat().st_mtime_ns for p in sweep_dir.rglob("metrics.csv")}
    again = run_sweep(["algo.lam=0,1", *TINY], seeds=2, sweep_dir=sweep_dir, workers=2)
    assert len(again.skipped) == 4 and not again.ran
    assert {p: p.stat().st_mtime_ns for p in sweep_dir.rglob("metrics.csv")} == mtimes
    assert read_csv(sweep_dir / AGGREGATE_CSV) == rows

    # a trial interrupted after its last checkpoint (no marker yet) is resumed, not restarted
    cut = sweep_dir / "algo.lam=1__seed=1"
    (cut / DONE_FILE).unlink()
    rows_before = read_csv(cut / "metrics.csv")
    resumed = run_sweep(["algo.lam=0,1", *TINY], seeds=2, sweep_dir=sweep_dir, workers=2)
    assert resumed.ran == [cut.name] and len(resumed.skipped) == 3
    assert (cut / DONE_FILE).is_file() and read_csv(cut / "metrics.csv") == rows_before

    # plot the real runs: one run, a comparison of two, and the sweep folder
    one = sweep_dir / "algo.lam=1__seed=0"
    written = plot_paths([one, sweep_dir / "algo.lam=0__seed=0", sweep_dir], out_dir=tmp_path / "figs")
    for stem in ("comparison", "lambda_sensitivity", "lambda_convergence"):
        assert (tmp_path / "figs" / f"{stem}.png").stat().st_size > 1000
    assert (tmp_path / "figs" / one.name / "success_rate.pdf") in written


def test_failing_trial_is_recorded_and_the_others_go_on(tmp_path):
    # A buffer this large passes config validation but cannot be allocated: a run-time failure.
    overrides = [o for o in TINY if not o.startswith("algo.buffer_size=")]
    overrides.append("algo.buffer_size=2000,100000000000000")
    result = CliRunner().invoke(
        app, ["sweep-lambda", *overrides, "--seeds", "1", "--workers", "2", "--root", str(tmp_path), "--name", "f"]
    )
    assert result.exit_code == 1, result.output
    sweep_dir = tmp_path / "f"
    trials = {r["trial_id"]: r for r in read_csv(sweep_dir / TRIALS_CSV)}
    ok, bad = trials["algo.buffer_size=2000__seed=0"], trials["algo.buffer_size=100000000000000__seed=0"]
    assert ok["status"] == "done" and ok["episodes"] == "2"
    assert bad["status"] == "failed" and bad["error"]
    assert (sweep_dir / bad["trial_id"] / ERROR_FILE).read_text().startswith(bad["error"])
    agg = {r["algo.buffer_size"]: r for r in read_csv(sweep_dir / AGGREGATE_CSV)}
    assert agg["100000000000000"]["n_failed"] == "1" and bad["error"] in agg["100000000000000"]["errors"]
    assert agg["2000"]["n_failed"] == "0"
    assert "1 failed" in result.output

    # a rerun skips the finished trial and retries the failed one, keeping the old attempt
    again = CliRunner().invoke(
        app, ["sweep-lambda", *overrides, "--seeds", "1", "--root", str(tmp_path), "--name", "f"]
    )
    assert again.exit_code == 1 and "skipping 1 finished" in again.output
    assert (sweep_dir / f"{bad['trial_id']}.failed-1" / ERROR_FILE).is_file()
    assert (sweep_dir / bad["trial_id"] / ERROR_FILE).is_file()


def test_ray_backend_without_ray_is_a_one_line_error(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)  # import ray -> ImportError
    result = CliRunner().invoke(
        app, ["sweep-lambda", "algo.lam=0,1", "--seeds", "1", "--backend", "ray", "--root", str(tmp_path)]
    )
    assert result.exit_code == 2
    assert result.output.strip().splitlines() == ['error: the ray backend needs Ray: pip install "lsacpid[ray]"']
    assert not any(tmp_path.iterdir())


@pytest.mark.parametrize("address", ["127.0.0.1:1", "ray://127.0.0.1:1"])
def test_unreachable_ray_address_fails_fast_with_one_line(tmp_path, monkeypatch, address):
    """Fast: the probe fails before ray.init (which would retry for minutes) is ever called. The
    wall-clock bound only catches a hang; it is far above what a loaded machine needs (~0.4 s)."""
    ray = pytest.importorskip("ray", reason="the ray extra is not installed (pip install -e .[ray])")
    monkeypatch.setattr(ray, "init", lambda *a, **k: pytest.fail("ray.init was called"))
    start = time.monotonic()
    result = CliRunner().invoke(app, ["sweep-lambda", "algo.lam=0,1", *TINY, "--seeds", "1", "--backend", "ray",
                                      "--address", address, "--root", str(tmp_path)])
    assert time.monotonic() - start < 120
    assert result.exit_code == 2, result.output
    assert result.output.strip().splitlines() == [
        f"error: cannot reach a Ray cluster at {address}: connection refused"]
    assert not any(tmp_path.iterdir())  # failed before any work


@pytest.mark.parametrize("existing", [False, True], ids=["new sweep", "existing sweep"])
def test_failed_ray_connection_writes_nothing(tmp_path, monkeypatch, existing):
    """--address auto with no Ray cluster running (ray.init's ConnectionError) wrote a new
    sweep's sweep.yaml, and in an existing sweep rewrote it and set failed trials aside, before
    the error."""
    def no_cluster(**kwargs):
        raise ConnectionError("Could not find any running Ray instance.")

    monkeypatch.delenv("RAY_ADDRESS", raising=False)
    monkeypatch.setitem(sys.modules, "ray", SimpleNamespace(init=no_cluster, shutdown=lambda: None))
    if existing:
        failed = tmp_path / "s" / "algo.lam=0__seed=0"
        failed.mkdir(parents=True)
        (failed / ERROR_FILE).write_text("RuntimeError: boom\n")
        (tmp_path / "s" / "sweep.yaml").write_text("trials: {}\n")
    before = {p: p.read_bytes() if p.is_file() else None for p in tmp_path.rglob("*")}
    result = CliRunner().invoke(app, ["sweep-lambda", "algo.lam=0,1", *TINY, "--seeds", "1", "--backend", "ray",
                                      "--address", "auto", "--root", str(tmp_path), "--name", "s"])
    assert result.exit_code == 2, result.output
    assert result.output.strip().splitlines() == [
        "error: cannot start/connect Ray at auto: Could not find any running Ray instance."]
    assert {p: p.read_bytes() if p.is_file() else None for p in tmp_path.rglob("*")} == before


@pytest.mark.parametrize("address, expected", [
    ("10.0.0.5:6379", ("10.0.0.5", 6379)),
    ("ray://head:10001", ("head", 10001)),
    ("ray://head", ("head", 10001)),  # Ray client's default port
    ("[::1]:6379", ("::1", 6379)),
    ("head", None),  # no port: left to Ray
])
def test_ray_address_host_port(address, expected):
    assert ray_host_port(address) == expected


def test_ray_address_with_a_bad_port_is_an_error():
    with pytest.raises(LsacpidError, match="bad Ray address 'head:abc'"):
        ray_host_port("head:abc")


@pytest.fixture
def tcp_server():
    """``serve(reply)``: a local TCP port whose connections get ``reply`` (None: silence)."""
    servers = []

    def serve(reply: bytes | None) -> int:
        server = socket.create_server(("127.0.0.1", 0))
        servers.append(server)

        def answer() -> None:
            with contextlib.suppress(OSError):
                conn, _ = server.accept()
                conn.recv(64)
                if reply is not None:
                    conn.sendall(reply)
                time.sleep(1.0)
                conn.close()
        threading.Thread(target=answer, daemon=True).start()
        return server.getsockname()[1]
    yield serve
    for server in servers:
        server.close()


def test_ray_address_is_checked_for_grpc(tcp_server, monkeypatch):
    """A port that answers but is not Ray's (here an HTTP/1 server, as Ray's dashboard is) made
    ray.init retry for many minutes; an HTTP/2 SETTINGS reply (gRPC, as Ray's GCS) passes. The
    servers that answer get a timeout no loaded machine reaches; the silent one a short one."""
    monkeypatch.setattr(sweep_ray, "RAY_CONNECT_TIMEOUT_S", 120.0)
    monkeypatch.delenv("RAY_USE_TLS", raising=False)
    check_ray_address(f"127.0.0.1:{tcp_server(bytes([0, 0, 24, 4, 0, 0, 0, 0, 0]))}")
    port = tcp_server(b"HTTP/1.1 400 Bad Request\r\n\r\n")
    with pytest.raises(LsacpidError, match=rf"at 127.0.0.1:{port}: the port answers but not as Ray does"):
        check_ray_address(f"127.0.0.1:{port}")
    monkeypatch.setattr(sweep_ray, "RAY_CONNECT_TIMEOUT_S", 0.5)
    port = tcp_server(None)
    with pytest.raises(LsacpidError, match=rf"at ray://127.0.0.1:{port}: no answer within 0.5 s"):
        check_ray_address(f"ray://127.0.0.1:{port}")


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="pidfds (the stop-with-driver watch) are Linux-only")
def test_local_workers_die_with_a_killed_driver(tmp_path):
    """kill -9 of the sweep driver takes its workers down too (they would go on writing the trial
    folders that a rerun resumes), and quietly: a worker stopped so ends at a checkpoint, with no
    traceback in the log for the outcome it can no longer send."""
    import signal
    import subprocess
    import time

    from conftest import job_processes

    def alive(pid: int) -> bool:
        try:
            return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
        except OSError:
            return False

    overrides = [o for o in TINY if not o.startswith("run.episodes")] + ["run.episodes=100000"]
    code = ("import sys; from lsacpid.experiments.sweep import run_sweep; "
            f"run_sweep(sys.argv[1:], 1, {str(tmp_path / 'sw')!r}, workers=1)")
    log = tmp_path / "stderr.log"
    with log.open("w") as err:  # the workers (forked by the driver's fork server) share it
        driver = subprocess.Popen([sys.executable, "-c", code, *overrides], stderr=err)
    try:
        deadline = time.monotonic() + 60
        while not (tmp_path / "sw").is_dir() or not list((tmp_path / "sw").glob("*/metrics.csv")):
            assert time.monotonic() < deadline and driver.poll() is None, "the trial never started"
            time.sleep(0.2)
        workers = job_processes(driver.pid)
        assert workers
        driver.send_signal(signal.SIGKILL)
        driver.wait()
        deadline = time.monotonic() + 20
        while any(alive(w) for w in workers) and time.monotonic() < deadline:
            time.sleep(0.2)
        assert not any(alive(w) for w in workers)
    finally:
        if driver.poll() is None:
            driver.kill()
    assert list((tmp_path / "sw").glob("*/checkpoints/latest.pt"))
    assert "Traceback" not in log.read_text(), log.read_text()


def test_a_sweep_folder_holds_one_grid(tmp_path):
    """--name tiny with algo.lam=0,2 after 0,1 ran λ = 2, skipped 0, and left aggregate.csv
    (0, 2) disagreeing with plot (0, 1, 2): another grid in an existing folder is now a one-line
    error, with nothing written; the same grid continues."""
    sweep_dir = tmp_path / "tiny"
    run_sweep(["algo.lam=0,1", *TINY], seeds=1, sweep_dir=sweep_dir)
    before = {p: p.read_bytes() for p in sweep_dir.rglob("*") if p.is_file()}
    for overrides, seeds in [(["algo.lam=0,2", *TINY], 1), (["algo.lam=0,1", *TINY], 2),
                             (["algo.lam=0,1", *TINY[:-1], "algo.warmup_steps=10"], 1)]:
        with pytest.raises(ConfigError, match=r"holds another sweep \(algo.lam=0,1 x seed=0; "):
            run_sweep(overrides, seeds=seeds, sweep_dir=sweep_dir)
    assert {p: p.read_bytes() for p in sweep_dir.rglob("*") if p.is_file()} == before
    result = CliRunner().invoke(app, ["sweep-lambda", "algo.lam=0,2", *TINY, "--seeds", "1", "--root", str(tmp_path),
                                      "--name", "tiny"])
    assert result.exit_code == 2 and result.stderr.startswith("error: ") and result.stderr.count("\n") == 1
    again = run_sweep(["algo.lam=0,1", *TINY], seeds=1, sweep_dir=sweep_dir)
    assert len(again.skipped) == 2
    lams = [r["algo.lam"] for r in read_csv(sweep_dir / AGGREGATE_CSV)]
    assert lams == ["0", "1"]


def test_sb3_trials_are_train_sb3_runs_and_continue_an_earlier_train_sb3_folder(tmp_path):
    """--trainer sb3: each trial is a run folder of SB3's SAC (train-sb3's marker and files), with
    the sweep's markers; sweep.yaml records the trainer, so our trainer on the same folder is
    another sweep (nothing written); a train-sb3 folder moved in under its trial id (an earlier
    make paper's sb3/seedN -> sb3/seed=N) is continued, not retrained."""
    from lsacpid.baselines.sb3_sac import train_sb3
    from lsacpid.config import compose
    from lsacpid.storage.rundir import is_sb3_run

    sweep_dir = tmp_path / "sb3"
    earlier = tmp_path / "earlier" / "seed1"
    train_sb3(compose(["algo.lam=1", *TINY, "seed=1"]), earlier, progress=False)
    before = (earlier / "metrics.csv").read_text()
    sweep_dir.mkdir()
    earlier.rename(sweep_dir / "seed=1")
    result = CliRunner().invoke(app, ["sweep-lambda", "algo.lam=1", *TINY, "--seeds", "2", "--trainer", "sb3",
                                      "--root", str(tmp_path), "--name", "sb3"])
    assert result.exit_code == 0, result.output
    rows = {r["trial_id"]: r for r in read_csv(sweep_dir / TRIALS_CSV)}
    assert set(rows) == {"seed=0", "seed=1"} and {r["status"] for r in rows.values()} == {"done"}
    assert all(is_sb3_run(sweep_dir / t) and (sweep_dir / t / DONE_FILE).is_file() for t in rows)
    assert (sweep_dir / "seed=1" / "metrics.csv").read_text() == before  # continued: nothing retrained
    assert rows["seed=0"]["episodes"] == rows["seed=1"]["episodes"] == "2"
    snapshot = {p: p.read_bytes() for p in sweep_dir.rglob("*") if p.is_file()}
    with pytest.raises(ConfigError, match=r"holds another sweep \(seed=0,1; .*trainer sb3\)"):
        run_sweep(["algo.lam=1", *TINY], seeds=2, sweep_dir=sweep_dir)
    assert {p: p.read_bytes() for p in sweep_dir.rglob("*") if p.is_file()} == snapshot
    assert default_sweep_name(["algo.lam=1"], 2, "sb3") != default_sweep_name(["algo.lam=1"], 2)


def test_a_node_with_other_code_is_named_in_one_line():
    mine = {"version": "0.1.0", "commit": "33fa0f5"}
    assert sweep_ray.version_mismatch(mine, "10.0.0.2", dict(mine, host="n2")) is None
    assert sweep_ray.version_mismatch(mine, "10.0.0.2", {"version": "0.1.0", "commit": "6322201-dirty"}) == (
        "node 10.0.0.2 runs lsacpid 0.1.0 at 6322201-dirty, the driver 0.1.0 at 33fa0f5: install the same code on "
        "every node")
    assert sweep_ray.version_mismatch(mine, "10.0.0.2", {"version": "0.2.0", "commit": ""}).startswith(
        "node 10.0.0.2 runs lsacpid 0.2.0 at no git commit, the driver")
    missing = sweep_ray.version_mismatch(mine, "10.0.0.3", {"error": "ModuleNotFoundError: No module named 'lsacpid'"})
    assert missing.startswith("node 10.0.0.3 cannot import lsacpid (ModuleNotFoundError") and "\n" not in missing


def test_local_backend_takes_no_address(tmp_path):
    result = CliRunner().invoke(app, ["sweep-lambda", "algo.lam=0,1", *TINY, "--seeds", "1", "--address", "auto",
                                      "--root", str(tmp_path)])
    assert result.exit_code == 2 and result.output.strip() == "error: --address is for --backend ray"
    assert not any(tmp_path.iterdir())


def test_the_study_plan_counts_jobs_and_projects_wall_time():
    from lsacpid.experiments import study_plan

    steps = study_plan.paper_steps(5, 3, 200, 400, 20, 10, 16, 10)
    assert sum(s.trainings for s in steps) == 71 and sum(s.tests for s in steps) == 1738
    lam, fixed, smooth, randomised, robust = steps[0], steps[1], steps[4], steps[5], steps[6]
    # the fixed PID: 3 samplers x 5 seeds on path 2, paths 1 and 3, 5 randomised; each at the learners'
    # env steps (200 episodes of 660) times a search step's measured CPU cost, and each search's test
    assert fixed.searches == fixed.tests == 22 and fixed.cpu_s == pytest.approx(
        22 * 200 * 660 * 916.6 / 418_743 + 22 * 20 * study_plan.TEST_S_PER_EPISODE)
    assert lam.cpu_s == pytest.approx(20 * 206 * 60 / 20)  # 20 trainings of the measured 10.3 CPU-min
    # the smooth-gains step: 10 CAPS trainings at 1.32 x that (CAPS's cost per update), 10 plain ones
    assert smooth.name == "smooth gains" and smooth.cpu_s == pytest.approx((10 * 1.32 + 10) * 206 * 60 / 20)
    # robustness: LSAC and SAC trained randomised at the λ-study rate, then 7 contenders x 5 seeds on
    # 16 conditions x 3 paths, one job each (its start and 10 test episodes)
    assert randomised.trainings == 10 and randomised.cpu_s == pytest.approx(10 * 206 * 60 / 20)
    assert robust.tests == 1680 and robust.cpu_s == pytest.approx(1680 * (0.04 + 10 * 20 * 60 / 700))
    assert lam.wall_s(2) == pytest.approx(lam.cpu_s / 2) and lam.wall_s(64) == pytest.approx(lam.cpu_s / 20)
    text = study_plan.plan_text(steps, [2, 64])
    assert text.splitlines()[-1].startswith("  total: 71 trainings, 22 searches, 1738 test jobs, 25.1 CPU-hours; "
                                            "wall 13.0 h on 2 workers")
    half = sum(s.wall_s(2) for s in steps[:1])
    line = study_plan.eta_line(steps, 2, 1, 2 * half, 0.0)  # twice as slow as planned
    left = 2 * sum(s.wall_s(2) for s in steps[1:])
    assert line.startswith("study: 1/12 steps done (λ study last) in ") and f"about {left / 3600:.1f} h left" in line
    assert study_plan.main(["--workers", "0"]) == 2 and study_plan.main(["--after", "13", "--since", "0"]) == 2
    assert study_plan.main(["--robust-grid", "nosuch"]) == 2


def test_the_study_plan_of_a_resumed_study_counts_what_is_finished_and_scales_only_by_what_ran(tmp_path, capsys):
    """A resumed make paper skips its finished jobs: the plan says what is left, and the ETA is
    scaled by the jobs run since the start alone (the skipped ones took no time)."""
    import os

    from lsacpid.experiments import study_plan

    steps, t0 = study_plan.paper_steps(5, 3, 200, 400, 20, 10, 16, 10), 1_000_000.0
    for k in range(20):  # the λ study: 18 trainings finished before this start, 2 since
        done = tmp_path / "lambda" / f"trial{k}" / "DONE.json"
        done.parent.mkdir(parents=True)
        done.write_text("{}")
        os.utime(done, (t0 - 10 if k < 18 else t0 + 10,) * 2)
    search = tmp_path / "fixed_pid" / "nominal" / "path=path2__sampler=random__seed=0"
    search.mkdir(parents=True)
    for name in ("search.yaml", "study.db", "test_path2__trials=20.csv"):  # a finished and tested search
        (search / name).write_text("x")
    (tmp_path / "lambda" / "trial0" / "eval.csv").write_text("x")  # not a test
    times = [study_plan.mark_times(s, tmp_path) for s in steps]
    before = [study_plan.finished_jobs(s, t, before=t0) for s, t in zip(steps, times)]
    now = [study_plan.finished_jobs(s, t) for s, t in zip(steps, times)]
    assert before[0] == (18,) and now[0] == (20,) and now[1] == (1, 1) and before[1] == (0, 0)
    assert all(not any(f) for f in now[2:])
    # the two trainings run took 2 x plan (one makespan: two workers): the rest at that rate, less the search done
    lam = steps[0].parts[0].cost_s
    line = study_plan.eta_line(steps, 2, 1, 2 * lam, t0, before, now)
    left = 2 * sum(s.wall_s(2) for s in study_plan._left(steps[1:], now[1:]))
    assert "in 21 min (18 jobs finished before, skipped); about " + f"{left / 3600:.1f} h left" in line, line
    assert study_plan.main(["--study", str(tmp_path)]) == 0
    last = capsys.readouterr().out.splitlines()[-1]
    assert last.startswith(f"  finished in {tmp_path} (make paper skips them): 20 trainings, 1 searches, 1 test jobs; "
                           "left: ") and "CPU-hours, wall" in last
    assert study_plan.main(["--study", str(tmp_path / "nosuch")]) == 0  # a study not started: the plan alone
    assert capsys.readouterr().out.splitlines()[-1].startswith("  total: 71 trainings")
