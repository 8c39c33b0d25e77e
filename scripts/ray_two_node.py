"""A reduced lambda study, or a reduced whole study (``make paper``), on a two-node Ray cluster on
this machine, against the local backend.

    python scripts/ray_two_node.py [--out runs/ray_two_node] [--report docs/results/ray_two_node.md]
    python scripts/ray_two_node.py --study paper [--out runs/ray_two_node_paper] \
        [--report docs/results/ray_two_node_paper.md]

``--study paper``: the same cluster; ``make paper`` reduced (one seed, ``--episodes`` training
episodes for the λ study, the ablation and SB3, one for Models 1-3 and the Tables 4-5 models, one
test trial) with ``PAPER_BACKEND=local`` into ``local/`` and with ``PAPER_BACKEND=ray
PAPER_ADDRESS=`` the head into ``ray/``, one λ-study trial's worker killed with SIGKILL after
``--kill-after`` episodes; then every CSV of the two folders compared, value by value, but the
columns of wall times, attempts and run status (and the study folder's own path in values), and
every figure byte by byte.

What ``--study sweep`` (the default) does, in order (issue 15, "On a cluster"):

1. ``ray start --head`` and a second ``ray start --address`` (one CPU each: two nodes);
2. ``lsacpid sweep-lambda algo.lam=... path=path2 --seeds N`` with the local backend (``local/``);
3. the same sweep with ``--backend ray --address`` the head (``ray/``), while one trial's worker
   process is killed with SIGKILL once it has trained ``--kill-after`` episodes: Ray starts the
   task again and the trial resumes from its last checkpoint;
4. a comparison of the two sweeps' ``trials.csv``, trial by trial, on every column but the wall
   time and the attempts, written as Markdown to ``--report`` (nothing in it is typed by hand);
5. a stop of the two nodes' processes, also on failure or Ctrl-C (only this script's: those
   whose command line names its Ray temp folder and the processes under its two raylets;
   ``ray stop`` would stop every Ray node on the machine).

A rerun needs a fresh ``--out`` (or ``--force``, which deletes it first): it times and kills a
sweep as it runs, so resuming a finished one would show nothing.
"""

from __future__ import annotations

import argparse
import os
import secrets
import shutil
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

from lsacpid.storage.fileio import csv_reader
from lsacpid.storage.lock import LOCK_FILE
from lsacpid.storage.rundir import METRICS_CSV, TRIALS_CSV

#: Columns that differ between two correct runs of the same trial.
VOLATILE = {"wall_s", "attempts", "status", "error", "run_dir"}
#: Columns of a whole study's CSVs that differ between two correct runs (wall times, retries),
#: or between two study folders: ``config_sha`` of a test under overrides hashes the tested run's
#: whole config, whose ``run.out_dir`` is the run folder's own location; ``cpu_s``, the CPU time
#: of a gain search (``search-gains``' tables), is a time like the wall times.
STUDY_VOLATILE = {"wall_s", "cpu_s", "attempts", "status", "error", "config_sha"}


def tool(name: str) -> str:
    """A console script (``ray``, ``lsacpid``) of this interpreter's environment."""
    exe = Path(sys.executable).with_name(name)
    if not exe.exists():
        sys.exit(f'error: no {name} command beside {sys.executable}; install the project: pip install -e ".[ray]"')
    return str(exe)


def raylets() -> set[int]:
    """pids of the raylet processes (one per Ray node) running on this machine."""
    pids = set()
    for proc in Path("/proc").iterdir():
        try:
            if proc.name.isdigit() and (proc / "cmdline").read_bytes().split(b"\0")[0].endswith(b"raylet"):
                pids.add(int(proc.name))
        except OSError:
            continue
    return pids


def stop_cluster(temp_dir: Path, nodes: dict[int, str]) -> None:
    """SIGTERM (then, after 10 s, SIGKILL) this script's Ray processes: every process whose
    command line names ``temp_dir``, the raylets in ``nodes`` and the processes under them."""
    def ours() -> set[int]:
        found, parents = set(), {}
        for proc in Path("/proc").iterdir():
            try:
                if not proc.name.isdigit():
                    continue
                parents[int(proc.name)] = int((proc / "stat").read_text().rsplit(")", 1)[1].split()[1])
                if str(temp_dir).encode() in (proc / "cmdline").read_bytes():
                    found.add(int(proc.name))
            except (OSError, ValueError, IndexError):
                continue
        found |= set(nodes) & set(parents)
        grown = True
        while grown:  # descendants of what was found
            more = {pid for pid, parent in parents.items() if parent in found} - found
            found |= more
            grown = bool(more)
        return found - {os.getpid()}

    for sig, wait_s in ((signal.SIGTERM, 10.0), (signal.SIGKILL, 2.0)):
        for pid in ours():
            try:
                os.kill(pid, sig)
            except OSError:
                pass
        deadline = time.monotonic() + wait_s
        while ours() and time.monotonic() < deadline:
            time.sleep(0.2)


