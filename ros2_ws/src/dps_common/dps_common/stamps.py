"""Simulation time <-> ROS stamps (pure: no rclpy).

Step k has time k * dt; its stamp holds that time rounded to the nanosecond, and readers
turn a stamp back into seconds with ``seconds(sec, nanosec)``. Core runs use the same round
trip, so a recorded run and an in-memory run of the same steps have bit-identical time
vectors.
"""
import numpy as np

#: Largest difference between a state's stamp and step * dt that is not a dt mismatch (s):
#: covers a publisher's own rounding of k * dt to nanoseconds (truncation, float error).
STAMP_TOLERANCE_S = 1e-6


def split(seconds):
    """(sec, nanosec) of a time in seconds, rounded to the nanosecond."""
    return divmod(int(round(seconds * 1e9)), 1_000_000_000)


def seconds(sec, nanosec):
    """Float seconds of (sec, nanosec)."""
    return sec + nanosec * 1e-9


def step_time(k, dt):
    """Time of step k as a stamp gives it back (float seconds)."""
    return seconds(*split(k * dt))


def step_times(steps, dt):
    """Return the times of ``steps`` (int array) as their stamps give them back (float s).

    step_time's rule on arrays, bit for bit: np.rint rounds half to even as round does.
    """
    ns = np.rint(np.asarray(steps) * dt * 1e9).astype(np.int64)
    return (ns // 1_000_000_000) + (ns % 1_000_000_000) * 1e-9


def check_step_stamp(step, sec, nanosec, dt):
    """Check that a message of ``step`` stamped (sec, nanosec) agrees with this node's ``dt``.

    Returns None when it does, else a one-line reason naming both steps (the publisher's
    dt = stamp / step).
    """
    if step <= 0:
        return None
    t = seconds(sec, nanosec)
    if abs(t - step * dt) <= STAMP_TOLERANCE_S:
        return None
    return (f"step {step} is stamped t = {t:.9g} s, i.e. the sender's dt = {t / step:.9g} s, "
            f"but this node's dt = {dt:.9g} s (step * dt = {step * dt:.9g} s): give every "
            f"node the same dt")
