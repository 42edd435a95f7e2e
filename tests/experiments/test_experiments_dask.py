"""The quick suite on a real Dask cluster on loopback: pool-equal episodes, worker loss, Ctrl-C.

A ``dask scheduler`` and two ``dask worker`` processes (each a nanny and its worker) run as
separate processes, every socket bound to 127.0.0.1 and no dashboard; the driver is the
``experiments`` CLI, in this process or as a child process where a signal or a kill is the
point. ``--max-wall-time 600`` leaves only the iteration caps, so episodes do not depend on the
machine's load and both engines must give the same rows.
"""

from __future__ import annotations

import contextlib
import csv
import json
import os
import sys
from collections.abc import Iterator
from pathlib import Path

import distributed
import psutil
import pytest
from stipp_testing import Process, wait_for

from stipp_planner.experiments.cli import main
from stipp_planner.experiments.runner import COLUMNS

pytestmark = pytest.mark.slow

TIMING = {"episode_wall", "plan_wall_median", "plan_wall_max", "plan_wall_total"}
QUICK_ROWS = 14
RUN_ARGS = ["--max-wall-time", "600", "--no-report", "--no-progress"]
LOOPBACK = ["--host", "127.0.0.1", "--no-dashboard", "--dashboard-address", "127.0.0.1:0"]


class LoopbackCluster:
    """A scheduler and named workers, each its own process group, all on 127.0.0.1."""

    def __init__(self, root: Path) -> None:
        self.root = root
        self.env = {**os.environ, "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1",
                    "MKL_NUM_THREADS": "1"}
        sched_file = root / "scheduler.json"
        self.scheduler = Process(
            [sys.executable, "-m", "dask", "scheduler", *LOOPBACK, "--port", "0",
             "--scheduler-file", sched_file, "--idle-timeout", "600"],
            root / "scheduler.log", env=self.env)
        wait_for(lambda: sched_file.is_file() and "address" in sched_file.read_text(), 60.0,
                 "the scheduler file")
        self.address = json.loads(sched_file.read_text())["address"]
        self.workers: dict[str, Process] = {}
        self.client = distributed.Client(self.address, timeout=30, set_as_default=False)

    def start_worker(self, name: str) -> None:
        self.workers[name] = Process(
            [sys.executable, "-m", "dask", "worker", self.address, *LOOPBACK, "--name", name,
             "--nworkers", "1", "--nthreads", "1", "--local-directory", self.root / name,
             "--death-timeout", "60"],
            self.root / f"{name}.log", env=self.env)

    def alive(self) -> list[str]:
        return [name for name, p in self.workers.items() if p.alive()]

    def ensure_workers(self, n: int) -> None:
        """Start workers (new names: the scheduler may still list a killed one) until ``n``."""
        while len(self.alive()) < n:
            self.start_worker(f"w{len(self.workers) + 1}")
        wait_for(lambda: sorted(w["name"] for w in self.client.scheduler_info(
            n_workers=-1)["workers"].values()) == sorted(self.alive()), 120.0,
            f"workers {self.alive()} registered, and only they")

    def worker_address(self, name: str) -> str:
        info = self.client.scheduler_info(n_workers=-1)["workers"]
        return next(addr for addr, w in info.items() if w["name"] == name)

    def processes(self) -> list[psutil.Process]:
        procs = []
        for p in [self.scheduler, *self.workers.values()]:
            if p.alive():
                top = psutil.Process(p.popen.pid)
                procs += [top, *top.children(recursive=True)]
        return procs

    def close(self) -> None:
        self.client.shutdown()  # scheduler and workers exit; SIGINT (then SIGKILL) if not
        for p in [*self.workers.values(), self.scheduler]:
            with contextlib.suppress(TimeoutError):
                wait_for(lambda p=p: not p.alive(), 30.0, f"{p.argv[3]} to exit")
            p.interrupt()


@pytest.fixture(scope="module")
def cluster(tmp_path_factory: pytest.TempPathFactory) -> Iterator[LoopbackCluster]:
    c = LoopbackCluster(tmp_path_factory.mktemp("dask"))
    try:
        c.ensure_workers(2)
        yield c
    finally:
        c.close()


