#!/usr/bin/env python3
"""Benchmark the protocol codec: decode and encode ns/frame, omnid's compiled codec vs cantools.

Usage: .venv/bin/python scripts/bench_protocol.py [--frames N]

Frames: a realistic mix (per-node command, feedback, status, request) of the shipped omnid.dbc
(struct path) and of tests/protocol/data/acme.dbc (big-endian, odd widths: shift/mask path).
cantools' generic path is ``Database.decode_message(frame_id, data)`` and
``Message.encode(dict)``, i.e. what a program without a compiled codec would call per frame.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import cantools

from omnid.config import load_config
from omnid.protocol import CanFrame, Protocol, ProtocolParams, load_default_protocol, load_protocol

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "tests" / "protocol" / "data"


def _time_ns(fn: Callable[[], object], count: int) -> float:
    """Best-of-3 mean ns per call of ``fn`` (a batch of frames counts as len(batch) calls)."""
    best = float("inf")
    for _ in range(3):
        t0 = time.perf_counter_ns()
        fn()
        best = min(best, (time.perf_counter_ns() - t0) / count)
    return best


def _bench(
    label: str, proto: Protocol, db: Any, payloads: list[tuple[int, str]], rounds: int
) -> None:
    frames = [CanFrame(i, bytes.fromhex(p)) for i, p in payloads] * rounds
    typed = [proto.decode(f) for f in frames]
    messages = [db.get_message_by_frame_id(f.can_id) for f in frames]
    dicts = [m.decode(f.data) for m, f in zip(messages, frames, strict=True)]
    n = len(frames)
    decode, dec_db = proto.decode, db.decode_message
    ours_dec = _time_ns(lambda: [decode(f) for f in frames], n)
    theirs_dec = _time_ns(lambda: [dec_db(f.can_id, f.data) for f in frames], n)
    encode = proto.encode
    ours_enc = _time_ns(lambda: [encode(t) for t in typed], n)  # type: ignore[arg-type]
    pairs = list(zip(messages, dicts, strict=True))
    theirs_enc = _time_ns(lambda: [m.encode(d) for m, d in pairs], n)
    print(
        f"{label:<28} decode {ours_dec:7.0f} ns/frame (cantools {theirs_dec:7.0f}, "
        f"x{theirs_dec / ours_dec:4.1f})   encode {ours_enc:7.0f} ns/frame "
        f"(cantools {theirs_enc:7.0f}, x{theirs_enc / ours_enc:4.1f})"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=40000, help="frames per measurement")
    args = parser.parse_args()
    default = load_default_protocol()
    default_db = cantools.database.load_file(ROOT / "omnid" / "protocol" / "omnid.dbc")
    mix = [
        (0x201, "E803000001050000"),
        (0x182, "C01DFEFF48F4C409"),
        (0x283, "03513930C05DFB2A"),
        (0x601, "230100000000003F"),
    ]
    _bench("omnid.dbc (struct path)", default, default_db, mix, args.frames // len(mix))
    feedback = [(0x181, "10270000E803F401")]
    _bench("omnid.dbc Feedback only", default, default_db, feedback, args.frames)
    cfg = load_config(
        preset=None, files=[DATA / "acme.toml"], env={}, sets=[f"protocol.dbc={DATA / 'acme.dbc'}"]
    )
    acme = load_protocol(cfg.build(ProtocolParams))
    acme_db = cantools.database.load_file(DATA / "acme.dbc")
    acme_mix = [(0x100, "00C8FF9B07D0A100"), (0x312, "FFFFFE03E805DC00"), (0x323, "020509926E")]
    _bench("acme.dbc (shift/mask path)", acme, acme_db, acme_mix, args.frames // len(acme_mix))
    foreign = [CanFrame(0x400 + i % 64, bytes(8)) for i in range(args.frames)]
    decode = default.decode
    ns = _time_ns(lambda: [decode(f) for f in foreign], len(foreign))
    print(f"{'foreign frame (unknown ID)':<28} decode {ns:7.0f} ns/frame -> Rejected(unknown_id)")
    t0 = time.perf_counter()
    load_default_protocol()
    print(f"compile omnid.dbc + roles: {(time.perf_counter() - t0) * 1e3:.1f} ms (once, at start)")


if __name__ == "__main__":
    main()
