"""Sweep grid parsing and the Cartesian product."""

from __future__ import annotations

import pytest

from omnid.offline.grid import Axis, grid, parse_axis, split_sets, typed_axis


def test_range_gives_evenly_spaced_values() -> None:
    assert parse_axis("friction.mu_max=0.1:0.5:5") == Axis(
        "friction.mu_max", (0.1, 0.2, 0.30000000000000004, 0.4, 0.5)
    )
    assert parse_axis(" controller.kp = 1e-2 : 2E-2 : 2 ") == Axis("controller.kp", (0.01, 0.02))
    assert parse_axis("robot.mass_kg=17:17:1") == Axis("robot.mass_kg", (17.0,))


def test_non_ranges_are_fixed_overrides() -> None:
    axes, fixed = split_sets(
        ["friction.mu_max=0.1:0.5:3", "robot.mass_kg=20", 'bus.channel="a:b:c"']
    )
    assert [a.key for a in axes] == ["friction.mu_max"]
    assert fixed == ["robot.mass_kg=20", 'bus.channel="a:b:c"']


def test_bad_ranges() -> None:
    with pytest.raises(ValueError, match="COUNT must be >= 1"):
        parse_axis("a.b=0:1:0")
    with pytest.raises(ValueError, match="COUNT 1 needs START == STOP"):
        parse_axis("a.b=0:1:1")
    with pytest.raises(ValueError, match="varied twice"):
        split_sets(["a.b=0:1:2", "a.b=0:2:2"])


def test_grid_shape_and_order() -> None:
    variants = grid([Axis("a.x", (1.0, 2.0)), Axis("b.y", (10.0, 20.0, 30.0))])
    assert len(variants) == 6
    assert variants[0] == {"a.x": 1.0, "b.y": 10.0}
    assert variants[1] == {"a.x": 1.0, "b.y": 20.0}
    assert variants[-1] == {"a.x": 2.0, "b.y": 30.0}


def test_integer_keys_need_whole_values() -> None:
    assert typed_axis(Axis("s.n", (1.0, 2.0, 3.0)), 4) == Axis("s.n", (1, 2, 3))
    with pytest.raises(ValueError, match="whole-number"):
        typed_axis(Axis("s.n", (1.0, 1.5)), 4)
    with pytest.raises(ValueError, match="only numeric keys"):
        typed_axis(Axis("s.name", (1.0,)), "text")
    with pytest.raises(ValueError, match="only numeric keys"):
        typed_axis(Axis("s.flag", (1.0,)), True)