def _rows(out: Path) -> dict[tuple[str, ...], dict[str, str]]:
    with (out / "episodes.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    return {(r["scenario"], r["setting"], r["planner"], r["episode"]): r for r in rows}


def _without_timing(rows: dict[tuple[str, ...], dict[str, str]]) -> dict:
    return {k: {c: v for c, v in r.items() if c not in TIMING} for k, r in rows.items()}


def _fits(out: Path) -> dict:
    fits = json.loads((out / "hyperparameter_fit.json").read_text())
    return {k: {f: v for f, v in fit.items() if f != "wall_time"} for k, fit in fits.items()}


@pytest.fixture(scope="module")
def pool_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("pool") / "quick"
    assert main(["run", "quick", "--workers", "2", "--out", str(out), *RUN_ARGS]) == 0
    return out


def _driver(cluster: LoopbackCluster, out: Path, log: Path) -> Process:
    return Process([sys.executable, "-m", "stipp_planner.experiments", "run", "quick",
                    "--engine", "dask", "--address", cluster.address, "--out", out, *RUN_ARGS],
                   log)


def test_quick_suite_on_dask_equals_the_process_pool(cluster, pool_run, tmp_path,
                                                     capsys) -> None:
    cluster.ensure_workers(2)
    listening = [(p.pid, c.laddr) for p in cluster.processes()
                 for c in p.net_connections(kind="inet") if c.status == psutil.CONN_LISTEN]
    # Scheduler, 2 nannies, 2 workers: each a TCP server; scheduler and workers an HTTP one.
    assert len(listening) >= 5, listening
    assert all(addr.ip == "127.0.0.1" for _, addr in listening), listening

    out = tmp_path / "quick"
    capsys.readouterr()
    assert main(["run", "quick", "--engine", "dask", "--address", cluster.address,
                 "--out", str(out), *RUN_ARGS]) == 0
    assert f"{QUICK_ROWS} computed, 0 already done, 0 failed, 0 missing; 2 workers (dask)" in (
        capsys.readouterr().out)
    with (out / "episodes.csv").open() as fh:
        assert tuple(csv.DictReader(fh).fieldnames) == COLUMNS
    dask_rows, pool_rows = _rows(out), _rows(pool_run)
    assert len(dask_rows) == QUICK_ROWS
    assert _without_timing(dask_rows) == _without_timing(pool_rows)
    assert _fits(out) == _fits(pool_run)
    for r in dask_rows.values():  # the driver wrote every detail the rows point to
        assert json.loads((out / r["detail"]).read_text())["key"][2] == r["planner"]
    runs = json.loads((out / "runs.jsonl").read_text())
    assert (runs["engine"], runs["workers"], runs["retried"]) == ("dask", 2, 0)


def test_ctrl_c_stops_cleanly_and_the_resumed_run_survives_a_killed_worker(
        cluster, pool_run, tmp_path) -> None:
    # One test for both, to run the quick suite once more rather than twice: the run is
    # interrupted on the driver, then resumed, and a worker is killed under the resumed run.
    cluster.ensure_workers(2)
    out = tmp_path / "quick"
    csv_path = out / "episodes.csv"

    def written() -> int:
        return len(csv_path.read_text().splitlines()) - 1 if csv_path.is_file() else 0

    with _driver(cluster, out, tmp_path / "first.log") as driver:
        wait_for(lambda: written() >= 1 or not driver.alive(), 120.0, "the first row")
        assert driver.alive(), (tmp_path / "first.log").read_text()
        rc = driver.interrupt(timeout=30.0)
    log = (tmp_path / "first.log").read_text()
    assert rc == 130, log
    assert "interrupted; finished episodes are in" in log and "Traceback" not in log
    done = written()
    assert 1 <= done < QUICK_ROWS, log
    runs = json.loads((out / "runs.jsonl").read_text())
    assert (runs["interrupted"], runs["computed"]) == (True, done)
    # The driver cancelled what it had left: nothing of it stays on the cluster.
    wait_for(lambda: not any(cluster.client.processing().values()), 60.0,
             "the cluster to drop the interrupted run's tasks")

    name = cluster.alive()[0]
    victim = cluster.worker_address(name)
    taken: list[str] = []

    def victim_busy() -> bool:
        taken[:] = [str(k) for k in cluster.client.processing([victim]).get(victim, [])]
        return bool(taken)

    with _driver(cluster, out, tmp_path / "second.log") as driver:
        wait_for(lambda: victim_busy() or not driver.alive(), 120.0, f"a task on {name}")
        cluster.workers[name].kill()  # SIGKILL to its nanny and worker
        wait_for(lambda: not driver.alive(), 180.0, "the resumed run to finish")
    log = (tmp_path / "second.log").read_text()
    assert driver.popen.returncode == 0, log
    assert f"{QUICK_ROWS - done} computed, {done} already done, 0 failed, 0 missing;" in log
    assert "retried" not in log  # the scheduler ran the lost tasks again, not the driver
    rows = _rows(out)
    assert _without_timing(rows) == _without_timing(_rows(pool_run))
    assert _fits(out) == _fits(pool_run)
    # What the killed worker held when it died is in the results: the other worker ran it.
    prefixes = [f"episode-{'-'.join(k)}-attempt" for k in rows] + [
        f"fit-{fit}-attempt" for fit in _fits(out)]
    assert taken and all(any(t.startswith(p) for p in prefixes) for t in taken), taken