def cluster_auth() -> dict[str, str]:
    """The environment a new cluster and its clients share: token authentication with a token of
    its own. Ray 2.61 turned token authentication on for every cluster, and ``ray start`` refuses
    to start without a token; 2.52-2.60 run in this mode when it is set, older releases ignore it.
    Passed through the environment (every node and client of this machine inherits it), so no
    token is written to ``~/.ray``."""
    return {"RAY_AUTH_MODE": "token", "RAY_AUTH_TOKEN": secrets.token_hex(32)}


def start_cluster(ray: str, port: int, temp_dir: Path, nodes: dict[int, str]) -> tuple[str, str]:
    """Start a head node and a worker node with one CPU each; returns (address, `ray status`)
    and fills ``nodes`` (raylet pid -> "head" / "second node") as they start. The nodes, and
    whoever joins them, take the token of ``cluster_auth`` from the environment."""
    address = f"127.0.0.1:{port}"
    common = ["--num-cpus", "1", "--disable-usage-stats"]
    before = raylets()
    subprocess.run([ray, "start", "--head", "--port", str(port), "--include-dashboard", "false",
                    "--temp-dir", str(temp_dir), *common], check=True, stdout=subprocess.DEVNULL)
    nodes.update({pid: "head" for pid in raylets() - before})
    subprocess.run([ray, "start", "--address", address, *common], check=True, stdout=subprocess.DEVNULL)
    nodes.update({pid: "second node" for pid in raylets() - before - set(nodes)})
    status = ""
    for _ in range(60):  # the second node registers with the head within seconds
        status = subprocess.run([ray, "status", "--address", address], capture_output=True, text=True).stdout
        if status.count(" node_") >= 2:
            return address, status
        time.sleep(1)
    raise RuntimeError(f"the second Ray node did not join the head at {address}:\n{status}")


def sweep(args: argparse.Namespace, name: str, extra: list[str]) -> float:
    """Run one sweep into ``args.out / name``; returns its wall time in seconds."""
    cmd = [tool("lsacpid"), "sweep-lambda", f"algo.lam={args.lams}", "path=path2", f"run.episodes={args.episodes}",
           f"run.checkpoint_every={args.checkpoint_every}", "--seeds", str(args.seeds), "--workers", "2",
           "--root", str(args.out), "--name", name, *extra]
    print("$ lsacpid", " ".join(cmd[1:]), flush=True)
    start = time.monotonic()
    subprocess.run(cmd, check=True)
    return time.monotonic() - start


def lock_pid(run_dir: Path) -> int:
    """The pid in a run folder's lock file (0 while there is none)."""
    try:
        return int((run_dir / LOCK_FILE).read_text().split("pid: ", 1)[1].split()[0])
    except (OSError, IndexError, ValueError):
        return 0


def watch(sweep_dir: Path, victim: str, episodes: int, nodes: dict[int, str], placed: dict[str, set[str]],
          killed: dict[str, object], stop: threading.Event) -> None:
    """While the Ray sweep runs: note on which node (the parent raylet of the pid in each trial's
    lock file) every trial trains, and SIGKILL the victim trial's worker once its
    ``metrics.csv`` has ``episodes`` rows."""
    while not stop.is_set():
        for trial in sweep_dir.glob("*__seed=*"):
            pid = lock_pid(trial)
            try:
                parent = int(Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[1]) if pid else 0
            except (OSError, IndexError, ValueError):
                continue
            if parent in nodes:
                placed.setdefault(trial.name, set()).add(nodes[parent])
            try:
                rows = (trial / METRICS_CSV).read_text().count("\n") - 1
            except OSError:
                rows = 0
            if trial.name == victim and not killed and parent in nodes and rows >= episodes:
                os.kill(pid, signal.SIGKILL)
                killed.update(pid=pid, node=nodes[parent], rows=rows, trial=victim)
                print(f"killed worker pid {pid} ({nodes[parent]}) of {victim} after {rows} episodes", flush=True)
        stop.wait(0.2)


