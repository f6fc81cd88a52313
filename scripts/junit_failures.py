#!/usr/bin/env python3
"""The tests that did not pass in a junit XML file, one line each, saying how they went wrong.

    python scripts/junit_failures.py test-results/fast/junit.xml
    tests.cli.test_x::test_a (failed, error in teardown)
    tests.cli.test_x::test_b (error in setup)

pytest writes a test that fails and then errors in teardown as two ``testcase`` elements of one
name; here it is one line naming both outcomes, in the order they happened. A file that is
missing or not XML prints nothing (a tier that did not run has no failures to list).
"""

from __future__ import annotations

import sys
import xml.etree.ElementTree as ET
from pathlib import Path

#: what pytest's junit ``error`` message starts with -> the outcome printed
_ERROR_PHASES: tuple[tuple[str, str], ...] = (
    ("failed on setup", "error in setup"),
    ("failed on teardown", "error in teardown"),
    ("collection failure", "collection error"),
)


def outcome(element: ET.Element) -> str:
    """``failed``, ``error in setup``, ``error in teardown``, ``collection error`` or ``error``."""
    if element.tag == "failure":
        return "failed"
    message = element.get("message", "")
    return next((name for prefix, name in _ERROR_PHASES if message.startswith(prefix)), "error")


def failures(path: Path) -> dict[str, list[str]]:
    """Each test id that did not pass -> its distinct outcomes, in file order."""
    try:
        root = ET.parse(path).getroot()
    except (OSError, ET.ParseError):
        return {}
    found: dict[str, list[str]] = {}
    for case in root.iter("testcase"):
        classname, name = case.get("classname", ""), case.get("name", "")
        test_id = f"{classname}::{name}" if classname else name
        for element in case:
            if element.tag in ("failure", "error"):
                outcomes = found.setdefault(test_id, [])
                if outcome(element) not in outcomes:
                    outcomes.append(outcome(element))
    return found


def lines(path: Path) -> list[str]:
    """``ID (OUTCOME, ...)`` per test that did not pass."""
    return [f"{test_id} ({', '.join(kinds)})" for test_id, kinds in failures(path).items()]


def main(argv: list[str]) -> int:
    """Print the lines of each junit file named in ``argv``."""
    for arg in argv:
        for line in lines(Path(arg)):
            print(line)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
