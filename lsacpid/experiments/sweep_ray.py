"""The Ray backend of ``lsacpid.experiments.jobs`` (``--backend ray`` of ``sweep-lambda``,
``cross-validate`` and ``real-tables``): a fast probe of the cluster address (``ray.init``
would retry an unreachable one for minutes), the Ray session with a check that every node runs
the driver's lsacpid (version and git commit), and jobs as Ray tasks (``num_cpus=1`` each,
started again by Ray when their worker dies)."""

from __future__ import annotations

import contextlib
import os
import socket
import subprocess
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any

from lsacpid.errors import LsacpidError
from lsacpid.experiments.pool import JobDied


def import_ray():
    try:
        import ray
    except ImportError:
        raise LsacpidError('the ray backend needs Ray: pip install "lsacpid[ray]"') from None
    return ray


#: Seconds a TCP connect to a Ray address (and its first reply) may take before the sweep
#: gives up on it.
RAY_CONNECT_TIMEOUT_S = 3.0
# Ray's GCS and client server speak gRPC, i.e. HTTP/2: to its connection preface (and an empty
# SETTINGS frame) an HTTP/2 server replies with a SETTINGS frame, type byte 0x04 of its header.
_HTTP2_PREFACE = b"PRI * HTTP/2.0\r\n\r\nSM\r\n\r\n" + bytes([0, 0, 0, 4, 0, 0, 0, 0, 0])
_HTTP2_SETTINGS = 0x04


def ray_host_port(address: str) -> tuple[str, int] | None:
    """``(host, port)`` of a ``host:port`` or ``ray://host[:port]`` address (port 10001 by
    default for ``ray://``), None for a form Ray resolves itself (no port, another scheme)."""
    client = address.startswith("ray://")
    rest = address.removeprefix("ray://").split("/", 1)[0]
    if "://" in address and not client:
        return None
    host, sep, port = rest.rpartition(":")
    if not sep or "]" in port:  # no port (or a bare IPv6 literal)
        host, port = rest, ("10001" if client else "")
    if not port:
        return None
    if not port.isdigit() or not 0 < int(port) < 65536:
        raise LsacpidError(f"bad Ray address {address!r}: the port must be a number, as in host:6379")
    host = host.strip("[]")
    if not host:
        raise LsacpidError(f"bad Ray address {address!r}: no host, as in host:6379")
    return host, int(port)


def check_ray_address(address: str | None) -> None:
    """Fail fast (``LsacpidError``) when nothing answers at a Ray cluster address.

    ``ray.init`` retries an unreachable address until Ray's own long timeout (minutes); a TCP
    connect with a short timeout tells a wrong host or port at once. ``None``/``"local"`` start
    a local instance (nothing to check); ``"auto"`` is checked through ``RAY_ADDRESS`` when that
    is set, else Ray fails fast by itself when it finds no running cluster. A port that answers
    but does not speak gRPC (a typo, the dashboard's 8265) would also keep Ray retrying, so the
    first reply to an HTTP/2 preface is checked too (not with ``RAY_USE_TLS``, whose handshake
    comes first).
    """
    shown = address
    if address == "auto":
        address = os.environ.get("RAY_ADDRESS") or None
        shown = f"{address} (RAY_ADDRESS)"
    if address in (None, "", "local", "auto"):
        return
    target = ray_host_port(address)
    if target is None:
        return
    try:
        with socket.create_connection(target, timeout=RAY_CONNECT_TIMEOUT_S) as conn:
            if os.environ.get("RAY_USE_TLS", "0").lower() in ("1", "true"):
                return
            conn.sendall(_HTTP2_PREFACE)
            reply = b""
            while len(reply) < 9 and (chunk := conn.recv(9 - len(reply))):  # a frame header
                reply += chunk
        if len(reply) == 9 and reply[3] == _HTTP2_SETTINGS:
            return
        reason = ("the port answers but not as Ray does (gRPC); the address is the head's GCS port "
                  "(6379 unless set) or ray://host:10001, not the dashboard's")
    except socket.gaierror:
        reason = f"unknown host {target[0]}"
    except TimeoutError:
        reason = f"no answer within {RAY_CONNECT_TIMEOUT_S:g} s"
    except ConnectionRefusedError:
        reason = "connection refused"
    except OSError as exc:
        reason = exc.strerror or type(exc).__name__
    raise LsacpidError(f"cannot reach a Ray cluster at {shown}: {reason}")


#: Seconds every node of a joined cluster has to answer the version probe, unless the
#: environment variable ``LSACPID_RAY_PROBE_S`` says otherwise: the probe starts a worker process
#: on each node, which a heavily loaded node may take longer than this to import lsacpid in.
PROBE_TIMEOUT_S = 30.0


