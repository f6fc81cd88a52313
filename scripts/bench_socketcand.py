#!/usr/bin/env python3
"""Benchmark of the socketcand server in ``omnid run`` on python-can ``virtual``.

Three phases, each a fresh daemon at default rates (about 3,300 frames/s out) for
``--seconds`` (10 s): without the server, with the server and one client reading, and with three
clients reading. The daemon runs in this process on its own thread and precise event loop
(``scripts/bench_daemon.py``'s ``DaemonThread``); the clients are python-can's own
``socketcand`` interface, each in its own process, as robot software would be. A light
in-process host (polling every 5 ms) records every frame the daemon sends, so each client's
frames can be matched one by one (same send timestamp, to the microsecond) and a lost frame
counted.

Figures:
- frames/s each client received, and frames lost (sent by the daemon while the client was
  connected but never received by it);
- CPU, % of one core (per-thread CPU clocks): the daemon's own threads (the tick path), and
  the server's two threads (event loop and bus reader), which share the daemon's process;
- feedback jitter p50/p99/max (daemon side, |interval - 1 ms| between feedback sends).

Usage: .venv/bin/python scripts/bench_socketcand.py [--seconds 10] [--repeat 1]
"""

from __future__ import annotations

import argparse
import logging
import os
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import can  # noqa: E402
from bench_daemon import DAEMON_THREADS, RX_POLL_S, DaemonThread, _config, _thread_cpu_s  # noqa: E402

from omnid.daemon.busio import BusSpec  # noqa: E402
from omnid.daemon.runner import setup_from_config  # noqa: E402
from omnid.socketcand.params import SocketcandParams  # noqa: E402
from omnid.socketcand.service import SocketcandService  # noqa: E402

SERVER_THREADS = ("omnid-socketcand", "omnid-socketcand-rx")
SETTLE_S = 1.0


def client_main(port: int, channel: str, out: str) -> None:
    """A client process: read until stdin closes; save (id, timestamp in us) of every frame."""
    logging.getLogger("can").setLevel(logging.ERROR)
    ids: list[int] = []
    stamps: list[int] = []
    stop = threading.Event()
    threading.Thread(target=lambda: (sys.stdin.read(), stop.set()), daemon=True).start()
    with can.Bus(interface="socketcand", host="127.0.0.1", port=port, channel=channel) as bus:
        print("ready", flush=True)
        while not stop.is_set():
            msg = bus.recv(0.1)
            if msg is not None:
                ids.append(msg.arbitration_id)
                stamps.append(round(msg.timestamp * 1e6))
    np.save(out, np.array([ids, stamps], dtype=np.int64))


class Recorder:
    """The in-process host: every frame the daemon sends, (id, send timestamp in us)."""

    def __init__(self, channel: str) -> None:
        self.bus = can.Bus(interface="virtual", channel=channel)
        self.frames: list[tuple[int, int]] = []
        self.running = True
        self.thread = threading.Thread(target=self._receive, name="bench-rx")
        self.thread.start()

    def _receive(self) -> None:
        while self.running:
            time.sleep(RX_POLL_S)
            while (msg := self.bus.recv(0.0)) is not None:
                self.frames.append((msg.arbitration_id, round(msg.timestamp * 1e6)))

    def close(self) -> None:
        self.running = False
        self.thread.join(2)
        self.bus.shutdown()


