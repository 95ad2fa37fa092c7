"""The faults of a scenario (dps_common.faults).

One format for YAML and ROS parameters, one-line errors naming the bad entry, activity windows.
"""
import pytest
from dps_common.faults import (
    Fault,
    FaultError,
    active,
    faults_from_list,
    format_fault,
    parse_fault,
    sensor_faults,
    thruster_faults,
)


def test_yaml_entries_and_parameter_strings_give_the_same_faults():
    entries = [{"time_s": 1800, "thruster": 2, "mode": "zero"},
               {"time_s": 1000, "until_s": 1060, "sensor": "gnss", "mode": "dropout"},
               "time_s=2000 until_s=2600 thruster=0 mode=stuck"]
    faults = faults_from_list(entries)
    assert [f.time_s for f in faults] == [1000.0, 1800.0, 2000.0], "sorted by time"
    assert faults[1] == Fault(time_s=1800.0, mode="zero", thruster=2)
    for f in faults:
        assert parse_fault(format_fault(f)) == f
    assert [f.thruster for f in thruster_faults(faults)] == [2, 0]
    assert [f.sensor for f in sensor_faults(faults, "gnss")] == ["gnss"]


def test_activity_window_is_half_open():
    f = Fault(time_s=10.0, until_s=20.0, mode="dropout", sensor="gyro")
    assert [f.active(t) for t in (9.99, 10.0, 19.99, 20.0)] == [False, True, True, False]
    forever = Fault(time_s=5.0, mode="zero", thruster=1)
    assert forever.active(1e9) and active([f, forever], 15.0) == [f, forever]


@pytest.mark.parametrize("entry, needle", [
    ({"time_s": 10, "mode": "zero"}, "exactly one of thruster"),
    ({"time_s": 10, "thruster": 1, "sensor": "gnss", "mode": "zero"}, "exactly one of"),
    ({"time_s": -1, "thruster": 1, "mode": "zero"}, "time_s = -1.0"),
    ({"time_s": "soon", "thruster": 1, "mode": "zero"}, "time_s = 'soon'"),
    ({"time_s": 10, "until_s": 5, "thruster": 1, "mode": "zero"}, "until_s = 5"),
    ({"time_s": 10, "thruster": 1, "mode": "melt"}, "mode = 'melt'"),
    ({"time_s": 10, "thruster": -2, "mode": "zero"}, "thruster = -2"),
    ({"time_s": 10, "sensor": "gnss", "mode": "zero"}, "for a sensor"),
    ({"time_s": 10, "thruster": 1, "mode": "zero", "colour": "red"}, "unknown key 'colour'"),
    ("time_s=10 thruster", "'thruster' in"),
])
def test_bad_entries_are_refused_with_one_line(entry, needle):
    with pytest.raises(FaultError) as exc:
        faults_from_list([entry])
    assert needle in str(exc.value) and "faults[0]" in str(exc.value)
    assert "\n" not in str(exc.value)


def test_after_end_names_the_first_fault_that_would_never_act():
    from dps_common.faults import after_end
    faults = faults_from_list(["time_s=10 thruster=1 mode=zero",
                               "time_s=60 until_s=70 sensor=gnss mode=dropout",
                               "time_s=90 thruster=2 mode=stuck"])
    assert after_end(faults, 100.0) is None
    assert after_end(faults, 60.0) == faults[1]       # at the end counts: it never acts
    assert after_end(faults, 5.0) == faults[0]
    assert after_end((), 0.0) is None
