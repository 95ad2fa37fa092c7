"""dps_common.stamps: simulation time <-> ROS stamps, the scalar rule and its array form."""
import numpy as np
import pytest

from dps_common import stamps


@pytest.mark.parametrize("dt", [0.1, 0.05, 0.02, 0.3, 1.0 / 3.0, 0.125])
def test_step_times_equal_step_time_bit_for_bit(dt):
    """The array form gives every step's time with the scalar rule's bits (2e5 steps)."""
    k = np.arange(200_001)
    scalar = np.array([stamps.step_time(int(i), dt) for i in k])
    vector = stamps.step_times(k, dt)
    assert vector.dtype == np.float64 and vector.shape == k.shape
    assert np.array_equal(vector.view(np.int64), scalar.view(np.int64))


def test_a_stamp_round_trip_is_the_nanosecond_and_ties_round_to_even():
    """A stamp holds k dt rounded to the nanosecond, half to even (2.5 ns -> 2, 3.5 -> 4)."""
    assert stamps.split(8700.1) == (8700, 100_000_000)
    assert stamps.split(2.5e-9) == (0, 2) and stamps.split(3.5e-9) == (0, 4)
    assert stamps.step_times(np.array([0, 1, 87000]), 0.1).tolist() == \
        [stamps.step_time(k, 0.1) for k in (0, 1, 87000)]
    assert stamps.step_times(np.array([1]), 2.5e-9)[0] == stamps.step_time(1, 2.5e-9) == 2e-9
