"""The subcommands of ``omnid`` and their one-line summaries, in ``--help`` order.

Imports nothing: ``omnid --help`` lists the subcommands from here without importing their
modules (``omnid/cli/<name>.py``), which each pass their summary to ``add_command``.
"""

from __future__ import annotations

#: name -> summary of each subcommand module under omnid/cli/. Add a line for a new subcommand.
SUMMARIES: dict[str, str] = {
    "run": "emulate the motor controllers on a CAN bus",
    "simulate": "simulate one robot offline and write trace.csv and figure.png",
    "sweep": "simulate a parameter grid as one batch and write sweep.csv",
    "plot": "draw the figure of a trace or sweep CSV",
    "config": "show, check or document the configuration",
    "query": "print the latest values of a running omnid (zenoh query)",
    "monitor": "watch a running omnid live (terminal view or PlotJuggler)",
    "record": "record live telemetry to a CSV trace (same format as simulate) or an MCAP file",
    "control": "change friction, load, pose or faults of a running omnid",
    "drive": "send a speed command every 50 ms and print the decoded bus",
    "cia402": "print the EDS of the CANopen CiA 402 drives (omnid run --profile cia402)",
    "identify": "fit the model's parameters to a robot's CAN logs (and poses)",
    "excite": "drive an identification manoeuvre and record the bus (candump -L)",
}
