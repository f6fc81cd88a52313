"""A python-can SocketCAN client run as a second process by the vcan tests.

    python vcan_client.py CHANNEL [--send ID#HEX] [--counter-byte I] [--period S] [--duration S]
                                  [--max-frames N]

Opens ``can.Bus(interface="socketcan", channel=CHANNEL)``, prints ``ready``, then for
``--duration`` seconds sends the ``--send`` frame every ``--period`` seconds (once when no period;
data byte ``--counter-byte``, if given, counts the sends: a rolling counter) and records every
received frame with its kernel timestamp. At the end it prints one JSON object:
``{"sent": n, "send_errors": n, "frames": [[timestamp_s, can_id, is_extended, hexdata], ...]}``.
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import can


def parse_frame(text: str) -> can.Message:
    """``123#DEADBEEF`` (3 hex digits: standard ID, 8: extended) as a can.Message."""
    ident, sep, data = text.partition("#")
    if not sep or len(ident) not in (3, 8):
        raise argparse.ArgumentTypeError(f"not ID#DATA: {text!r}")
    return can.Message(
        arbitration_id=int(ident, 16), data=bytes.fromhex(data), is_extended_id=len(ident) == 8
    )


def run(args: argparse.Namespace) -> dict[str, object]:
    """Send and receive as the options say; the summary to print."""
    frames: list[list[object]] = []
    sent = errors = 0
    with can.Bus(interface="socketcan", channel=args.channel) as bus:
        print("ready", flush=True)
        start = time.monotonic()
        end = start + args.duration
        next_send = start if args.send is not None else float("inf")
        while (now := time.monotonic()) < end and len(frames) < args.max_frames:
            if now >= next_send:
                if args.counter_byte is not None:
                    args.send.data[args.counter_byte] = sent % 256
                try:
                    bus.send(args.send, timeout=0.1)
                    sent += 1
                except can.CanError:
                    errors += 1
                # absolute deadlines: a late send does not shift the later ones
                next_send = next_send + args.period if args.period > 0 else float("inf")
            msg = bus.recv(timeout=max(0.0, min(next_send, end) - time.monotonic()))
            if msg is not None and not msg.is_error_frame:
                frames.append(
                    [msg.timestamp, msg.arbitration_id, msg.is_extended_id, msg.data.hex()]
                )
    return {"sent": sent, "send_errors": errors, "frames": frames}


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("channel")
    parser.add_argument("--send", type=parse_frame)
    parser.add_argument("--counter-byte", type=int)
    parser.add_argument("--period", type=float, default=0.0)
    parser.add_argument("--duration", type=float, default=5.0)
    parser.add_argument("--max-frames", type=int, default=1_000_000)
    print(json.dumps(run(parser.parse_args(argv))), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
