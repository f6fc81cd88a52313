#!/usr/bin/env python3
"""Benchmark of ``omnid run`` on python-can ``virtual``: CPU, feedback jitter, command latency.

Two phases side by side, each with a fresh daemon at default rates for ``--seconds`` (10 s):
without foreign traffic, and with a flood of ``--flood-fps`` (8,000) foreign frames/s (a full
1 Mbit/s bus). The daemon runs in this process (``virtual`` is in-process only) on its own
thread and precise event loop; the host side runs on other threads and is kept light: its
receiver polls every 5 ms rather than blocking, so daemon sends do not wake it (timing uses the
bus's send timestamps). A third column, "floor", is an empty 1 kHz tick on the same kind of
event loop: what this machine charges for waking up 1000 times a second.

Figures:
- CPU: per-thread CPU clocks (``pthread_getcpuclockid``) of the daemon's threads only (event
  loop thread + bus reader thread, if any) over wall time, % of one core. The host's threads
  (receiver, flood sender, main) are shown on their own row. Each daemon send to the virtual bus
  copies the frame for the host (``deepcopy``) on the daemon's thread: that bus cost is included
  in the total and also shown on its own (thread CPU time inside ``VirtualBus.send``).
- Wake-up lateness (floor only): loop time at the start of a tick minus its deadline.
- Jitter: |interval - 1 ms| between consecutive feedback sends, daemon side (send instant) and
  host side (the virtual bus's send timestamps of MC1_Feedback).
- Command-to-effect latency: every 100 ms the host flips node 1's set speed between +1000 and
  -1000 rpm. The controller has taken the new setpoint when the Current of MC1_Feedback has the
  sign of the new direction with |I| > 1 A (the PI output reverses on the first tick that uses
  it); latency = that frame's send time - the command's send time. A command with no such frame
  before the next one is counted lost.

A fourth column, "cia402 pv 1 kHz", runs ``--profile cia402`` in real time under a CANopen master
that sends, every 1 ms, a SYNC then RPDO1 (controlword, target velocity) to the three drives; a
fifth, "csp 1 kHz", the same in cyclic synchronous position (RPDO1 remapped by SDO to
controlword and target position 0x607A, a new target every cycle):
the daemon's CPU, the SYNC-to-TPDO latency (send time of the SYNC to that of the sixth default
TPDO answering it: TPDO1 and TPDO2 of three nodes) and RPDOs lost (sent - handled).

With ``--robots N`` (N > 1) the columns are instead: one robot, a team of N robots (one daemon,
``[team]`` robots r1..rN each on its own virtual channel, a host per channel flipping its node
1 as above), and the floor; added rows: frames/s out, CPU per robot. The team's bus CPU is not
sampled (a team opens its buses itself): its row shows "-". Jitter is the worst robot's.

``--cia402-only`` runs just the two cia402 columns; ``--set SECTION.KEY=VALUE`` (repeatable)
overrides a key for every daemon, e.g. ``--set daemon.rt_priority=10`` (old against new in
one run: call the script twice in turn).
The SYNC-to-TPDO figure is taken on the host's receiving thread in this process: it includes
that thread's wait for the interpreter lock, which a master in its own process does not share.

Usage: .venv/bin/python scripts/bench_daemon.py [--seconds 10] [--flood-fps 8000] [--rt-priority N]
       [--robots N] [--cia402-only] [--set SECTION.KEY=VALUE]
"""

from __future__ import annotations

import argparse
import asyncio
import os
import random
import struct
import threading
import time
from dataclasses import replace
from typing import Any

import can
import numpy as np
from can.interfaces.virtual import VirtualBus

from omnid.config import load_config
from omnid.daemon.clock import new_event_loop, set_realtime_priority
from omnid.daemon.core import Daemon
from omnid.daemon.runner import setup_from_config

FLIP_PERIOD_S = 0.1
RX_POLL_S = 0.005
SPEED_RPM = 1000.0


#: ``--set`` items, applied to every phase's daemon
EXTRA_SETS: list[str] = []