def _start_clients(
    n: int, port: int, channel: str, tmp: str
) -> list[tuple[subprocess.Popen[str], str]]:
    clients = []
    for k in range(n):
        out = os.path.join(tmp, f"client{k}.npy")
        cmd = [sys.executable, __file__, "--client", str(port), channel, out]
        proc = subprocess.Popen(cmd, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
        clients.append((proc, out))
    for proc, _ in clients:
        assert proc.stdout is not None and proc.stdout.readline().strip() == "ready"
    return clients


def _stop_clients(clients: list[tuple[subprocess.Popen[str], str]]) -> list[np.ndarray]:
    for proc, _ in clients:
        assert proc.stdin is not None
        proc.stdin.close()
    for proc, _ in clients:
        proc.wait(30)
    return [np.load(out) for _, out in clients]


def _match(sent: np.ndarray, got: np.ndarray, t0_us: int, t1_us: int) -> tuple[int, int]:
    """(frames received in [t0, t1], frames sent in [t0, t1] the client never received).

    A frame is the same when its ID matches and its timestamp is within 1 us (the line carries
    the send timestamp to the microsecond; the float round trip may move the last digit).
    """

    def window(a: np.ndarray) -> np.ndarray:
        return a[:, (a[1] >= t0_us) & (a[1] <= t1_us)]

    rx, tx = window(got), window(sent)
    seen = set(zip(rx[0].tolist(), rx[1].tolist(), strict=True))
    lost = sum(
        not ((i, t) in seen or (i, t - 1) in seen or (i, t + 1) in seen)
        for i, t in zip(tx[0].tolist(), tx[1].tolist(), strict=True)
    )
    return rx.shape[1], lost


def phase(seconds: float, clients: int | None, tag: str) -> dict[str, float]:
    """One daemon; ``clients`` None: no server; else the server and that many clients."""
    channel = f"bench-scd-{tag}"
    setup = setup_from_config(_config(channel, 0))
    service = None
    if clients is not None:
        params = SocketcandParams(listen="127.0.0.1:0")
        service = SocketcandService(params, BusSpec("virtual", channel))
    d = DaemonThread(replace(setup, services=[service] if service else []))
    d.start()
    rec = Recorder(channel)
    with tempfile.TemporaryDirectory() as tmp:
        procs = _start_clients(clients or 0, service.address[1], channel, tmp) if service else []
        time.sleep(SETTLE_S)
        t0_us = round(time.time() * 1e6)
        cpu0, srv0, wall0 = d.cpu_s(), _thread_cpu_s(SERVER_THREADS), time.monotonic()
        time.sleep(seconds)
        wall = time.monotonic() - wall0
        cpu, srv = (d.cpu_s() - cpu0) / wall, (_thread_cpu_s(SERVER_THREADS) - srv0) / wall
        t1_us = round(time.time() * 1e6)
        time.sleep(0.3)  # the clients catch up with the last frames of the window
        results = _stop_clients(procs)
    rec.close()
    counters = d.stop()
    sent = np.array(rec.frames, dtype=np.int64).T
    matched = [_match(sent, got, t0_us, t1_us) for got in results]
    window_s = (t1_us - t0_us) / 1e6
    sent_n = int(((sent[1] >= t0_us) & (sent[1] <= t1_us)).sum())
    return {
        "cpu_pct": cpu * 100.0,
        "server_cpu_pct": srv * 100.0,
        "sent_fps": sent_n / window_s,
        "client_fps": float(np.mean([m[0] for m in matched])) / window_s if matched else np.nan,
        "lost": float(sum(m[1] for m in matched)) if matched else np.nan,
        "dropped": float(service.server.counters()["clients_dropped"]) if service else np.nan,
        "jit_p50": counters["jitter_p50_us"],
        "jit_p99": counters["jitter_p99_us"],
        "jit_max": counters["jitter_max_us"],
        "overruns": counters.get("overruns", 0),
    }


ROWS = [
    ("frames/s sent by the daemon", "sent_fps", "{:.0f}"),
    ("frames/s received, per client", "client_fps", "{:.0f}"),
    ("frames lost (all clients)", "lost", "{:.0f}"),
    ("clients dropped", "dropped", "{:.0f}"),
    ("daemon threads CPU, % of one core", "cpu_pct", "{:.1f}"),
    ("server threads CPU, % of one core", "server_cpu_pct", "{:.1f}"),
    ("feedback jitter p50, us", "jit_p50", "{:.0f}"),
    ("feedback jitter p99, us", "jit_p99", "{:.0f}"),
    ("feedback jitter max, us", "jit_max", "{:.0f}"),
    ("overruns", "overruns", "{:.0f}"),
]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--repeat", type=int, default=1, help="interleaved rounds; medians shown")
    parser.add_argument(
        "--client", nargs=3, metavar=("PORT", "CHANNEL", "OUT"), help=argparse.SUPPRESS
    )
    args = parser.parse_args()
    if args.client:
        client_main(int(args.client[0]), args.client[1], args.client[2])
        return
    logging.basicConfig(level=logging.WARNING)
    columns = {"no server": None, "server, 1 client": 1, "server, 3 clients": 3}
    runs: dict[str, list[dict[str, float]]] = {name: [] for name in columns}
    for r in range(args.repeat):
        for name, n in columns.items():
            runs[name].append(phase(args.seconds, n, f"{r}-{n}"))
    print(
        f"\n{args.seconds:g} s per phase, {args.repeat} round(s), medians; daemon threads: "
        f"{', '.join(DAEMON_THREADS)}; server threads: {', '.join(SERVER_THREADS)}"
    )
    print(f"| | {' | '.join(columns)} |\n|---|" + "---:|" * len(columns))
    for label, key, fmt in ROWS:
        cells = []
        for name in columns:
            values = [run[key] for run in runs[name]]
            value = float(np.median(values))
            cells.append("-" if np.isnan(value) else fmt.format(value))
        print(f"| {label} | {' | '.join(cells)} |")


if __name__ == "__main__":
    main()
