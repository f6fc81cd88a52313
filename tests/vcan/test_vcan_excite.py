"""``omnid excite`` against ``omnid run`` on vcan0, then ``omnid identify`` on its log: the
recording of a real kernel bus identifies the emulator's own, non-default parameters.

Both run in lockstep (excite sends the Syncs), so the slow VM changes the wall time only. The
VM's share is kept short: steps only (each wheel, each body direction), 2.5 s of simulated time,
2,500 Syncs at the default 1 ms feedback period, and a short fit without figures: four global
candidates, one trust-region start of at most eight function evaluations (on the host this fit
of a VM log gives the same values as the default's, 0.4543 ohm and 0.3514; the two PNGs took
86 s of the VM's 189 s identify). (At a 10 ms feedback period, a
tenth of the frames, a trial on the host missed the resistance by 11 %; at 1 ms by 1 %. A 6.5 s
log took 75 s to record and 330 s to fit in the VM; on the host its fit and the 2.5 s log's
both come back within 1 % of the planted values.) Depends on
``omnid identify LOG --fit KEYS --out DIR`` writing ``DIR/fitted.toml``.
"""

from __future__ import annotations

import os
import subprocess
import tomllib
from collections.abc import Callable
from pathlib import Path

import pytest

from tests.support import progress
from tests.vcan.conftest import BASE_ARGS, START_TIMEOUT_S
from tests.vcan.vcan_harness import Candump, Daemon, omnid_command, wait_until

pytestmark = pytest.mark.vcan

TIMEOUT_S = float(os.environ.get("OMNID_VCAN_EXCITE_TIMEOUT_S", "900"))
#: the planted parameters (paper defaults: 0.3 ohm, 0.25)
PLANTED = {"motor.resistance_ohm": 0.45, "friction.mu_max": 0.35}
#: relative tolerance of each fitted value: the log is noise-free but for the encoder's and
#: the current's quantisation (the same run against the in-process daemon on the host fitted
#: 0.446 ohm and 0.354)
TOLERANCE = 0.10


def fitted_values(path: Path, key: str) -> list[float]:
    """A key's value in fitted.toml: one number, or one per wheel."""
    section, name = key.split(".")
    value = tomllib.loads(path.read_text(encoding="utf-8"))[section][name]
    return [float(v) for v in value] if isinstance(value, list) else [float(value)]


def run_step(argv: list[str], log: Path, timeout_s: float) -> None:
    done = subprocess.run(argv, capture_output=True, text=True, timeout=timeout_s)
    log.write_text(f"$ {' '.join(argv)}\n{done.stdout}{done.stderr}", encoding="utf-8")
    assert done.returncode == 0, log.read_text(encoding="utf-8")[-4000:]


def test_excite_log_identifies_the_emulators_parameters(
    vcan0: str,
    capture: Callable[[str], Candump],
    daemon: Callable[..., Daemon],
    artifacts: Path,
    request: pytest.FixtureRequest,
) -> None:
    sets = [arg for key, value in PLANTED.items() for arg in ("--set", f"{key}={value}")]
    dump = capture(vcan0)
    proc = daemon(vcan0, *BASE_ARGS, "--lockstep", *sets)
    # in lockstep nothing but the boot heartbeats comes before the first Sync
    wait_until(lambda: not proc.alive() or any(f.can_id == 0x701 for f in dump.frames()),
               START_TIMEOUT_S, poll_s=0.2)  # fmt: skip
    assert proc.alive(), f"omnid run exited early:\n{proc.log_text()}"
    log, out = artifacts / "excite.log", artifacts / "fit"
    omnid = omnid_command()
    with progress.reporting(request, "omnid excite (2.5 s simulated)") as report:
        run_step([*omnid, "excite", "--channel", vcan0, "--lockstep", "--patterns", "step",
                  "--duration-s", "2", "--lockstep-timeout-s", "120",
                  "--log", str(log), "--overwrite"],
                 artifacts / "excite.out", TIMEOUT_S)  # fmt: skip
        report.phase = "omnid identify"
        run_step([*omnid, "identify", str(log), "--fit", ",".join(PLANTED), "--out", str(out),
                  "--starts", "1", "--samples", "4", "--max-evaluations", "8", "--no-figures"],
                 artifacts / "identify.out", TIMEOUT_S)  # fmt: skip
    for key, planted in PLANTED.items():
        for value in fitted_values(out / "fitted.toml", key):
            assert value == pytest.approx(planted, rel=TOLERANCE), (key, value, planted)