def read_trials(sweep_dir: Path) -> dict[str, dict[str, str]]:
    return {row["trial_id"]: row for row in csv_reader(sweep_dir / TRIALS_CSV)}


def same_episodes(a: Path, b: Path) -> tuple[int, bool]:
    """(episodes, whether two run folders' ``metrics.csv`` agree in every column but ``wall_s``):
    the learning itself, episode by episode, not only the trial's summary."""
    def rows(run: Path) -> list[dict[str, str]]:
        return [{k: v for k, v in row.items() if k != "wall_s"} for row in csv_reader(run / METRICS_CSV)]
    ra, rb = rows(a), rows(b)
    return len(ra), ra == rb


def report(args: argparse.Namespace, status: str, walls: dict[str, float], killed: dict[str, object],
           placed: dict[str, set[str]]) -> tuple[str, bool]:
    """The Markdown comparison of the two sweeps and whether every trial agrees."""
    local, ray = read_trials(args.out / "local"), read_trials(args.out / "ray")
    columns = [c for c in next(iter(local.values())) if c not in VOLATILE and c != "trial_id"]
    episodes = {t: same_episodes(args.out / "local" / t, args.out / "ray" / t) for t in local if t in ray}
    same = set(local) == set(ray) and all(local[t][c] == ray[t][c] for t in local for c in columns) \
        and all(agree for _, agree in episodes.values())
    kill = (f"- Killed mid-run with SIGKILL: the worker process (pid {killed['pid']}, on the {killed['node']}) "
            f"of `{killed['trial']}` after {killed['rows']} episodes. Ray started the task again "
            "(`--retries 1`, the task's `max_retries`) and the trial resumed from its last checkpoint."
            if killed else "- **No worker was killed** (the victim finished before it reached "
            f"{args.kill_after} episodes): nothing about retries is shown.")
    lines = [
        "# A reduced λ study on a two-node Ray cluster, against the local backend",
        "",
        f"Written by `python scripts/ray_two_node.py --out {args.out} --report {args.report}`: "
        f"`lsacpid sweep-lambda algo.lam={args.lams} path=path2 run.episodes={args.episodes} "
        f"run.checkpoint_every={args.checkpoint_every} --seeds {args.seeds} --workers 2`, once with the "
        "local backend and once with `--backend ray --address` the cluster's head.",
        "",
        "The cluster: `ray start --head --num-cpus 1`, then a second `ray start --address` on the same "
        "machine; `ray status`:",
        "",
        "```",
        status.strip(),
        "```",
        "",
        f"- Wall time: local backend {walls['local']:.0f} s, Ray backend {walls['ray']:.0f} s.",
        kill,
        "- Node: where each Ray trial's worker was seen training (the parent raylet of the pid in the "
        "trial's lock file).",
        "",
        "- metrics.csv: whether the trial's per-episode log (every column but `wall_s`: steps, returns, "
        "|e_m|, losses, entropy, alpha) is the same on both backends.",
        "",
        "| trial | backend | node | attempts | metrics.csv | " + " | ".join(columns) + " |",
        "|---|---|---|---|---|" + "---|" * len(columns),
    ]
    for trial in sorted(local):
        for name, rows in (("local", local), ("ray", ray)):
            row = rows.get(trial, {})
            node = ", ".join(sorted(placed.get(trial, ()))) if name == "ray" else "-"
            n, agree = episodes.get(trial, (0, False))
            log = f"{n} episodes, {'same' if agree else 'DIFFERENT'}" if name == "ray" else "-"
            lines.append(f"| {trial} | {name} | {node} | {row.get('attempts', '')} | {log} | "
                         + " | ".join(row.get(c, "") for c in columns) + " |")
    lines += ["", "Every trial has the same numbers on both backends: its summary (every column but the wall "
              "time and the attempts) and its metrics.csv, episode by episode." if same else "**The two backends disagree** on the rows above.", ""]
    return "\n".join(lines), same


