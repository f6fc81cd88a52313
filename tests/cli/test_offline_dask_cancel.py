"""Ctrl+C on ``omnid sweep --dask local:1`` (a child process): exit 130, no traceback, no orphan
worker processes; a local cluster that cannot start is a clean ``omnid sweep: error:``."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

psutil = pytest.importorskip("psutil")
pytest.importorskip("distributed")

SWEEP = ["-m", "omnid", "sweep", "--preset", "none", "--duration", "1", "--no-figure"]


def _descendants(pid: int) -> list[psutil.Process]:
    try:
        return psutil.Process(pid).children(recursive=True)
    except psutil.NoSuchProcess:
        return []


def _alive(proc: psutil.Process) -> bool:
    try:
        return proc.is_running() and proc.status() != psutil.STATUS_ZOMBIE
    except psutil.NoSuchProcess:
        return False


def test_sigint_cancels_a_dask_sweep_and_closes_the_local_cluster(tmp_path: Path) -> None:
    grid = ["--set", "friction.mu_max=0.1:0.5:400", "--set", "robot.mass_kg=12:22:500"]
    child = subprocess.Popen(
        [sys.executable, *SWEEP, *grid, "--dask", "local:1", "--out", str(tmp_path)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        deadline = time.monotonic() + 60
        workers: list[psutil.Process] = []
        while time.monotonic() < deadline and child.poll() is None:
            workers = [p for p in _descendants(child.pid) if _alive(p)]
            if len(workers) >= 2:  # the nanny and its worker process
                break
            time.sleep(0.2)
        assert len(workers) >= 2, "the local cluster's worker did not start"
        time.sleep(3.0)  # chunks submitted and running on the worker
        assert child.poll() is None, "the 200,000-variant sweep ended before the interrupt"
        child.send_signal(signal.SIGINT)
        _, err = child.communicate(timeout=60)
    finally:
        if child.poll() is None:
            child.kill()
            child.communicate()
    assert child.returncode == 130, err
    assert "Traceback" not in err and "omnid sweep: interrupted" in err
    deadline = time.monotonic() + 20
    while time.monotonic() < deadline and any(_alive(p) for p in workers):
        time.sleep(0.2)
    orphans = [p.pid for p in workers if _alive(p)]
    for pid in orphans:
        os.kill(pid, signal.SIGKILL)
    assert not orphans, f"worker processes left running: {orphans}"
    header = (tmp_path / "sweep.csv").read_text(encoding="utf-8").splitlines()[0]
    assert header.startswith("variant,friction.mu_max,robot.mass_kg,rise_time_s")


def test_a_local_cluster_that_cannot_start_is_a_clean_error(tmp_path: Path) -> None:
    not_a_dir = tmp_path / "file"
    not_a_dir.write_text("x", encoding="utf-8")
    env = dict(os.environ, DASK_TEMPORARY_DIRECTORY=str(not_a_dir / "spill"))
    grid = ["--set", "friction.mu_max=0.1:0.5:3"]
    done = subprocess.run(
        [sys.executable, *SWEEP, *grid, "--dask", "local:1", "--out", str(tmp_path / "out")],
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 1
    assert "Traceback" not in done.stderr
    assert "omnid sweep: error: --dask local:1: the local cluster did not start" in done.stderr