def _config(channel: str, rt_priority: int) -> Any:
    # the window holds the whole run (percentiles are taken once, at the end: the status
    # loop computes none with no notify socket and no debug log)
    sets = [
        'bus.interface="virtual"',
        f'bus.channel="{channel}"',
        "daemon.jitter_window=100000",
        f"daemon.rt_priority={rt_priority}",
        *EXTRA_SETS,
    ]
    return load_config(preset=None, files=[], env={}, sets=sets)


def _thread_cpu_s(names: tuple[str, ...]) -> float:
    total = 0.0
    for t in threading.enumerate():
        if t.name in names and t.ident is not None and t.is_alive():
            total += time.clock_gettime(time.pthread_getcpuclockid(t.ident))
    return total


DAEMON_THREADS = ("bench-daemon", "omnid-can-rx")
HOST_THREADS = ("MainThread", "bench-rx", "bench-flood")


class TimedVirtualBus(VirtualBus):
    """The daemon's virtual bus with ``--set daemon.fast_path=false`` (python-can's send), the
    thread CPU time spent in ``send`` sampled: python-can copies every frame for each receiver
    (``deepcopy``), a cost of this in-process bus that a SocketCAN send does not have. One send
    in ``SAMPLE`` is timed (a thread CPU clock read is a system call) and the total estimated as
    ``timed * sends / timed sends``. With the fast path (the default) the daemon puts frames on
    the channel itself, so its bus is a plain ``VirtualBus`` and that row shows ``-``."""

    SAMPLE = 8
    sends = 0
    timed = 0
    timed_cpu_s = 0.0

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        cls = TimedVirtualBus
        cls.sends += 1
        if cls.sends % cls.SAMPLE:
            super().send(msg, timeout)
            return
        t0 = time.thread_time()
        try:
            super().send(msg, timeout)
        finally:
            cls.timed_cpu_s += time.thread_time() - t0
            cls.timed += 1

    @classmethod
    def estimate_cpu_s(cls) -> float:
        """Estimated CPU seconds spent in all sends so far."""
        return cls.timed_cpu_s * cls.sends / cls.timed if cls.timed else 0.0


def fast_path(cfg: Any) -> bool:
    """``daemon.fast_path`` of a benchmark's configuration."""
    from omnid.daemon.params import DaemonParams

    return bool(cfg.build(DaemonParams).fast_path)


def daemon_bus(channel: str, fast: bool) -> VirtualBus:
    """The daemon's bus: timed when python-can's send is in use (``daemon.fast_path=false``)."""
    return VirtualBus(channel=channel) if fast else TimedVirtualBus(channel=channel)


def bus_split(cpu: float, bus_cpu: float, fast: bool) -> dict[str, float]:
    """The python-can send share of the daemon's CPU, when it was measured."""
    if fast:
        return {}
    return {"bus_cpu_pct": bus_cpu * 100.0, "own_cpu_pct": (cpu - bus_cpu) * 100.0}


class DaemonThread:
    """The daemon on its own thread and loop; CPU time of its threads measured."""

    def __init__(self, setup: Any) -> None:
        self.setup = setup
        self.daemon: Daemon | None = None
        self.counters: dict[str, float] = {}
        self.thread = threading.Thread(target=self._main, name="bench-daemon")
        self._stop: asyncio.Event | None = None
        self._loop: asyncio.AbstractEventLoop | None = None

    def _main(self) -> None:
        loop = self._loop = new_event_loop(True)
        self._stop = asyncio.Event()
        self.daemon = Daemon(self.setup)
        self.counters = loop.run_until_complete(self.daemon.run(self._stop))
        loop.run_until_complete(loop.shutdown_default_executor())
        loop.close()

    def start(self) -> None:
        self.thread.start()
        while not (self.daemon and self.daemon.transports[0].attached and self.daemon._ready):
            time.sleep(0.01)

    def cpu_s(self) -> float:
        """CPU seconds of the daemon's threads so far."""
        return _thread_cpu_s(DAEMON_THREADS)

    def tx_frames(self) -> float:
        """Frames the daemon has sent so far (its counter, read across threads)."""
        assert self.daemon is not None
        return float(self.daemon.counters.get("tx_frames"))

    def stop(self) -> dict[str, float]:
        assert self._loop is not None and self._stop is not None
        self._loop.call_soon_threadsafe(self._stop.set)
        self.thread.join(10)
        return self.counters


