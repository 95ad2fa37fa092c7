"""sensor_node: the DGNSS and the gyrocompass of the simulated vessel (dps_sim.sensors).

Answers every `state` (dps_msgs/VesselState) step k, in lockstep or realtime, with:

- `sensors/measurement` (dps_msgs/SensorMeasurement, step k, the state's stamp): what both
  sensors give at step k with validity and dropout flags (NaN where nothing is measured),
  their accuracy figures and the thrust feedback (the state's tau); one message for every
  state step, measured or not, so that the observer never waits; a repeat of the last step
  is answered again with the same message;
- `sensors/gnss` (geometry_msgs/PoseWithCovarianceStamped, earth frame NED) at each DGNSS
  fix, `sensors/gyro` (sensor_msgs/Imu, the yaw quaternion, NED) at each heading; what is
  not measured has variance 1e6 or covariance[0] = -1 (REP 145).

Parameters: `gnss.*`, `gyro.*` (dps_common.sensing.SensorFigures), `dt`, `seed` (the
plant's seed: stream 3 of it), `faults` (string array, dps_common.faults key=value strings;
the sensor dropouts are used, thruster faults ignored). Why a node of its own, not plant
outputs: docs/nodes.md.
"""
from dataclasses import dataclass

from dps_common import faults as faults_mod
from dps_common import topics
from dps_common.marine import Timing, yaw_to_quaternion
from dps_common.node import SuiteNode, run
from dps_common.params import ParameterError
from dps_common.schema import setting
from dps_common.sensing import SensorFigures
from dps_msgs.msg import SensorMeasurement, VesselState
from geometry_msgs.msg import PoseWithCovarianceStamped
from sensor_msgs.msg import Imu

from dps_sim.sensors import SensorModel

UNMEASURED_VARIANCE = 1.0e6


@dataclass
class SensorNodeSettings:
    """Settings of sensor_node itself (the sensors' figures are SensorFigures)."""

    seed: int = setting(0, "seed of the run (the plant's): the sensors draw from its stream "
                        "3", min=0, max=2**31 - 1)
    earth_frame: str = setting(topics.EARTH_FRAME, "frame id of the measurements")


class SensorNode(SuiteNode):
    """Measures every state step (see the module docstring)."""

    SETTINGS = ((Timing, ""), (SensorFigures, ""), (SensorNodeSettings, ""))
    EXTRA_PARAMETERS = ("faults",)

    def __init__(self, **node_kwargs):
        super().__init__("sensor_node", **node_kwargs)
        self.dt = self.declare_settings(Timing).dt
        figures = self.declare_settings(SensorFigures)
        self.settings = self.declare_settings(SensorNodeSettings)
        faults = self.declare_faults("time_s=1000 until_s=1060 sensor=gnss mode=dropout")
        try:
            self.model = SensorModel(figures, (self.settings.seed,), faults, self.dt)
        except ValueError as exc:
            raise ParameterError(" ".join(str(exc).split())) from None
        qos = topics.publisher_qos()
        self.pub_meas = self.counted_publisher(SensorMeasurement, topics.MEASUREMENT, qos)
        self.pub_gnss = self.counted_publisher(PoseWithCovarianceStamped, topics.GNSS, qos)
        self.pub_gyro = self.counted_publisher(Imu, topics.GYRO, qos)
        self.create_subscription(VesselState, topics.STATE, self.on_state,
                                 topics.subscription_qos())
        self.msg = None
        self.repeated = 0
        drops = [faults_mod.format_fault(f) for f in faults_mod.sensor_faults(faults)]
        self.get_logger().info(
            f"DGNSS every {self.model.n_gnss} steps ({figures.gnss.rate_hz:g} Hz), "
            f"gyrocompass every {self.model.n_gyro} steps ({figures.gyro.rate_hz:g} Hz), "
            f"seed {self.settings.seed}, dropouts: {drops or 'none'}")

    def on_state(self, state):
        """Publish the measurements of the state's step (again, for a repeat of the last)."""
        if state.step <= self.model.k:
            if state.step == self.model.k and self.msg is not None:
                self.repeated += 1
                self.pub_meas.publish(self.msg)
            return
        if not self.stamp_ok(state, "state"):
            return
        meas = self.model.measure(state.step, [list(state.eta)])
        frame = self.settings.earth_frame
        m = SensorMeasurement()
        m.header.stamp = state.header.stamp
        m.header.frame_id = frame
        m.step = state.step
        m.gnss_valid, m.gnss_dropout = meas.gnss_valid, meas.gnss_dropout
        m.position = [float(v) for v in meas.position[0]]
        m.gnss_std = float(meas.gnss_std)
        m.gyro_valid, m.gyro_dropout = meas.gyro_valid, meas.gyro_dropout
        m.heading = float(meas.heading[0])
        m.gyro_std = float(meas.gyro_std)
        m.tau = list(state.tau)
        self.msg = m
        self.pub_meas.publish(m)
        if meas.gnss_valid:
            p = PoseWithCovarianceStamped()
            p.header = m.header
            p.pose.pose.position.x, p.pose.pose.position.y = m.position
            p.pose.pose.orientation.w = 1.0
            cov = [0.0] * 36
            cov[0] = cov[7] = m.gnss_std ** 2
            cov[14] = cov[21] = cov[28] = cov[35] = UNMEASURED_VARIANCE
            p.pose.covariance = cov
            self.pub_gnss.publish(p)
        if meas.gyro_valid:
            g = Imu()
            g.header = m.header
            q = g.orientation
            q.x, q.y, q.z, q.w = yaw_to_quaternion(m.heading)
            g.orientation_covariance = [UNMEASURED_VARIANCE, 0.0, 0.0, 0.0,
                                        UNMEASURED_VARIANCE, 0.0, 0.0, 0.0, m.gyro_std ** 2]
            g.angular_velocity_covariance[0] = -1.0
            g.linear_acceleration_covariance[0] = -1.0
            self.pub_gyro.publish(g)


def main(args=None):
    """Entry point of sensor_node."""
    raise SystemExit(run(SensorNode, "sensor_node", args))


if __name__ == "__main__":
    main()
