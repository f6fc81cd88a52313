"""The threaded kernel (``advance_parallel``) is bit-identical to the serial one (``advance``)."""

from __future__ import annotations

import numba
import numpy as np
import pytest

from omnid.physics import MODE_BRAKE, MODE_FREE, MODE_SPEED, RobotParams, Robots
from omnid.physics import body_to_motor_radps as ik
from omnid.physics.batch_step import advance, advance_parallel
from omnid.physics.kernel import NWK
from omnid.physics.robots import runs_parallel


def _batch(n: int) -> Robots:
    """A batch mixing friction models, loads, substeps, modes, faults and encoder noise."""
    models = ("linear", "atan", "peak")
    params = [
        RobotParams().replace(
            **{
                "friction.model": models[k % 3],
                "friction.mu_max": 0.15 + 0.003 * k,
                "robot.mass_kg": 12.0 + 0.05 * k,
                "robot.load_transfer": k % 2 == 1,
                "simulation.substeps": 1 + k % 3,
                "simulation.seed": k,
            }
        )
        for k in range(n)
    ]
    r = Robots(params)
    for k, p in enumerate(params):
        r.target_motor_radps[k] = ik(p, 1.5 - 0.01 * k, 0.3, 0.5)
    r.mode[:] = MODE_SPEED
    r.mode[1::7] = MODE_BRAKE
    r.mode[2::11] = MODE_FREE
    r.mode[3::13, 0] = 9  # unknown mode: rejected, free-wheels
    r.open_circuit[4::17, 1] = True
    r.encoder_stuck[5::19, 2] = True
    r.encoder_noise_counts[::3] = 0.7
    return r


def _arrays(r: Robots) -> list[np.ndarray]:
    return [
        r._S,
        r.encoder_count,
        r.rejected_inputs,
        r.current_limited,
        r.voltage_saturated,
    ]


def _step(r: Robots, count: int, threaded: bool) -> None:
    args = (
        r._P,
        r._S,
        r.mode,
        r.open_circuit,
        r.encoder_stuck,
        r.current_limited,
        r.voltage_saturated,
        r.encoder_count,
        r.rejected_inputs,
        count,
        r._tick,
    )
    if threaded:
        advance_parallel(*args)
    else:
        advance(*args, np.zeros((NWK, 3)))
    r._tick += count


@pytest.mark.parametrize("n", [1, 2, 7, 301])
def test_threaded_kernel_is_bit_identical_to_the_serial_kernel(n: int) -> None:
    serial, threaded = _batch(n), _batch(n)
    for count in (1, 37, 250):
        _step(serial, count, threaded=False)
        _step(threaded, count, threaded=True)
    assert serial.rejected_inputs.sum() > 0 or n < 4  # the rejected-input path ran
    assert np.all(np.isfinite(serial._S))
    for a, b in zip(_arrays(serial), _arrays(threaded), strict=True):
        assert a.dtype == b.dtype
        np.testing.assert_array_equal(a, b)
        assert a.tobytes() == b.tobytes()  # bit for bit, signed zeros and NaN payloads too


def test_tick_dispatch_keeps_the_single_robot_serial_and_large_batches_threaded() -> None:
    assert not runs_parallel(1, 1000)
    assert not runs_parallel(2, 1)
    assert runs_parallel(10_000, 1) == (numba.get_num_threads() > 1)


def test_tick_with_one_thread_or_many_gives_the_same_bits() -> None:
    many, one = _batch(64), _batch(64)
    many.tick(120)
    before = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        assert not runs_parallel(64, 120)
        one.tick(120)
    finally:
        numba.set_num_threads(before)
    for a, b in zip(_arrays(many), _arrays(one), strict=True):
        assert a.tobytes() == b.tobytes()


@pytest.mark.parametrize("n", [1, 40])
def test_tick_recorded_samples_the_same_bits_as_ticking_in_python(n: int) -> None:
    columns = np.array(
        [Robots.state_column("x_m"), Robots.state_column("slip_mps", 2)], dtype=np.intp
    )
    recorded, stepped = _batch(n), _batch(n)
    block = recorded.tick_recorded(3, 20, columns)
    samples = []
    for _ in range(20):
        stepped.tick(3)
        samples.append(np.stack([stepped.x_m, stepped.slip_mps[:, 2]], axis=1))
    assert block.shape == (20, n, 2)
    assert block.tobytes() == np.array(samples).tobytes()
    assert recorded.ticks == stepped.ticks == 60
    for a, b in zip(_arrays(recorded), _arrays(stepped), strict=True):
        assert a.tobytes() == b.tobytes()


def test_state_column_names_a_state_attribute_and_a_wheel() -> None:
    r = _batch(2)
    r.tick(5)
    assert r._S[1, Robots.state_column("current_a", 1)] == r.current_a[1, 1]
    assert r._S[0, Robots.state_column("heading_rad")] == r.heading_rad[0]
    for bad in (("mode", None), ("x_m", 0), ("current_a", None), ("current_a", 3)):
        with pytest.raises(KeyError):
            Robots.state_column(*bad)
    with pytest.raises(ValueError, match="columns"):
        r.tick_recorded(1, 2, np.array([10_000]))
