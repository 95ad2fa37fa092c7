"""observer_node: the wave-filtering observer between the sensors and the controller.

Subscribes `sensors/measurement` (dps_msgs/SensorMeasurement, one per state step from
dps_sim/sensor_node); publishes `state_estimate` (dps_msgs/VesselState, step k, the
measurement's stamp): the low-frequency estimate (eta_hat, nu_hat) of
dps_control.observer.WaveFilterEKF, with tau the thrust feedback it predicted with; and
`state_estimate/bias` (geometry_msgs/WrenchStamped, same stamp, frame `earth_frame`): the
estimated slowly varying environmental load b, earth frame (force x, y in N, torque z in
N m). Any controller runs on it by remapping: ``rafc_node --ros-args -r state:=state_estimate``.

Lockstep: measurement k is answered with state_estimate k exactly once, in step order; a
repeat is answered with the same estimate again; steps without a fix are predicted on the
model, so the observer never waits. A measurement whose stamp disagrees with `dt`, or one
that skips back, is an error (one line). Parameters: `dt`, `observer.*` (ObserverConfig),
`gnss.*` and `gyro.*` (dps_common.sensing.SensorFigures: the figures the sensors are
simulated with), the nominal vessel `M`, `D`, `earth_frame`. Manual: docs/nodes.md.
"""
from dataclasses import dataclass

import numpy as np
from dps_common import topics
from dps_common.marine import Timing, VesselConfig
from dps_common.node import SuiteNode, run
from dps_common.params import ParameterError
from dps_common.schema import setting
from dps_common.sensing import SensorFigures
from dps_msgs.msg import SensorMeasurement, VesselState
from geometry_msgs.msg import WrenchStamped

from dps_control.observer import ObserverConfig, WaveFilterEKF


@dataclass
class ObserverNodeSettings:
    """Settings of observer_node itself (the filter's are ObserverConfig)."""

    earth_frame: str = setting(topics.EARTH_FRAME, "frame id of the estimates")


class _Meas:
    """A SensorMeasurement as the arrays WaveFilterEKF.update reads (one vessel)."""

    def __init__(self, m):
        self.gnss_valid = bool(m.gnss_valid)
        self.gyro_valid = bool(m.gyro_valid)
        self.position = np.array([list(m.position)], dtype=float)
        self.heading = np.array([m.heading], dtype=float)


class ObserverNode(SuiteNode):
    """Estimates the state of every measured step (see the module docstring)."""

    SETTINGS = ((Timing, ""), (VesselConfig, ""), (ObserverConfig, "observer."),
                (SensorFigures, ""), (ObserverNodeSettings, ""))

    def __init__(self, **node_kwargs):
        super().__init__("observer_node", **node_kwargs)
        self.dt = self.declare_settings(Timing).dt
        vessel = self.declare_settings(VesselConfig)
        config = self.declare_settings(ObserverConfig, prefix="observer.")
        figures = self.declare_settings(SensorFigures)
        self.settings = self.declare_settings(ObserverNodeSettings)
        try:
            self.ekf = WaveFilterEKF(config, figures, vessel.M, vessel.D, dt=self.dt)
        except ValueError as exc:
            raise ParameterError(" ".join(str(exc).split())) from None
        self.pub = self.counted_publisher(VesselState, topics.STATE_ESTIMATE,
                                          topics.publisher_qos())
        self.pub_bias = self.counted_publisher(WrenchStamped, topics.BIAS_ESTIMATE,
                                               topics.publisher_qos())
        self.create_subscription(SensorMeasurement, topics.MEASUREMENT, self.on_measurement,
                                 topics.subscription_qos())
        self.msg = VesselState()
        self.msg.header.frame_id = self.settings.earth_frame
        self.bias = WrenchStamped()
        self.bias.header.frame_id = self.settings.earth_frame
        self.repeated = 0
        self.get_logger().info(
            f"wave filter at {list(config.wave_frequency)} rad/s, bias time "
            f"{list(config.bias_time_s)} s; publishing '{topics.STATE_ESTIMATE}'")

    def on_measurement(self, m):
        """Publish the estimate of the measurement's step (again, for a repeat of the last)."""
        last = self.ekf.k
        if last is not None and m.step <= last:
            if m.step == last:
                self.repeated += 1
                self.pub.publish(self.msg)
                self.pub_bias.publish(self.bias)
            return
        if not self.stamp_ok(m, "measurement"):
            return
        tau = np.array([list(m.tau)], dtype=float)
        est = self.ekf.update(m.step, _Meas(m), tau)
        s = self.msg
        s.header.stamp = m.header.stamp
        s.step = m.step
        s.eta = [float(v) for v in est.eta[0]]
        s.nu = [float(v) for v in est.nu[0]]
        s.tau = list(m.tau)
        b = self.bias
        b.header.stamp = m.header.stamp
        b.wrench.force.x, b.wrench.force.y, b.wrench.torque.z = (float(v) for v in est.bias[0])
        self.pub.publish(s)
        self.pub_bias.publish(b)


def main(args=None):
    """Entry point of observer_node."""
    raise SystemExit(run(ObserverNode, "observer_node", args))


if __name__ == "__main__":
    main()