class Host:
    """Robot software: records node 1's feedback, flips its set speed, optionally floods."""

    def __init__(self, channel: str, flood_fps: int) -> None:
        # one host bus (sends from two threads, receives on a third): each daemon frame is
        # copied once, as for a single robot computer on the bus
        self.bus = can.Bus(interface="virtual", channel=channel)
        self.flood_fps = flood_fps
        self.feedback: list[tuple[float, int]] = []  # (send time, current mA) of MC1_Feedback
        self.commands: list[tuple[float, float]] = []  # (send time, rpm)
        self.flood_sent = 0
        self.running = True
        self._threads = [threading.Thread(target=self._receive, name="bench-rx")]
        if flood_fps:
            self._threads.append(threading.Thread(target=self._flood, name="bench-flood"))

    def start(self) -> None:
        for t in self._threads:
            t.start()

    def _receive(self) -> None:
        # Polls every RX_POLL_S instead of blocking in recv(): a blocked receiver makes every
        # daemon send wake this thread and hand the GIL over (a cost of the in-process bus and
        # of sharing one interpreter, not of the daemon). Timing uses the send timestamps that
        # the virtual bus stamps, so polling changes no figure.
        recv = self.bus.recv
        while self.running:
            time.sleep(RX_POLL_S)
            while (msg := recv(0.0)) is not None:
                if msg.arbitration_id == 0x181:
                    self.feedback.append((msg.timestamp, struct.unpack_from("<h", msg.data, 6)[0]))

    def _flood(self) -> None:
        rng = random.Random(7)
        per_ms = self.flood_fps / 1000.0
        owed = 0.0
        next_t = time.monotonic()
        while self.running:
            owed += per_ms
            while owed >= 1.0:
                data = rng.randbytes(8)
                msg = can.Message(
                    arbitration_id=rng.randrange(0x100, 0x180), data=data, is_extended_id=False
                )
                self.bus.send(msg)
                self.flood_sent += 1
                owed -= 1.0
            next_t += 0.001
            time.sleep(max(0.0, next_t - time.monotonic()))

    def command(self, counter: int, rpm: float) -> None:
        for node in (1, 2, 3):
            value = rpm if node == 1 else 0.0
            data = struct.pack("<iBBxx", round(value * 10), 1, counter & 0xFF)
            msg = can.Message(arbitration_id=0x200 + node, data=data, is_extended_id=False)
            t = time.time()
            self.bus.send(msg)
            if node == 1:
                self.commands.append((t, rpm))

    def close(self) -> None:
        self.running = False
        for t in self._threads:
            t.join(2)
        self.bus.shutdown()


def latencies(host: Host) -> tuple[list[float], int]:
    """Command-to-effect latencies (s) and the number of commands without effect."""
    fb_t = np.array([t for t, _ in host.feedback])
    fb_i = np.array([i for _, i in host.feedback])
    out, lost = [], 0
    cmds = host.commands[1:]  # the first command starts from rest
    for k, (t_cmd, rpm) in enumerate(cmds):
        t_end = cmds[k + 1][0] if k + 1 < len(cmds) else t_cmd + FLIP_PERIOD_S
        sel = (
            (fb_t >= t_cmd)
            & (fb_t < t_end)
            & (np.sign(fb_i) == np.sign(rpm))
            & (np.abs(fb_i) > 1000)
        )
        hits = np.nonzero(sel)[0]
        if hits.size:
            out.append(float(fb_t[hits[0]] - t_cmd))
        else:
            lost += 1
    return out, lost


