"""A real Dask cluster on loopback for the campaign tests: ``dask scheduler`` and ``dask worker`` processes (no
dashboard, free ports, one thread per worker, no nanny so that killing a worker kills it), every one reaped."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from tests.support.procs import free_port

ROOT = Path(__file__).resolve().parents[2]


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), *filter(None, [env.get("PYTHONPATH")])])
    env["DASK_DISTRIBUTED__WORKER__DAEMON"] = "False"
    return env


class LoopbackCluster:
    def __init__(self, workdir: Path, workers: int = 2) -> None:
        self.workdir = workdir
        workdir.mkdir(parents=True, exist_ok=True)
        self.port = free_port()
        self.address = f"tcp://127.0.0.1:{self.port}"
        self.scheduler: subprocess.Popen | None = None
        self.workers: list[subprocess.Popen] = []
        self.by_name: dict[str, subprocess.Popen] = {}  # the workers by their --name
        self._n = workers

    def _start(self, name: str, args: list[str]) -> subprocess.Popen:
        log = open(self.workdir / f"{name}.log", "wb")
        p = subprocess.Popen(args, stdout=log, stderr=subprocess.STDOUT, env=_env(), cwd=self.workdir,
                             start_new_session=True)  # fmt: skip
        p.log = log  # type: ignore[attr-defined]
        return p

    def start(self) -> LoopbackCluster:
        self.scheduler = self._start("scheduler", [sys.executable, "-m", "dask", "scheduler",
                                                   "--host", "127.0.0.1", "--port", str(self.port),
                                                   "--no-dashboard", "--no-show"])  # fmt: skip
        for i in range(self._n):
            self.add_worker(f"worker{i}")
        self.wait_for_workers(self._n)
        return self

    def add_worker(self, name: str) -> subprocess.Popen:
        w = self._start(name, [sys.executable, "-m", "dask", "worker", self.address, "--host",
                               "127.0.0.1", "--nthreads", "1", "--no-nanny", "--no-dashboard", "--name", name,
                               "--death-timeout", "60"])  # fmt: skip
        self.workers.append(w)
        self.by_name[name] = w
        return w

    def client(self):
        import distributed

        return distributed.Client(self.address, timeout=30, set_as_default=False)

    def wait_for_workers(self, n: int, timeout: float = 60.0) -> None:
        c = self.client()
        try:
            c.wait_for_workers(n, timeout=timeout)
        finally:
            c.close()

    def log(self, name: str) -> str:
        return (self.workdir / f"{name}.log").read_text(errors="replace")

    def stop(self) -> None:
        for p in [*self.workers, *([self.scheduler] if self.scheduler else [])]:
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGTERM)
            try:
                p.wait(15)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)
                p.wait(5)
            p.log.close()  # type: ignore[attr-defined]

    def __enter__(self) -> LoopbackCluster:
        try:
            return self.start()
        except BaseException:
            self.stop()
            raise

    def __exit__(self, *exc: object) -> None:
        self.stop()


def wait_until(predicate, timeout: float = 60.0, every: float = 0.05) -> None:
    end = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > end:
            raise TimeoutError("condition not met in time")
        time.sleep(every)