def code_version() -> dict[str, str]:
    """This interpreter's lsacpid: ``version`` (the installed package's) and ``commit`` (``git
    describe --always --dirty`` of the source tree it is imported from; "" when that is no git
    checkout, e.g. an installed wheel)."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        installed = version("lsacpid")
    except PackageNotFoundError:
        installed = "not installed"
    source = Path(__file__).resolve().parents[2]
    try:
        done = subprocess.run(["git", "-C", str(source), "describe", "--always", "--dirty"],
                              capture_output=True, text=True, timeout=10, check=False)
        commit = done.stdout.strip() if done.returncode == 0 else ""
    except (OSError, subprocess.TimeoutExpired):
        commit = ""
    return {"version": installed, "commit": commit}


def _version_probe() -> Callable[[], dict[str, str]]:
    """The probe a node runs: its host and ``code_version()``, or the error of importing
    lsacpid. A local function, so that Ray ships it by value (a node without lsacpid can run it)."""
    def probe() -> dict[str, str]:
        import socket

        try:
            from lsacpid.experiments.sweep_ray import code_version as version
        except Exception as exc:  # noqa: BLE001 - any import failure is the answer
            return {"host": socket.gethostname(), "error": f"{type(exc).__name__}: {exc}"}
        return {"host": socket.gethostname(), **version()}
    return probe


def version_mismatch(mine: dict[str, str], node: str, theirs: dict[str, str]) -> str | None:
    """The line saying why ``node`` cannot run the study's jobs, None if it runs this code."""
    if "error" in theirs:
        return (f"node {node} cannot import lsacpid ({theirs['error']}): install it on every node "
                '(pip install -e ".[ray]" in the same checkout)')
    if (theirs.get("version"), theirs.get("commit")) != (mine["version"], mine["commit"]):
        def text(v: dict[str, str]) -> str:
            return f"{v.get('version')} at {v.get('commit') or 'no git commit'}"
        return (f"node {node} runs lsacpid {text(theirs)}, the driver {text(mine)}: install the same "
                "code on every node")
    return None


def check_cluster(ray: Any, timeout_s: float | None = None) -> None:
    """``LsacpidError`` unless every alive node of the joined cluster imports the driver's
    lsacpid (same version and commit), checked by one zero-CPU task per node before any job;
    ``timeout_s`` defaults to :data:`PROBE_TIMEOUT_S` or ``LSACPID_RAY_PROBE_S``."""
    if timeout_s is None:
        try:
            timeout_s = float(os.environ.get("LSACPID_RAY_PROBE_S", PROBE_TIMEOUT_S))
        except ValueError:
            raise LsacpidError(f"LSACPID_RAY_PROBE_S={os.environ['LSACPID_RAY_PROBE_S']!r} is not a number "
                               "of seconds") from None
    from ray.util.scheduling_strategies import NodeAffinitySchedulingStrategy

    mine = code_version()
    probe = ray.remote(num_cpus=0, max_retries=0)(_version_probe())
    refs = {probe.options(scheduling_strategy=NodeAffinitySchedulingStrategy(n["NodeID"], soft=False)).remote():
            n.get("NodeManagerAddress", n["NodeID"]) for n in ray.nodes() if n.get("Alive")}
    ready, late = ray.wait(list(refs), num_returns=len(refs), timeout=timeout_s)
    if late:
        raise LsacpidError(f"node {refs[late[0]]} did not answer the lsacpid version probe within {timeout_s:g} s")
    for ref in ready:
        try:
            theirs = ray.get(ref)
        except Exception as exc:  # noqa: BLE001 - the node could not run even the probe
            theirs = {"error": type(exc).__name__}
        why = version_mismatch(mine, refs[ref], theirs)
        if why is not None:
            raise LsacpidError(why)


@contextlib.contextmanager
def ray_session(workers: int, address: str | None) -> Iterator[Any]:
    """Start or join Ray (``LsacpidError`` if that fails), yield the ``ray`` module, shut down.

    ``address`` None or ``"local"`` starts a local instance with ``workers`` CPUs; anything
    else (``"auto"``, ``"ray://host:10001"``, ``"host:6379"``) connects to that cluster, whose
    size then sets the parallelism; every node must run the driver's lsacpid (``check_cluster``,
    before the block starts). On a multi-node cluster the run folders must be on a filesystem
    every node sees at the same path.
    """
    ray = import_ray()
    local = address in (None, "", "local")
    try:
        if local:
            ray.init(address="local", num_cpus=workers, include_dashboard=False, log_to_driver=False,
                     logging_level="warning")
        else:
            ray.init(address=address, log_to_driver=False, logging_level="warning")
    except (ConnectionError, ValueError, RuntimeError) as exc:
        raise LsacpidError(f"cannot start/connect Ray at {address or 'local'}: {exc}") from None
    try:
        if not local:
            check_cluster(ray)
        yield ray
    finally:
        ray.shutdown()


def run_ray(ray: Any, fn: Callable, jobs: Sequence[tuple], retries: int) -> Iterator[tuple[int, Any, int]]:
    """Run ``fn(*job)`` for each job as a Ray task (``num_cpus=1``) of a started
    ``ray_session``; Ray itself starts a task again when its worker dies, up to ``retries``
    times (``retry_exceptions`` off: an exception raised by ``fn`` is raised here, unretried).
    Yield ``(index, result, 1)`` as jobs complete, or ``(index, JobDied, retries + 1)`` for a
    job whose workers kept dying."""
    task = ray.remote(num_cpus=1, max_retries=retries, retry_exceptions=False)(fn)
    refs = {task.remote(*job): index for index, job in enumerate(jobs)}
    pending = list(refs)
    while pending:
        ready, pending = ray.wait(pending, num_returns=1)
        ref = ready[0]
        try:
            result, attempts = ray.get(ref), 1
        except ray.exceptions.RayTaskError as exc:  # raised by fn itself
            raise (exc.cause if isinstance(exc.cause, BaseException) else exc) from None
        except ray.exceptions.RayError as exc:  # the task's worker or node died, retries spent
            result, attempts = JobDied(f"Ray task failed: {type(exc).__name__} (worker died; {retries} "
                                       "retries spent)", retries + 1), retries + 1
        yield refs[ref], result, attempts