def phase(
    seconds: float, flood_fps: int, rt_priority: int, tag: str, robots: int = 1
) -> dict[str, float]:
    channel = f"bench-{tag}"
    cfg = _config(channel, rt_priority)
    channels = [channel]
    if robots > 1:
        from omnid.config.team import TeamEntry

        channels = [f"{channel}-{i}" for i in range(1, robots + 1)]
        # apart on the field, so that a world (--set field.preset=msl) can hold them
        cfg = cfg.with_team(
            [
                TeamEntry(f"r{i}", ch, {"robot.start_x_m": 1.0 * i - robots / 2})
                for i, ch in enumerate(channels, 1)
            ]
        )
    setup = replace(setup_from_config(cfg), services=())
    if robots == 1:
        setup = replace(setup, bus_factory=lambda: daemon_bus(channel, fast_path(cfg)))
    d = DaemonThread(setup)
    d.start()
    hosts = [Host(ch, flood_fps if i == 0 else 0) for i, ch in enumerate(channels)]
    for host in hosts:
        host.start()
    time.sleep(0.5)  # settle
    cpu0, host0, wall0 = d.cpu_s(), _thread_cpu_s(HOST_THREADS), time.monotonic()
    bus0 = TimedVirtualBus.estimate_cpu_s()
    tx0 = d.tx_frames()
    n_fb0 = len(hosts[0].feedback)
    counter, t_next = 0, time.monotonic()
    while time.monotonic() - wall0 < seconds:
        for host in hosts:
            host.command(counter, SPEED_RPM if counter % 2 == 0 else -SPEED_RPM)
        counter += 1
        t_next += FLIP_PERIOD_S
        time.sleep(max(0.0, t_next - time.monotonic()))
    wall = time.monotonic() - wall0
    cpu, host_cpu = (d.cpu_s() - cpu0) / wall, (_thread_cpu_s(HOST_THREADS) - host0) / wall
    bus_cpu = (TimedVirtualBus.estimate_cpu_s() - bus0) / wall
    tx_fps = (d.tx_frames() - tx0) / wall
    host = hosts[0]
    host_fb = np.array([t for t, _ in host.feedback[n_fb0:]])
    for h in hosts:
        h.close()  # the flood stops before the daemon, so every flood frame is accounted for
    time.sleep(0.2)
    counters = d.stop()
    lat, lost = [], 0
    for h in hosts:
        h_lat, h_lost = latencies(h)
        lat += h_lat
        lost += h_lost
    host_jit = np.abs(np.diff(host_fb) - 0.001) * 1e6
    lat_ms = np.array(lat) * 1e3 if lat else np.array([np.nan])
    out = {} if robots == 1 else {"cpu_per_robot_pct": cpu * 100.0 / robots}
    return out | {
        "tx_fps": tx_fps,
        "cpu_pct": cpu * 100.0,
        "host_cpu_pct": host_cpu * 100.0,
        **(bus_split(cpu, bus_cpu, fast_path(cfg)) if robots == 1 else {}),
        "jit_p50": counters["jitter_p50_us"],
        "jit_p99": counters["jitter_p99_us"],
        "jit_max": counters["jitter_max_us"],
        "host_p50": float(np.percentile(host_jit, 50)),
        "host_p99": float(np.percentile(host_jit, 99)),
        "host_max": float(host_jit.max()),
        "overruns": counters.get("overruns", 0),
        "missed": counters.get("missed_ticks", 0),
        "lat_p50": float(np.percentile(lat_ms, 50)),
        "lat_p99": float(np.percentile(lat_ms, 99)),
        "lat_max": float(np.max(lat_ms)),
        "commands": sum(len(h.commands) - 1 for h in hosts),
        "lost": lost,
        "rx_cmd": counters.get("node.rx_command", 0),
        "sent_cmd": sum(3 * len(h.commands) for h in hosts),
        "flood": host.flood_sent,
        "rx_overflow": counters.get("rx_overflow", 0),
        "foreign": counters.get("node.foreign", 0),
    }


