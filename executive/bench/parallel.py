"""Run trials: inline (1 worker), on the local cores (ProcessPoolExecutor, one PyBullet client per worker) or on a
Ray cluster (``--ray ADDRESS``). Results come back keyed by (cell, seed), so they never depend on the worker count
or the completion order. A progress line with ETA goes to stderr."""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import multiprocessing
import os
import socket
import sys
import time
from pathlib import Path
from typing import Callable, Iterable

from executive.bench.episode import Trial, close_worlds, init_worker, run_trial
from executive.errors import ExecutiveError

RAY_HINT = 'pip install "ray[default]==2.60.0"'
RAY_ADDRESSES = ("local (start a Ray instance on this machine)", "auto (the cluster `ray start` runs here)",
                 "HOST:PORT (a cluster's head, e.g. head:6379)", "ray://HOST:PORT (Ray Client, e.g. ray://head:10001)")
REPO_ROOT = Path(__file__).resolve().parents[2]


class RayUnavailableError(ExecutiveError):
    def __init__(self, cause: str):
        self.cause = cause
        super().__init__(f"--ray needs the optional dependency ray ({cause}); install it with: {RAY_HINT}")


class RayConnectError(ExecutiveError):
    def __init__(self, address: str, problem: str):
        self.address, self.problem = address, problem
        super().__init__(f"--ray {address}: {problem}; valid addresses: {'; '.join(RAY_ADDRESSES)}")


def parse_ray_address(address: str) -> tuple[str, int] | None:
    """(host, port) of a HOST:PORT or ray://HOST:PORT address; None for 'local' and 'auto'."""
    if address in ("local", "auto"):
        return None
    rest = address[len("ray://"):] if address.startswith("ray://") else address
    host, sep, port = rest.rpartition(":")
    if not sep or not host or "/" in rest or not port.isdigit() or not 0 < int(port) < 65536:
        raise RayConnectError(address, "not a Ray address")
    return host.strip("[]"), int(port)


def probe_ray_address(address: str, timeout_s: float = 3.0) -> None:
    """Fail in seconds, with one line, when nothing listens at the address (ray.init itself retries for minutes
    and then exits the process)."""
    hp = parse_ray_address(address)
    if hp is None:
        return
    try:
        with socket.create_connection(hp, timeout=timeout_s):
            pass
    except OSError as e:
        raise RayConnectError(address, f"nothing answers at {hp[0]}:{hp[1]} ({e.strerror or e}); start a cluster "
                              "with `ray start --head`, or pass --ray local") from None


def connect_ray(address: str):
    """Check the address, import ray and connect (or start a local instance); every failure one line."""
    probe_ray_address(address)
    ray = import_ray()
    kw = {"include_dashboard": False} if address == "local" else {}
    try:
        ray.init(address=address, ignore_reinit_error=True, log_to_driver=False, **kw)
    except (ConnectionError, ValueError, RuntimeError, ray.exceptions.RayError) as e:  # e.g. a wrong auth token
        raise RayConnectError(address, f"{type(e).__name__}: {str(e).splitlines()[0] if str(e) else ''}") from None
    return ray


def import_ray():
    """The one guarded import of ray."""
    try:
        import ray
    except ImportError as e:
        raise RayUnavailableError(str(e)) from None
    return ray


def _fmt(s: float) -> str:
    s = int(max(0, s))
    return f"{s // 3600}h{s % 3600 // 60:02d}m" if s >= 3600 else f"{s // 60}m{s % 60:02d}s"


class ProgressBar:
    """``[#####.....] 12/60 20% elapsed 3m10s ETA 12m40s  last: cell seed 3 SUCCESS`` on stderr (plain text)."""

    def __init__(self, total: int, enabled: bool = True, stream=None, width: int = 24):
        self.total, self.enabled, self.width = total, enabled, width
        self.stream = stream or sys.stderr
        self.done, self.t0 = 0, time.monotonic()
        self.tty = getattr(self.stream, "isatty", lambda: False)()

    def line(self, last: str = "") -> str:
        el = time.monotonic() - self.t0
        frac = self.done / self.total if self.total else 1.0
        eta = el / self.done * (self.total - self.done) if self.done else float("nan")
        bar = "#" * int(round(frac * self.width))
        eta_s = _fmt(eta) if self.done else "?"
        return (f"[{bar:<{self.width}}] {self.done}/{self.total} {frac:4.0%} elapsed {_fmt(el)} ETA {eta_s}"
                + (f"  last: {last}" if last else ""))

    def update(self, last: str = "") -> None:
        self.done += 1
        if self.enabled:
            text = self.line(last)
            self.stream.write(("\r" + text[:160].ljust(160)) if self.tty else text + "\n")
            self.stream.flush()

    def close(self) -> None:
        if self.enabled and self.tty:
            self.stream.write("\n")


@contextlib.contextmanager
def _c_stdout_to_devnull():
    """PyBullet prints banners from C to fd 1; keep them out of the table printed on stdout."""
    sys.stdout.flush()
    saved, devnull = os.dup(1), os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, 1)
    try:
        yield
    finally:
        os.dup2(saved, 1)
        os.close(saved)
        os.close(devnull)


def _label(r: dict) -> str:
    return f"{r['cell']} seed {r['seed']} {r.get('status', '?')}{' folded' if r.get('success') else ''}"


def run_trials(trials: list[Trial], workers: int = 1, ray_address: str | None = None,
               on_result: Callable[[dict], None] | None = None, progress: bool = True) -> list[dict]:
    """Run every trial; returns records in the order of ``trials``."""
    bar = ProgressBar(len(trials), progress)
    out: dict[tuple[str, int], dict] = {}

    def take(r: dict) -> None:
        out[(r["cell"], r["seed"])] = r
        bar.update(_label(r))
        if on_result:
            on_result(r)

    try:
        if ray_address:
            _run_ray(trials, ray_address, take)
        elif workers <= 1:
            init_worker(silence_stdout=False)
            try:
                for t in trials:
                    with _c_stdout_to_devnull():
                        r = run_trial(t)
                    take(r)
            finally:
                close_worlds()
        else:
            ctx = multiprocessing.get_context("spawn")  # no inherited PyBullet/torch state
            with cf.ProcessPoolExecutor(workers, mp_context=ctx, initializer=init_worker) as pool:
                futs = [pool.submit(run_trial, t) for t in trials]
                for f in cf.as_completed(futs):
                    take(f.result())
    finally:
        bar.close()
    return [out[(t.cell, t.seed)] for t in trials if (t.cell, t.seed) in out]


def _run_ray(trials: Iterable[Trial], address: str, take: Callable[[dict], None]) -> None:
    ray = connect_ray(address)
    remote = ray.remote(num_cpus=1)(_ray_trial)
    pending = [remote.remote(t) for t in trials]
    try:
        while pending:
            ready, pending = ray.wait(pending, num_returns=1)
            take(ray.get(ready[0]))
    except KeyboardInterrupt:  # the finished trials are kept by the caller; stop the others on the cluster
        for ref in pending:
            ray.cancel(ref, force=True)
        raise


def _ray_trial(trial: Trial) -> dict:
    """A trial as a Ray task. Its paths (trees, instructions, start states) are relative to the repository root, as
    on the driver; a worker starts where `ray start` ran, so it moves to this node's checkout first."""
    if (REPO_ROOT / "trees").is_dir():
        os.chdir(REPO_ROOT)
    init_worker()
    return run_trial(trial)