def differing_files(a: Path, b: Path) -> tuple[int, int, list[str]]:
    """(CSV files compared, figures compared, what differs) between two study folders: every CSV
    row by row on every column but ``STUDY_VOLATILE`` (and any ``*wall*`` column), with each
    folder's own path replaced by a placeholder in the values; every PNG byte by byte."""
    def table(root: Path, f: Path) -> list[dict[str, str]]:
        return [{k: (v or "").replace(str(root.resolve()), "<study>").replace(str(root), "<study>")
                 for k, v in row.items() if k not in STUDY_VOLATILE and "wall" not in k} for row in csv_reader(f)]

    def files(root: Path, suffix: str) -> set[Path]:
        return {f.relative_to(root) for f in root.rglob(f"*{suffix}") if ".failed-" not in str(f)}

    problems = []
    csvs, pngs = files(a, ".csv") | files(b, ".csv"), files(a, ".png") | files(b, ".png")
    for rel in sorted(csvs | pngs):
        if not (a / rel).is_file() or not (b / rel).is_file():
            problems.append(f"{rel}: only in {a if (a / rel).is_file() else b}")
        elif rel.suffix == ".csv" and table(a, a / rel) != table(b, b / rel):
            problems.append(f"{rel}: different values")
        elif rel.suffix == ".png" and (a / rel).read_bytes() != (b / rel).read_bytes():
            problems.append(f"{rel}: different bytes")
    return len(csvs), len(pngs), problems


def paper(args: argparse.Namespace, name: str, extra: list[str]) -> float:
    """Run the reduced ``make paper`` into ``args.out / name``; returns its wall time in seconds."""
    stamp = args.out / ".installed"  # newer than pyproject.toml: make's install step is a no-op
    stamp.touch()
    cmd = ["make", "-s", "paper", f"VENV={Path(sys.executable).parent.parent}", f"STAMP={stamp}", "PAPER_SEEDS=1",
           "PAPER_MODEL_SEEDS=1", f"PAPER_EPISODES={args.episodes}", "PAPER_MODEL_EPISODES=1", "PAPER_TRIALS=1",
           "PAPER_REAL_TRIALS=1", "PAPER_WORKERS=2", f"PAPER_DIR={args.out / name}", *extra]
    print("$", " ".join(cmd), flush=True)
    start = time.monotonic()
    subprocess.run(cmd, check=True, cwd=Path(__file__).resolve().parent.parent)
    return time.monotonic() - start


def rereport(args: argparse.Namespace, name: str) -> None:
    """Rewrite ``args.out / name``'s report and its figures with this checkout's ``lsacpid
    report`` (the Makefile's command line), so that both folders' figures are drawn by one code
    version: the tree may change between the two runs, which is not a backend difference."""
    d = args.out / name
    inputs = ["lambda", "obs_prev_reward", "sb3", "tables", "real", "tables/tables.csv", "baseline.csv",
              "real_tables.csv", "real_tables_tracking_error.png", "gains.png"]
    subprocess.run([tool("lsacpid"), "report", *(str(d / i) for i in inputs), "--out", str(d / "RESULTS.md"),
                    "--force"], check=True, stdout=subprocess.DEVNULL)


