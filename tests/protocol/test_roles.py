"""Role mappings: which roles are required, and clear errors naming the config key at fault."""

from __future__ import annotations

import dataclasses

import pytest

from omnid.config import ConfigError, load_config
from omnid.protocol import (
    CanFrame,
    Feedback,
    FrameKind,
    Protocol,
    ProtocolError,
    ProtocolParams,
    Rejected,
    RejectReason,
    RoleError,
    default_dbc_text,
    default_roles,
    load_protocol,
    shifted_dbc_text,
)

TEXT = default_dbc_text()


def _compile(**changes: str | int) -> Protocol:
    params = dataclasses.replace(ProtocolParams(), **changes)  # type: ignore[arg-type]
    return Protocol.from_params(params, TEXT, "omnid.dbc")


def _error(**changes: str | int) -> RoleError:
    with pytest.raises(RoleError) as info:
        _compile(**changes)
    return info.value


def test_default_mapping_covers_every_role() -> None:
    assert set(default_roles()) == {f.name for f in dataclasses.fields(ProtocolParams)} - {
        "dbc",
        "id_offset",
        "profile",
    }


def test_unknown_message_names_the_key() -> None:
    err = _error(feedback_current="MC{n}_Feedbak.Current")
    assert err.key == "protocol.feedback_current"
    assert "MC1_Feedbak is not one" in str(err)


def test_unknown_signal_lists_the_signals() -> None:
    err = _error(status_voltage="MC{n}_Status.Volts")
    assert err.key == "protocol.status_voltage"
    assert "State, Errors, Voltage" in err.allowed


def test_integer_role_needs_an_integer_signal() -> None:
    err = _error(feedback_encoder_count="MC{n}_Feedback.Current")
    assert "scale 1 and offset 0" in err.allowed


def test_unknown_unit_is_an_error() -> None:
    text = TEXT.replace('[-32.768|32.767] "A" Host', '[-32.768|32.767] "furlong" Host')
    with pytest.raises(RoleError, match="furlong"):
        Protocol.from_dbc_text(text, default_roles())


def test_roles_of_one_kind_must_name_one_message() -> None:
    err = _error(feedback_current="MC{n}_Status.Voltage")
    assert "the same message for every feedback role" in err.allowed


def test_one_signal_for_two_roles_is_an_error() -> None:
    err = _error(feedback_actual_speed="MC{n}_Feedback.EncoderCount")
    assert "already used by feedback_encoder_count" in err.allowed


@pytest.mark.parametrize(
    ("key", "value", "match"),
    [
        ("feedback_current", "MC1_Feedback.Current", "put {n}"),
        ("command_all_mode", "MC{n}_CommandAll.Mode", "no {n}"),
        ("command_all_target_speed", "MC_CommandAll.TargetSpeed", "put {n}"),
        ("command_all_mode", "MC_CommandAll.Mode{n}", "no {n}"),
        ("feedback_current", "Current", "Message.Signal"),
        ("feedback_current", "MC{n}.Feedback.Current", "Message.Signal"),
    ],
)
def test_role_syntax(key: str, value: str, match: str) -> None:
    with pytest.raises(RoleError, match=match):
        dataclasses.replace(ProtocolParams(), **{key: value}).validate()  # type: ignore[arg-type]


def test_required_roles() -> None:
    assert _error(command_target_speed="").key == "protocol.command_target_speed"
    assert _error(request_value="").key == "protocol.request_value"
    assert (
        _error(
            heartbeat_state="",
            request_op="",
            request_index="",
            request_value="",
        ).key
        == "protocol.request_op"
    )  # request without response
    no_feedback = {
        "feedback_encoder_count": "",
        "feedback_actual_speed": "",
        "feedback_current": "",
    }
    assert _error(**no_feedback).key == "protocol.feedback_encoder_count"
    no_command = {
        "command_target_speed": "",
        "command_mode": "",
        "command_counter": "",
        "command_all_target_speed": "",
        "command_all_mode": "",
        "command_all_counter": "",
    }
    assert _error(**no_command).key == "protocol.command_target_speed"


