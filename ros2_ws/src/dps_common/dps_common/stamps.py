"""Simulation time <-> ROS stamps (pure: no rclpy). Step k has time k * dt; its stamp holds
that time rounded to the nanosecond, and readers turn a stamp back into seconds with
`seconds(sec, nanosec)`. Core runs use the same round trip, so a recorded run and an
in-memory run of the same steps have bit-identical time vectors."""


def split(seconds):
    """(sec, nanosec) of a time in seconds, rounded to the nanosecond."""
    return divmod(int(round(seconds * 1e9)), 1_000_000_000)


def seconds(sec, nanosec):
    return sec + nanosec * 1e-9


def step_time(k, dt):
    """Time of step k as a stamp gives it back (float seconds)."""
    return seconds(*split(k * dt))
