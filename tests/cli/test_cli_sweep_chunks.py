"""Chunked sweeps: rows independent of chunking and of Dask, streamed CSV, sampling, failures."""

from __future__ import annotations

import contextlib
import socket
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from omnid.cli import main
from omnid.offline import chunks
from omnid.offline.sweep_csv import read_sweep_csv

BASE = ["sweep", "--preset", "none", "--duration", "0.3", "--no-figure"]
#: the port a Dask scheduler serves HTTP on unless told otherwise
DASK_DASHBOARD_PORT = 8787
GRID = ["--set", "friction.mu_max=0.2:0.4:3", "--set", "controller.kp=0.03:0.06:3"]


def _sweep(tmp_path: Path, name: str, *extra: str) -> bytes:
    out = tmp_path / name
    assert main([*BASE, *GRID, *extra, "--out", str(out)]) == 0
    return (out / "sweep.csv").read_bytes()


def test_rows_do_not_depend_on_the_chunk_size(tmp_path: Path) -> None:
    whole = _sweep(tmp_path, "whole")
    assert _sweep(tmp_path, "chunked", "--chunk-size", "2") == whole
    keys, cols = read_sweep_csv(tmp_path / "whole" / "sweep.csv")
    assert keys == ["friction.mu_max", "controller.kp"]
    assert cols["variant"].tolist() == list(range(9))


@contextlib.contextmanager
def _port_held(port: int) -> Iterator[None]:
    """Port ``port`` of 127.0.0.1 is taken while inside: by this socket, or already by another."""
    with socket.socket() as held:
        with contextlib.suppress(OSError):  # already taken: by another cluster, say
            held.bind(("127.0.0.1", port))
            held.listen()
        yield


def test_dask_local_cluster_gives_the_rows_of_the_local_run_beside_a_dashboard(
    tmp_path: Path,
) -> None:
    """A local cluster needs no default port: Dask's dashboard port 8787 is held throughout."""
    pytest.importorskip("distributed")
    whole = _sweep(tmp_path, "whole")
    with _port_held(DASK_DASHBOARD_PORT):
        assert _sweep(tmp_path, "dask", "--dask", "local:2", "--chunk-size", "2") == whole


def test_rows_stream_in_variant_order_whatever_order_chunks_finish(tmp_path: Path) -> None:
    from omnid.offline.sweep_csv import SweepCsvWriter

    path = tmp_path / "s.csv"
    with SweepCsvWriter(path, ["a.b"], ["m"]) as w:
        w.add(2, np.array([[2.0], [3.0]]), np.array([[20.0], [30.0]]))
        assert w.rows_written == 0  # held until variants 0..1 are in
        w.skip(0, 1)
        w.add(1, np.array([[1.0]]), np.array([[10.0]]))
        assert w.rows_written == 3
    assert path.read_text() == "variant,a.b,m\n1,1,10\n2,2,20\n3,3,30\n"


def test_latin_hypercube_sampling_is_seeded_and_stratified(tmp_path: Path) -> None:
    sets = ["--set", "friction.mu_max=0.2:0.4", "--set", "encoder.lines_per_rev=400:600"]
    argv = [*BASE, *sets, "--sample", "lhs:8"]
    for name, seed in (("a", "1"), ("b", "1"), ("c", "2")):
        assert main([*argv, "--sample-seed", seed, "--out", str(tmp_path / name)]) == 0
    a, b, c = ((tmp_path / n / "sweep.csv").read_bytes() for n in "abc")
    assert a == b and a != c
    _, cols = read_sweep_csv(tmp_path / "a" / "sweep.csv")
    mu = cols["friction.mu_max"]
    # one sample in each eighth of the range
    assert sorted(np.floor((mu - 0.2) / 0.025).astype(int).tolist()) == list(range(8))
    lines = cols["encoder.lines_per_rev"]
    assert np.all(lines == np.round(lines)) and lines.min() >= 400 and lines.max() <= 600


@pytest.mark.parametrize(
    ("sets", "message"),
    [
        (["--set", "friction.mu_max=0.2:0.4", "--sample", "lhs:4"], None),
        (["--set", "friction.mu_max=0.2:0.4:3", "--sample", "lhs:4"], "no COUNT"),
        (["--set", "friction.mu_max=0.2:0.4"], "needs :COUNT"),
        (["--set", "friction.mu_max=-1:0.4", "--sample", "random:4"], "friction.mu_max = -1"),
        (["--set", "friction.mu_max=0.2:0.4", "--sample", "sobol:4"], "lhs:N or random:N"),
        (["--set", "thermal.limit_c=20:200:3", "--set", "thermal.ambient_c=25:30:2"], "limit_c"),
        (["--set", "friction.mu_max=0.2:0.4:3", "--dask", "local:x"], "local:WORKERS"),
    ],
)
def test_sampling_and_cluster_errors_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], sets: list[str], message: str | None
) -> None:
    code = main([*BASE, *sets, "--out", str(tmp_path)])
    if message is None:
        assert code == 0
    else:
        assert code == 2
        assert message in capsys.readouterr().err


def test_a_chunk_that_fails_twice_is_reported_with_its_parameters(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    real = chunks.run_chunk
    calls: list[int] = []

    def flaky(job: chunks.ChunkJob) -> chunks.ChunkResult:
        calls.append(job.start)
        if job.start == 4 or (job.start == 2 and calls.count(2) == 1):
            raise RuntimeError("worker lost")
        return real(job)

    monkeypatch.setattr(chunks, "run_chunk", flaky)
    out = tmp_path / "f"
    assert main([*BASE, *GRID, "--chunk-size", "2", "--out", str(out)]) == 1
    assert calls.count(2) == 2 and calls.count(4) == 2  # retried once each
    err = capsys.readouterr().err
    assert "variants 4..5" in err and "worker lost" in err
    _, cols = read_sweep_csv(out / "sweep.csv")
    assert cols["variant"].tolist() == [0, 1, 2, 3, 6, 7, 8]
    failed = (out / "sweep_failed.csv").read_text().splitlines()
    assert failed == ["variant,friction.mu_max,controller.kp", "4,0.3,0.045", "5,0.3,0.06"]