def test_optional_roles_can_be_left_out() -> None:
    proto = _compile(
        command_mode="",
        command_counter="",
        feedback_current="",
        heartbeat_state="",
        sync_counter="Sync",
    )
    got = proto.decode(CanFrame(0x201, bytes.fromhex("E8030000FF FF0000".replace(" ", ""))))
    # mode and counter are not mapped: speed control implied, no counter, bytes 4-5 ignored
    assert got == proto.decode(CanFrame(0x201, bytes.fromhex("E803000000000000")))
    assert (got.mode, got.counter) == (1, None)  # type: ignore[union-attr]
    assert not proto.supports(FrameKind.HEARTBEAT)
    assert proto.encode(Feedback(1, 1, 0.0, 99.0)).data == bytes.fromhex("0100000000000000")
    # a Sync mapped without its counter still accepts DLC 0 and 1
    assert proto.decode(CanFrame(0x080, b"\x05")).counter is None  # type: ignore[union-attr]


def test_id_offset_shifts_every_id() -> None:
    proto = _compile(id_offset=0x10)
    assert proto.encode(Feedback(1, 0, 0.0, 0.0)).can_id == 0x191
    assert proto.frame_id(FrameKind.SYNC) == 0x090
    assert proto.frame_id(FrameKind.HEARTBEAT, 3) == 0x713
    assert proto.decode(CanFrame(0x211, bytes(8))).__class__.__name__ == "Command"
    assert proto.decode(CanFrame(0x220, bytes(8))).__class__.__name__ == "CommandAll"
    assert proto.decode(CanFrame(0x181, bytes(8))) == Rejected(RejectReason.UNKNOWN_ID)


def test_shifted_dbc_matches_the_offset_protocol() -> None:
    proto = _compile(id_offset=0x10)
    shifted = Protocol.from_dbc_text(shifted_dbc_text(TEXT, 0x10), default_roles())
    assert sorted(e.frame_id for e in shifted.entries) == sorted(e.frame_id for e in proto.entries)
    frame = proto.encode(Feedback(2, 7, 1.0, 0.25))
    assert shifted.decode(frame) == proto.decode(frame) == Feedback(2, 7, 1.0, 0.25)
    assert 'VAL_ 529 Mode 0 "Disable"' in shifted_dbc_text(TEXT, 0x10)  # 0x211


def test_id_offset_out_of_11_bits() -> None:
    err = _error(id_offset=0x100)  # 0x703 + 0x100 > 0x7FF
    assert err.key == "protocol.id_offset"
    assert "MC1_Heartbeat 0x701 would be 0x801" in err.allowed
    assert _error(id_offset=-0x81).key == "protocol.id_offset"  # Sync 0x080 - 0x81 < 0


def test_bad_dbc_text() -> None:
    with pytest.raises(RoleError, match="protocol.dbc = 'x.dbc': a DBC that parses"):
        Protocol.from_dbc_text("BO_ x", default_roles(), name="x.dbc")


def test_overlapping_signals_are_refused() -> None:
    text = TEXT.replace(
        ' SG_ Mode : 32|8@1+ (1,0) [0|2] "" MC1', ' SG_ Mode : 28|8@1+ (1,0) [0|2] "" MC1', 1
    )
    with pytest.raises(ProtocolError):
        Protocol.from_dbc_text(text, default_roles())


def test_missing_dbc_file_is_a_clear_error(tmp_path: object) -> None:
    with pytest.raises(RoleError, match="protocol.dbc = .*a readable DBC file"):
        load_protocol(ProtocolParams(dbc="/nonexistent/boards.dbc"))


def test_config_section_through_the_loader() -> None:
    cfg = load_config(
        preset=None,
        files=[],
        env={"OMNID_PROTOCOL__ID_OFFSET": "32"},
        sets=["protocol.heartbeat_state="],
    )
    params = cfg.build(ProtocolParams)
    assert (params.id_offset, params.heartbeat_state) == (32, "")
    with pytest.raises(ConfigError, match="protocol.status_state"):
        load_config(preset=None, files=[], env={}, sets=["protocol.status_state=State"]).build(
            ProtocolParams
        )
