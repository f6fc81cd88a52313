"""The message-kind table is the one description of each kind; roles and codec derive from it."""

from __future__ import annotations

import dataclasses
import typing

from omnid.protocol import (
    KICKER_KINDS,
    KIND_OF,
    MESSAGE_KINDS,
    ROLES,
    FrameKind,
    ProtocolParams,
    TypedFrame,
    load_default_protocol,
)


def test_every_kind_has_one_row_and_class() -> None:
    assert set(MESSAGE_KINDS) == set(FrameKind)
    assert set(KIND_OF) == set(typing.get_args(TypedFrame))
    assert all(KIND_OF[k.frame_class] is kind for kind, k in MESSAGE_KINDS.items())


def test_per_node_kinds_put_the_node_in_the_message_name() -> None:
    shared = {kind for kind, k in MESSAGE_KINDS.items() if not k.per_node}
    assert shared == {FrameKind.COMMAND_ALL, FrameKind.SYNC} | KICKER_KINDS
    for k in MESSAGE_KINDS.values():
        assert ("{n}" in k.message) == k.per_node, k


def test_every_typed_frame_field_has_exactly_one_role() -> None:
    for kind, k in MESSAGE_KINDS.items():
        fields = [f.name for f in dataclasses.fields(k.frame_class) if f.name != "node"]
        assert sorted(r.attr for r in ROLES if r.kind is kind) == sorted(fields), kind


def test_role_defaults_name_the_kind_message() -> None:
    params = ProtocolParams()
    for role in ROLES:
        message = MESSAGE_KINDS[role.kind].message
        assert getattr(params, role.name).partition(".")[0] == message


def test_role_value_types_come_from_the_typed_frame() -> None:
    by_name = {r.name: r for r in ROLES}
    assert by_name["command_mode"].is_int and not by_name["feedback_current"].is_int
    assert by_name["command_counter"].is_int  # int | None
    assert by_name["command_all_target_speed"].per_signal_node
    assert not by_name["command_target_speed"].per_signal_node


def test_unmapped_fields_decode_as_the_frame_defaults() -> None:
    proto = load_default_protocol()
    assert proto.supports(FrameKind.SYNC)
    empty = next(e for e in proto.entries if e.kind is FrameKind.SYNC).empty
    assert empty == MESSAGE_KINDS[FrameKind.SYNC].frame_class()
    assert all(e.empty is None for e in proto.entries if e.kind is not FrameKind.SYNC)