def _sdo_write(index: int, sub: int, value: int, size: int) -> bytes:
    """An expedited SDO download request of ``size`` bytes (CiA 301: 0x2F, 0x2B, 0x27, 0x23)."""
    command = {1: 0x2F, 2: 0x2B, 3: 0x27, 4: 0x23}[size]
    data = value.to_bytes(size, "little", signed=value < 0)
    return bytes([command, index & 0xFF, index >> 8, sub]) + data.ljust(4, b"\0")


#: csp: RPDO1 remapped (pre-operational, CiA 301's order) to controlword + target position
CSP_SETUP = (
    (0x1400, 1, 0x80000200, 4),  # RPDO1 invalid (bit 31) while it is remapped; + node below
    (0x1600, 0, 0, 1),
    (0x1600, 1, 0x60400010, 4),
    (0x1600, 2, 0x607A0020, 4),
    (0x1600, 0, 2, 1),
    (0x1400, 1, 0x00000200, 4),  # valid again
    (0x6060, 0, 8, 1),  # cyclic synchronous position
)


class CanopenHost:
    """A CANopen master at 1 kHz: SYNC then RPDO1 to the three drives each cycle; TPDOs kept.

    ``mode`` "pv": RPDO1 is controlword + target velocity (the EDS default), +-1000 rpm flipped
    every 100 ms; "csp": RPDO1 remapped to controlword + target position, a triangle of
    +-1000 rpm (33 increments per cycle) turning every 100 ms.
    """

    TPDO_IDS = frozenset((0x181, 0x182, 0x183, 0x281, 0x282, 0x283))

    def __init__(self, channel: str, mode: str = "pv") -> None:
        self.mode = mode
        self.bus = can.Bus(interface="virtual", channel=channel)
        self.syncs: list[float] = []  # send times of the SYNCs
        self.tpdos: list[float] = []  # send times of the TPDOs
        self.rpdos_sent = 0
        self.running = True
        self._threads = [
            threading.Thread(target=self._receive, name="bench-rx"),
            threading.Thread(target=self._cycle, name="bench-flood"),
        ]

    def send(self, can_id: int, data: bytes) -> float:
        t = time.time()
        self.bus.send(can.Message(arbitration_id=can_id, data=data, is_extended_id=False))
        return t

    def enable(self) -> None:
        """(csp: remap RPDO1 by SDO and set mode 8,) NMT start all, then shutdown and enable
        operation on RPDO1."""
        if self.mode == "csp":
            for index, sub, value, size in CSP_SETUP:
                for node in (1, 2, 3):
                    v = value + node if index == 0x1400 else value  # COB-ID 0x200 + node
                    self.send(0x600 + node, _sdo_write(index, sub, v, size))
                time.sleep(0.01)
        self.send(0x000, b"\x01\x00")
        for cw in (0x06, 0x0F):
            for node in (1, 2, 3):
                self.send(0x200 + node, struct.pack("<Hi", cw, 0))
                self.rpdos_sent += 1
            time.sleep(0.01)

    def start(self) -> None:
        for t in self._threads:
            t.start()

    def _receive(self) -> None:
        recv = self.bus.recv
        while self.running:
            time.sleep(RX_POLL_S)
            while (msg := recv(0.0)) is not None:
                if msg.arbitration_id in self.TPDO_IDS:
                    self.tpdos.append(msg.timestamp)

    def _cycle(self) -> None:
        next_t, k, position = time.monotonic(), 0, 0
        while self.running:
            self.syncs.append(self.send(0x080, b""))
            rpm = 1000 if (k // 100) % 2 == 0 else -1000  # flip every 100 ms
            position += round(rpm / 60 * 2000 / 1000)  # increments per 1 ms cycle
            value = position if self.mode == "csp" else rpm
            for node in (1, 2, 3):
                self.send(0x200 + node, struct.pack("<Hi", 0x0F, value))
            self.rpdos_sent += 3
            k += 1
            next_t += 0.001
            time.sleep(max(0.0, next_t - time.monotonic()))

    def close(self) -> None:
        self.running = False
        for t in self._threads:
            t.join(2)
        self.bus.shutdown()


def sync_latencies(host: CanopenHost, first: int) -> tuple[list[float], int]:
    """SYNC to the last of its six TPDOs, s, for the SYNCs from index ``first`` on.

    Every SYNC in operational is answered by six TPDOs, in order: the answer to SYNC i is
    TPDOs 6 i .. 6 i + 5. Also returns how many TPDOs are missing overall.
    """
    tpdo = host.tpdos
    answered = min(len(host.syncs), len(tpdo) // 6)
    out = [tpdo[6 * i + 5] - host.syncs[i] for i in range(first, answered)]
    return out, 6 * len(host.syncs) - len(tpdo)


def cia402_phase(seconds: float, rt_priority: int, mode: str = "pv") -> dict[str, float]:
    """The CiA 402 profile in real time, driven by a 1 kHz SYNC (``mode`` of CanopenHost)."""
    channel = f"bench-cia402-{mode}"
    cfg = _config(channel, rt_priority).override({"protocol.profile": "cia402"}, "bench")
    setup = setup_from_config(cfg)
    setup = replace(setup, services=(), bus_factory=lambda: daemon_bus(channel, fast_path(cfg)))
    d = DaemonThread(setup)
    d.start()
    host = CanopenHost(channel, mode)
    host.enable()
    host.start()
    time.sleep(0.5)  # settle
    cpu0, host0, wall0 = d.cpu_s(), _thread_cpu_s(HOST_THREADS), time.monotonic()
    bus0 = TimedVirtualBus.estimate_cpu_s()
    rpdo0, n_sync0 = host.rpdos_sent, len(host.syncs)
    time.sleep(seconds)
    wall = time.monotonic() - wall0
    cpu, host_cpu = (d.cpu_s() - cpu0) / wall, (_thread_cpu_s(HOST_THREADS) - host0) / wall
    bus_cpu = (TimedVirtualBus.estimate_cpu_s() - bus0) / wall
    host.close()
    time.sleep(0.2)
    counters = d.stop()
    lat, short = sync_latencies(host, n_sync0)
    lat_ms = np.array(lat) * 1e3 if lat else np.array([np.nan])
    return {
        "cpu_pct": cpu * 100.0,
        "host_cpu_pct": host_cpu * 100.0,
        **bus_split(cpu, bus_cpu, fast_path(cfg)),
        "overruns": counters.get("overruns", 0),
        "missed": counters.get("missed_ticks", 0),
        "sync_p50": float(np.percentile(lat_ms, 50)),
        "sync_p99": float(np.percentile(lat_ms, 99)),
        "sync_max": float(np.max(lat_ms)),
        "syncs": len(host.syncs) - n_sync0,
        "short": short,
        "rpdo_sent": host.rpdos_sent,
        "rpdo_rx": counters.get("node.rx_rpdo", 0),
        "rpdo_lost": host.rpdos_sent - counters.get("node.rx_rpdo", 0),
        "rx_overflow": counters.get("rx_overflow", 0),
        "rpdo_window": host.rpdos_sent - rpdo0,
        "sdo_aborts": counters.get("sdo_aborts", 0),
        "rejected_op_mode": counters.get("node.rejected_op_mode", 0),
    }


def floor(seconds: float, rt_priority: int) -> dict[str, float]:
    """An empty 1 kHz ``call_at`` tick on the daemon's kind of loop: CPU, lateness, jitter."""
    out: dict[str, float] = {}

    def main() -> None:
        loop = new_event_loop(True)
        set_realtime_priority(rt_priority)
        done: asyncio.Future[None] = loop.create_future()
        late: list[float] = []
        state = {"deadline": loop.time() + 0.5}  # settle, as the daemon phases do

        def tick() -> None:
            now = loop.time()
            late.append(now - state["deadline"])
            state["deadline"] += 0.001
            if len(late) < 1000 * seconds:
                loop.call_at(state["deadline"], tick)
            elif not done.done():
                done.set_result(None)

        loop.call_at(state["deadline"], tick)
        loop.run_until_complete(asyncio.sleep(0.5))
        cpu0, wall0 = time.thread_time(), time.monotonic()
        loop.run_until_complete(done)
        out["cpu_pct"] = 100.0 * (time.thread_time() - cpu0) / (time.monotonic() - wall0)
        loop.close()
        lat = np.array(late) * 1e6
        jit = np.abs(np.diff(lat))  # |interval - 1 ms|, as the daemon's jitter
        out.update(
            wake_p50=float(np.percentile(lat, 50)),
            wake_p99=float(np.percentile(lat, 99)),
            jit_p50=float(np.percentile(jit, 50)),
            jit_p99=float(np.percentile(jit, 99)),
            jit_max=float(jit.max()),
        )

    t = threading.Thread(target=main, name="bench-floor")
    t.start()
    t.join()
    return out


def pressure() -> str:
    try:
        with open("/proc/pressure/cpu") as f:
            some = f.readline().split()[1]
        return f"{some} (/proc/pressure/cpu), load {os.getloadavg()[0]:.2f}"
    except OSError:
        return f"load {os.getloadavg()[0]:.2f}"


ROWS: list[tuple[str, Any, str]] = [
    ("frames/s out", "tx_fps", "{:.0f}"),
    ("daemon CPU, % of one core", "cpu_pct", "{:.1f}"),
    ("  per robot", "cpu_per_robot_pct", "{:.1f}"),
    ("  of which in python-can virtual send", "bus_cpu_pct", "{:.1f}"),
    ("  daemon's own (the rest)", "own_cpu_pct", "{:.1f}"),
    ("host threads CPU, % (not counted above)", "host_cpu_pct", "{:.1f}"),
    ("tick wake-up lateness p50, us", "wake_p50", "{:.0f}"),
    ("tick wake-up lateness p99, us", "wake_p99", "{:.0f}"),
    ("feedback jitter p50, us (daemon)", "jit_p50", "{:.0f}"),
    ("feedback jitter p99, us (daemon)", "jit_p99", "{:.0f}"),
    ("feedback jitter max, us (daemon)", "jit_max", "{:.0f}"),
    ("feedback jitter p50, us (host)", "host_p50", "{:.0f}"),
    ("feedback jitter p99, us (host)", "host_p99", "{:.0f}"),
    ("feedback jitter max, us (host)", "host_max", "{:.0f}"),
    ("overruns / missed ticks", ("overruns", "missed"), "{:.0f} / {:.0f}"),
    ("command-to-effect p50, ms", "lat_p50", "{:.2f}"),
    ("command-to-effect p99, ms", "lat_p99", "{:.2f}"),
    ("command-to-effect max, ms", "lat_max", "{:.2f}"),
    ("speed flips / without effect", ("commands", "lost"), "{:.0f} / {:.0f}"),
    ("command frames sent / handled", ("sent_cmd", "rx_cmd"), "{:.0f} / {:.0f}"),
    ("flood frames sent / counted foreign", ("flood", "foreign"), "{:.0f} / {:.0f}"),
    ("receive-buffer drops", "rx_overflow", "{:.0f}"),
    ("cia402: SYNC-to-last-TPDO p50, ms", "sync_p50", "{:.2f}"),
    ("cia402: SYNC-to-last-TPDO p99, ms", "sync_p99", "{:.2f}"),
    ("cia402: SYNC-to-last-TPDO max, ms", "sync_max", "{:.2f}"),
    ("cia402: SYNCs / TPDOs missing", ("syncs", "short"), "{:.0f} / {:.0f}"),
    (
        "cia402: RPDOs sent / handled / lost",
        ("rpdo_sent", "rpdo_rx", "rpdo_lost"),
        "{:.0f} / {:.0f} / {:.0f}",
    ),
    ("cia402: SDO aborts / modes refused", ("sdo_aborts", "rejected_op_mode"), "{:.0f} / {:.0f}"),
]


def _cell(r: dict[str, float], key: Any, fmt: str) -> str:
    keys = key if isinstance(key, tuple) else (key,)
    if any(k not in r for k in keys):
        return "-"
    return fmt.format(*(r[k] for k in keys))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--flood-fps", type=int, default=8000)
    ap.add_argument("--rt-priority", type=int, default=0, help="daemon.rt_priority (SCHED_FIFO)")
    ap.add_argument("--robots", type=int, default=1, help="N > 1: 1 robot, a team of N, floor")
    ap.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="SECTION.KEY=VALUE",
        help="a configuration override for every daemon (TOML value, as omnid run --set)",
    )
    ap.add_argument("--cia402-only", action="store_true", help="only the two cia402 columns")
    args = ap.parse_args()
    EXTRA_SETS.extend(args.set)
    if args.robots > 1:
        team(args)
        return
    if args.cia402_only:
        cia402_only(args)
        return
    results = []
    for tag, fps in (("quiet", 0), ("flood", args.flood_fps)):
        print(f"phase {tag}: {args.seconds:g} s, machine {pressure()}", flush=True)
        results.append(phase(args.seconds, fps, args.rt_priority, tag))
    print(f"phase floor: {args.seconds:g} s, machine {pressure()}", flush=True)
    results.append(floor(args.seconds, args.rt_priority))
    for mode in ("pv", "csp"):
        print(f"phase cia402 {mode}: {args.seconds:g} s, machine {pressure()}", flush=True)
        results.append(cia402_phase(args.seconds, args.rt_priority, mode))
    heads = ("no flood", f"flood {args.flood_fps}/s", "floor", "cia402 pv 1 kHz", "csp 1 kHz")
    print(f"\n{'':42s}{heads[0]:>12s}{heads[1]:>14s}{heads[2]:>10s}{heads[3]:>22s}{heads[4]:>22s}")
    for label, key, fmt in ROWS:
        cells = [_cell(r, key, fmt) for r in results]
        print(
            f"{label:42s}{cells[0]:>12s}{cells[1]:>14s}{cells[2]:>10s}{cells[3]:>22s}"
            f"{cells[4]:>22s}"
        )
    print(
        "\nCPU: per-thread CPU clocks of the daemon's threads only; floor: an empty 1 kHz tick "
        "on the same event loop (this machine's wake-up cost)."
    )


def cia402_only(args: argparse.Namespace) -> None:
    """``--cia402-only``: the pv and csp columns."""
    results = []
    for mode in ("pv", "csp"):
        print(f"phase cia402 {mode}: {args.seconds:g} s, machine {pressure()}", flush=True)
        results.append(cia402_phase(args.seconds, args.rt_priority, mode))
    print(f"\n{'':42s}{'cia402 pv 1 kHz':>22s}{'csp 1 kHz':>22s}")
    for label, key, fmt in ROWS:
        cells = [_cell(r, key, fmt) for r in results]
        if any(c != "-" for c in cells):
            print(f"{label:42s}{cells[0]:>22s}{cells[1]:>22s}")


def team(args: argparse.Namespace) -> None:
    """``--robots N``: one robot, a team of N (no flood), the floor; side by side."""
    results = []
    for tag, n in (("one", 1), ("team", args.robots)):
        print(f"phase {tag} ({n} robot(s)): {args.seconds:g} s, machine {pressure()}", flush=True)
        results.append(phase(args.seconds, 0, args.rt_priority, tag, n))
    print(f"phase floor: {args.seconds:g} s, machine {pressure()}", flush=True)
    results.append(floor(args.seconds, args.rt_priority))
    heads = ("1 robot", f"{args.robots} robots", "floor")
    print(f"\n{'':42s}{heads[0]:>12s}{heads[1]:>14s}{heads[2]:>10s}")
    for label, key, fmt in ROWS:
        cells = [_cell(r, key, fmt) for r in results]
        if all(c == "-" for c in cells):
            continue
        print(f"{label:42s}{cells[0]:>12s}{cells[1]:>14s}{cells[2]:>10s}")
    one, many = (r["jit_p99"] / results[2]["jit_p99"] for r in results[:2])
    print(
        f"\nfeedback jitter p99 against the floor's: 1 robot {one:.2f}x, "
        f"{args.robots} robots {many:.2f}x (worst robot)"
    )


if __name__ == "__main__":
    main()