def paper_report(args: argparse.Namespace, status: str, walls: dict[str, float], killed: dict[str, object],
                 placed: dict[str, set[str]]) -> tuple[str, bool]:
    """The Markdown comparison of the two reduced studies and whether they agree."""
    local, ray = args.out / "local", args.out / "ray"
    n_csv, n_png, problems = differing_files(local, ray)
    trials = {**{f"lambda/{k}": v for k, v in read_trials(ray / "lambda").items()},
              **{f"sb3/{k}": v for k, v in read_trials(ray / "sb3").items()}}
    victim = trials.get(f"lambda/{killed.get('trial', '')}", {})
    retried = bool(killed) and victim.get("attempts") == "2"
    kill = (f"- Killed mid-run with SIGKILL: the worker process (pid {killed['pid']}, on the {killed['node']}) of "
            f"`lambda/{killed['trial']}` after {killed['rows']} episodes; its `attempts` in `lambda/trials.csv`: "
            f"{victim.get('attempts', '?')}." if killed else
            f"- **No worker was killed** (the victim finished before {args.kill_after} episodes).")
    lines = [
        "# A reduced `make paper` on a two-node Ray cluster, against the local backend",
        "",
        f"Written by `python scripts/ray_two_node.py --study paper --out {args.out} --report {args.report}`: "
        f"`make paper PAPER_SEEDS=1 PAPER_MODEL_SEEDS=1 PAPER_EPISODES={args.episodes} PAPER_MODEL_EPISODES=1 "
        "PAPER_TRIALS=1 PAPER_REAL_TRIALS=1 PAPER_WORKERS=2`, once with `PAPER_BACKEND=local` (`local/`) and once "
        "with `PAPER_BACKEND=ray PAPER_ADDRESS=` the cluster's head (`ray/`): every training (ours and SB3's) "
        "and every test job of cross-validate and real-tables a Ray task of one CPU.",
        "",
        "The cluster: `ray start --head --num-cpus 1`, then a second `ray start --address` on the same machine; "
        "`ray status`:",
        "",
        "```",
        status.strip(),
        "```",
        "",
        f"- Wall time: local backend {walls['local']:.0f} s, Ray backend {walls['ray']:.0f} s.",
        kill,
        "- Both folders' `RESULTS.md` and its figures were then rewritten by one `lsacpid report` (the "
        "Makefile's command line) of this checkout, so that a change of the code between the two runs "
        "cannot show as a difference of the backends; every other file is the runs' own.",
        "- Where each Ray training ran (the parent raylet of the pid in its lock file): "
        + "; ".join(f"`{t}` {', '.join(sorted(n))}" for t, n in sorted(placed.items())) + ".",
        f"- Compared: {n_csv} CSV files (every column but {', '.join(sorted(STUDY_VOLATILE))} and wall times; "
        f"the study folder's own path replaced in values) and {n_png} figures (byte by byte).",
        "",
    ]
    lines += ([f"**Every CSV and figure is the same on both backends**{' and the killed trial has attempts 2' if retried else ''}."]
              if not problems else ["**The two backends disagree:**", "", *(f"- {p}" for p in problems)])
    return "\n".join(lines + [""]), not problems and retried


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--study", choices=("sweep", "paper"), default="sweep",
                        help="sweep: a reduced λ sweep; paper: a reduced make paper")
    parser.add_argument("--out", type=Path, default=None, help="default runs/ray_two_node[_paper]")
    parser.add_argument("--report", type=Path, default=None, help="Markdown file (default OUT/comparison.md)")
    parser.add_argument("--lams", default="0,1")
    parser.add_argument("--seeds", type=int, default=2)
    parser.add_argument("--episodes", type=int, default=None,
                        help="training episodes (default 30; --study paper: 4, of the λ study, ablation and SB3)")
    parser.add_argument("--checkpoint-every", type=int, default=5)
    parser.add_argument("--kill-after", type=int, default=None,
                        help="episodes the victim trains before SIGKILL (default 12; --study paper: 2)")
    parser.add_argument("--port", type=int, default=6390)
    parser.add_argument("--force", action="store_true", help="delete OUT first")
    args = parser.parse_args()
    study = args.study == "paper"
    args.out = args.out or Path("runs/ray_two_node" + ("_paper" if study else ""))
    args.episodes = args.episodes or (4 if study else 30)
    args.kill_after = args.kill_after or (2 if study else 12)
    args.report = args.report or args.out / "comparison.md"
    if args.out.exists():
        if not args.force:
            print(f"error: {args.out} exists (a rerun needs a fresh folder, or --force)", file=sys.stderr)
            return 2
        shutil.rmtree(args.out)
    args.out.mkdir(parents=True)
    ray = tool("ray")
    temp_dir = Path(f"/tmp/ray2n_{os.getpid()}")  # short: Ray's socket paths have a length limit
    stop = threading.Event()
    nodes: dict[int, str] = {}
    os.environ.update(cluster_auth())  # the nodes', the sweeps' and the reports' environment
    try:
        address, status = start_cluster(ray, args.port, temp_dir, nodes)
        print(status, flush=True)
        walls = {"local": paper(args, "local", []) if study else sweep(args, "local", [])}
        killed: dict[str, object] = {}
        placed: dict[str, set[str]] = {}
        victim = f"algo.lam={'1.5' if study else args.lams.split(',')[-1]}__seed=0"
        watcher = threading.Thread(target=watch, daemon=True, args=(
            args.out / "ray" / ("lambda" if study else ""), victim, args.kill_after, nodes, placed, killed, stop))
        watcher.start()
        walls["ray"] = (paper(args, "ray", ["PAPER_BACKEND=ray", f"PAPER_ADDRESS={address}"]) if study
                        else sweep(args, "ray", ["--backend", "ray", "--address", address, "--retries", "1"]))
        stop.set()
        watcher.join()
        if study:
            for name in ("local", "ray"):
                rereport(args, name)
        text, same = (paper_report if study else report)(args, status, walls, killed, placed)
    finally:
        stop.set()
        stop_cluster(temp_dir, nodes)
        shutil.rmtree(temp_dir, ignore_errors=True)
    args.report.parent.mkdir(parents=True, exist_ok=True)
    args.report.write_text(text)
    print(text)
    return 0 if same and killed else 1


if __name__ == "__main__":
    sys.exit(main())
