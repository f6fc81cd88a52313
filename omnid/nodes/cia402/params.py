"""Configuration of the CANopen profile's nodes: the ``[cia402]`` section."""

from __future__ import annotations

from dataclasses import dataclass

from omnid.schema import ParameterError, check_fields, param

SECTION = "cia402"


@dataclass(frozen=True)
class Cia402Params:
    """The three CiA 402 drives of one robot (``omnid run --profile cia402``).

    The object dictionary, PDO defaults and timings are those of the shipped EDS
    (``omnid cia402 eds``); only what differs between robots on one bus is configured here.
    """

    node_ids: tuple[int, int, int] = param(
        (1, 2, 3),
        unit="-",
        ge=1,
        le=127,
        length=3,
        doc="CANopen node IDs; node_ids[i] drives wheel i + 1 (other IDs let robots share a bus)",
    )
    sdo_timeout_s: float = param(
        1.0,
        unit="s",
        gt=0.0,
        le=60.0,
        doc="A segmented SDO transfer idle this long is aborted (0x05040000)",
    )
    sdo_block_size: int = param(
        127,
        unit="segments",
        ge=1,
        le=127,
        doc="Segments per sub-block the SDO server asks for in a block download (blksize)",
    )
    current_limit_emcy_s: float = param(
        0.5,
        unit="s",
        ge=0.0,
        le=60.0,
        doc="Continuous current limiting this long raises EMCY 0x2310 (a warning, no fault)",
    )
    can_overrun_clear_s: float = param(
        1.0,
        unit="s",
        gt=0.0,
        le=60.0,
        doc="EMCY 0x8110 (CAN overrun) clears after this long without another lost frame",
    )

    state_dir: str = param(
        "",
        unit="-",
        doc="Directory of the nodes' state files (0x1010 saved values, the LSS node-ID), one "
        'per bus channel and node: they survive a daemon restart; "" = nothing persists',
    )

    def validate(self) -> None:
        """Check ranges; node IDs must be distinct integers."""
        check_fields(self, SECTION)
        ids = self.node_ids
        if any(isinstance(n, bool) or not isinstance(n, int) for n in ids) or len(set(ids)) != 3:
            raise ParameterError(f"{SECTION}.node_ids", ids, "three distinct integers 1..127")
