"""The socketcand config section and the listen address."""

from __future__ import annotations

import pytest

from omnid.config import load_config
from omnid.schema import ParameterError
from omnid.socketcand.params import SocketcandParams, is_loopback, parse_listen


@pytest.mark.parametrize(
    ("text", "address"),
    [
        ("127.0.0.1:29536", ("127.0.0.1", 29536)),
        ("127.0.0.1", ("127.0.0.1", 29536)),
        (":0", ("127.0.0.1", 0)),
        ("0.0.0.0:1234", ("0.0.0.0", 1234)),
        ("[::1]:29537", ("::1", 29537)),
        ("[::1]", ("::1", 29536)),
        ("localhost", ("localhost", 29536)),
    ],
)
def test_listen_forms(text: str, address: tuple[str, int]) -> None:
    assert parse_listen(text) == address


@pytest.mark.parametrize("text", ["host:port", "h:70000", "::1:5", "[::1", "[::1]x"])
def test_bad_listen_names_the_key(text: str) -> None:
    with pytest.raises(ParameterError, match="socketcand.listen"):
        SocketcandParams(listen=text).validate()


def test_loopback() -> None:
    assert is_loopback("127.0.0.1") and is_loopback("::1") and is_loopback("localhost")
    assert not is_loopback("0.0.0.0") and not is_loopback("192.168.1.2")
    assert SocketcandParams(listen="127.0.0.1", beacon=True).beacon_target == ("127.0.0.1", 42000)
    assert SocketcandParams(listen="0.0.0.0").beacon_target == ("255.255.255.255", 42000)


def test_section_is_registered_and_off_by_default() -> None:
    cfg = load_config(preset=None, files=[], env={}, sets=['socketcand.listen="127.0.0.1:0"'])
    assert cfg.build(SocketcandParams).address == ("127.0.0.1", 0)
    default = load_config(preset=None, files=[], env={}, sets=[]).build(SocketcandParams)
    assert default.listen == "" and default.beacon is False
