"""plant_node: the Northern Clipper plant (dps_sim.plant core) on ROS 2.

Publishes `state` (dps_msgs/VesselState) every step, `odom` (its nav_msgs/Odometry mirror,
frames odom_ned / base_link_fsd, every `odom_every` steps), `environment/force` and
`/clock`; subscribes `tau` (dps_msgs/ControlForce).

Modes: lockstep (default: step k+1 is integrated only once the ControlForce answering step
k has arrived; deterministic; no answer within `lockstep_timeout_s` stops the run; with
`pace` > 0, live runs, the state of step k+1 goes out no earlier than k+1 steps of dt / pace
wall seconds after the start: pacing only waits, so what is computed is the same) or
realtime (paced at `rate` x real time, zero-order hold; a tau older than `tau_timeout_s` is
replaced by zero). Step 0 waits for `wait_for_subscribers` readers of `state` and a
publisher of `tau` (realtime with wait_for_subscribers 0: for nothing); a state whose
answer has not come is resent after `resend_after_s`. A ControlForce holding NaN/Inf, or
answering another step, is rejected and counted. With `actuation:=thrusters` the plant is
dps_sim.thrusters.ThrusterPlant (the layout of `thrusters_file`), takes `thrusters/command`
instead of `tau`, publishes `thrusters/state` after every `state` and applies the `faults`
parameter (dps_common.faults).

Parameters: the plant (dps_sim.plant.PlantConfig: `dt`, `M`, `D`, `tau_max`, `tau_min`,
`initial_eta`, `initial_nu`, `uncertainty`, `environment.*`; read-only), `thrusters_file`,
`faults` and the node's own (PlantNodeSettings below; the timeouts, `rate`,
`progress_interval_s` and `odom_every` are live). Manual: docs/nodes.md.
"""
import math
import time
from dataclasses import dataclass

import numpy as np
from dps_common import faults as faultlib
from dps_common import topics
from dps_common.marine import observed_eta, yaw_to_quaternion
from dps_common.node import SuiteNode, run
from dps_common.params import ParameterError
from dps_common.schema import setting
from dps_common.thrusters import ThrusterFileSettings
from dps_msgs.msg import (
    ControlForce,
    EnvironmentForce,
    ThrusterCommand,
    ThrusterState,
    VesselState,
)
from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Clock

from dps_sim.plant import Plant, PlantConfig
from dps_sim.thrusters import ThrusterPlant


@dataclass
class PlantNodeSettings:
    """Settings of plant_node itself (the plant's are PlantConfig)."""

    mode: str = setting("lockstep", "stepping mode", choices=("lockstep", "realtime"))
    actuation: str = setting("generalized", "what drives the hull: the saturated tau of `tau` "
                             "(generalized) or per-thruster commands of `thrusters/command` "
                             "(thrusters)", choices=("generalized", "thrusters"))
    seed: int = setting(0, "seed of the sea state and of the parameter uncertainty",
                        min=0, max=2**31 - 1)
    rate: float = setting(1.0, "realtime pace: simulated seconds per wall second", min=1e-3,
                          max=1000.0, live=True)
    duration_s: float = setting(0.0, "run length in simulated seconds (0 = until stopped)",
                                "s", min=0.0, max=1.0e7)
    lockstep_timeout_s: float = setting(10.0, "lockstep: wall time to wait for a "
                                        "ControlForce before the run fails", "s", min=0.01,
                                        max=3600.0, live=True)
    startup_timeout_s: float = setting(60.0, "lockstep: wall time to wait for the first "
                                       "ControlForce", "s", min=0.01, max=3600.0, live=True)
    resend_after_s: float = setting(1.0, "lockstep: resend the state when its ControlForce "
                                    "has not come after this long (wall time)", "s",
                                    min=0.01, max=3600.0, live=True)
    wait_for_subscribers: int = setting(0, "publish step 0 only once `state` has this many "
                                        "matched subscriptions (and `tau` a publisher)",
                                        min=0, max=100)
    start_delay_s: float = setting(0.0, "then wait this long before step 0 (wall time)",
                                   "s", min=0.0, max=60.0)
    tau_timeout_s: float = setting(1.0, "realtime watchdog: largest age of tau in simulated "
                                   "time before zero is applied", "s", min=0.0, max=3600.0,
                                   live=True)
    publish_clock: bool = setting(True, "publish /clock with the simulation time")
    odom_every: int = setting(1, "publish the odom mirror of the state (nav_msgs/Odometry) "
                              "at the steps k with k % odom_every == 0 (0 = never; `state` "
                              "goes out at every step)", min=0, max=1000000, live=True)
    pace: float = setting(0.0, "lockstep: at most this many simulated seconds per wall "
                          "second (0 = as fast as the loop goes); it only waits, the results "
                          "are the same", min=0.0, max=10000.0, live=True)
    progress_interval_s: float = setting(0.0, "log progress (sim time, percent, ETA) every "
                                         "this many simulated seconds (0 = off)", "s",
                                         min=0.0, max=1.0e7, live=True)
    earth_frame: str = setting(topics.EARTH_FRAME, "frame id of eta (earth-fixed NED)")
    body_frame: str = setting(topics.BODY_FRAME, "frame id of nu and tau (body FSD)")


class PlantNode(SuiteNode):
    """Thin ROS wrapper of dps_sim.plant.Plant (one vessel)."""

    SETTINGS = ((PlantConfig, ""), (PlantNodeSettings, ""), (ThrusterFileSettings, ""))
    EXTRA_PARAMETERS = ("faults",)

    def __init__(self, **node_kwargs):
        super().__init__("plant_node", **node_kwargs)
        self.config = self.declare_settings(PlantConfig)
        self.settings = p = self.declare_settings(PlantNodeSettings, apply=self._set_node)
        layout_file = self.declare_settings(ThrusterFileSettings).thrusters_file
        fault_list = self.declare_faults("time_s=1800 thruster=4 mode=zero")
        self.thrusters = p.actuation == "thrusters"
        try:
            if self.thrusters:
                self.plant = ThrusterPlant(self.config, [p.seed], layout=layout_file or None,
                                           faults=fault_list)
            else:
                if faultlib.thruster_faults(fault_list):
                    raise ValueError(f"parameter 'faults' = {self.fault_text}: thruster "
                                     f"faults need actuation:=thrusters")
                self.plant = Plant(self.config, [p.seed])
        except ValueError as exc:
            raise ParameterError(" ".join(str(exc).split())) from None
        self.lockstep = p.mode == "lockstep"
        self.dt = self.config.dt
        self.started = False
        self.subscribers_seen = None  # wall time the start conditions were met
        self.rejected = {"nonfinite": 0, "wrong_step": 0}
        self.resent = 0
        self.repeats = 0      # answers to a resent state that came after the first one
        self.tau_valid = np.zeros(3)
        self.tau_step = None  # step answered by tau_valid (None: none yet)
        self.watchdog_warned = False
        self.last_progress = self.last_sent = time.monotonic()
        self.n_steps = int(round(p.duration_s / self.dt)) if p.duration_s > 0 else None
        self.wall_start = time.monotonic()
        self.realtime_timer = None
        self.pace_anchor = None   # paced lockstep: (wall time, step, pace) of the schedule
        self.pace_pending = False  # a paced state waits for its time
        self.pace_timer = None
        if self.lockstep:
            self.pace_timer = self.create_timer(1.0, self._on_pace_due)
            self.pace_timer.cancel()

        qos = topics.publisher_qos()
        self.pub_state = self.counted_publisher(VesselState, topics.STATE, qos)
        self.pub_env = self.counted_publisher(EnvironmentForce, topics.ENVIRONMENT, qos)
        self.pub_odom = self.counted_publisher(Odometry, topics.ODOM, qos)
        self.pub_clock = (self.counted_publisher(Clock, topics.CLOCK, qos)
                          if p.publish_clock else None)
        if self.thrusters:
            lay = self.plant.layout
            self.cmd_valid = (np.zeros(lay.m), lay.alpha0.copy())
            self.pub_thrusters = self.counted_publisher(ThrusterState, topics.THRUSTER_STATE,
                                                        qos)
            self.thruster_msg = ThrusterState()
            self.thruster_msg.header.frame_id = p.body_frame
            self.thruster_msg.name = list(lay.names)
            self.sub_tau = self.create_subscription(ThrusterCommand, topics.THRUSTER_COMMAND,
                                                    self.on_thruster_command,
                                                    topics.subscription_qos())
            self.command_topic = topics.THRUSTER_COMMAND
        else:
            self.sub_tau = self.create_subscription(ControlForce, topics.TAU, self.on_tau,
                                                    topics.subscription_qos())
            self.command_topic = topics.TAU
        self._what = "ThrusterCommand" if self.thrusters else "ControlForce"
        self.state_msg = VesselState()
        self.state_msg.header.frame_id = p.earth_frame
        self.odom_msg = Odometry()
        self.odom_msg.header.frame_id = p.earth_frame
        self.odom_msg.child_frame_id = p.body_frame
        self.env_msg = EnvironmentForce()
        self.env_msg.header.frame_id = p.body_frame
        self.clock_msg = Clock()
        self.create_timer(0.05, self.on_supervise)
        self.get_logger().info(
            f"plant ready: mode={p.mode} dt={self.dt} seed={p.seed} "
            f"duration={p.duration_s} s, environment "
            f"{'on' if self.config.environment.enabled else 'off'}, actuation {p.actuation}")
        if self.thrusters:
            for line in self.plant.layout.describe():
                self.get_logger().info(f"thruster {line}")
            for f in self.plant.faults:
                self.get_logger().info(f"fault: {faultlib.format_fault(f)}")

    def _set_node(self, settings):
        rate_changed = settings.rate != self.settings.rate
        self.settings = settings
        if rate_changed and self.realtime_timer is not None:
            self.destroy_timer(self.realtime_timer)
            self.realtime_timer = self.create_timer(self.dt / settings.rate,
                                                    self.on_realtime_tick)

    # -- publishing ---------------------------------------------------------------------
    def publish_state(self):
        """State first (the controller waits for it), then /clock and the odom mirror.

        The mirror goes out at the steps k with k % odom_every == 0 (never with 0).
        """
        self.last_sent = time.monotonic()
        k = self.plant.k
        t = k * self.dt
        eta = observed_eta(self.plant.eta[0])
        nu = self.plant.nu[0]
        m = self.state_msg
        topics.stamp_from_seconds(m.header.stamp, t)
        m.step = k
        m.eta = eta.tolist()
        m.nu = nu.tolist()
        m.tau = (self.plant.last_tau[0].tolist() if k > 0 else [0.0, 0.0, 0.0])
        self.pub_state.publish(m)
        if self.thrusters:
            self.publish_thrusters(m.header.stamp, k)
        if self.pub_clock is not None:
            self.clock_msg.clock = m.header.stamp
            self.pub_clock.publish(self.clock_msg)
        every = self.settings.odom_every
        if not every or k % every:
            return
        o = self.odom_msg
        o.header.stamp = m.header.stamp
        o.pose.pose.position.x, o.pose.pose.position.y = float(eta[0]), float(eta[1])
        q = o.pose.pose.orientation
        q.x, q.y, q.z, q.w = yaw_to_quaternion(eta[2])
        o.twist.twist.linear.x, o.twist.twist.linear.y = float(nu[0]), float(nu[1])
        o.twist.twist.angular.z = float(nu[2])
        self.pub_odom.publish(o)

    def publish_thrusters(self, stamp, k):
        """Publish thrusters/state of step k (thrust, rpm, angle, available at t_k)."""
        pl = self.plant
        t = self.thruster_msg
        t.header.stamp = stamp
        t.step = k
        t.thrust = pl.thrust[0].tolist()
        t.rpm = pl.rpm[0].tolist()
        t.angle = pl.alpha[0].tolist()
        t.available = [bool(v) for v in pl.available[0]]
        self.pub_thrusters.publish(t)

    def publish_environment(self):
        """Publish the loads at the start of the step just integrated (step k-1)."""
        loads = self.plant.last_loads
        e = self.env_msg
        topics.stamp_from_seconds(e.header.stamp, (self.plant.k - 1) * self.dt)
        e.step = self.plant.k - 1
        e.wave = loads["wave"][0].tolist()
        e.wind = loads["wind"][0].tolist()
        e.current_velocity = loads["current_velocity"][0].tolist()
        e.current = loads["current"][0].tolist()
        self.pub_env.publish(e)

    def advance(self, command):
        """Integrate one step with tau, or (rpm, angle) in thrusters mode; publish results.

        Paced lockstep (``pace`` > 0): the results go out when due (``_on_pace_due``).
        """
        if self.thrusters:
            self.plant.step_thrusters(*command)
        else:
            self.plant.step(command)
        wait = self._pace_delay()
        if wait > 0.0:
            self.pace_pending = True
            self.pace_timer.timer_period_ns = max(1, int(wait * 1e9))
            self.pace_timer.reset()
            return
        self.publish_step()

    def _pace_delay(self):
        """Paced lockstep: wall seconds until the state of step k is due (0.0: now)."""
        pace = self.settings.pace
        if not self.lockstep or pace <= 0.0:
            self.pace_anchor = None
            return 0.0
        now, k, period = time.monotonic(), self.plant.k, self.dt / pace
        a = self.pace_anchor
        if a is None or a[2] != pace:
            a = self.pace_anchor = (self.last_sent, k - 1, pace)
        due = a[0] + (k - a[1]) * period
        if now - due > period:            # behind: re-anchor instead of catching up
            self.pace_anchor = (now, k, pace)
            return 0.0
        return max(0.0, due - now)

    def _on_pace_due(self):
        """Publish the paced state: it is due."""
        self.pace_timer.cancel()
        if self.pace_pending and not self.done:
            self.pace_pending = False
            self.publish_step()

    def publish_step(self):
        """Publish the results of the step just integrated; log progress; end at duration_s."""
        self.publish_state()
        self.publish_environment()
        self.last_progress = time.monotonic()
        every = int(round(self.settings.progress_interval_s / self.dt))
        if every and self.plant.k % every == 0:
            self.log_progress()
        if self.n_steps is not None and self.plant.k >= self.n_steps:
            self.complete()

    def log_progress(self):
        """One 'progress:' line (simulated time, percent, wall time, ETA)."""
        t = self.plant.k * self.dt
        wall = time.monotonic() - self.wall_start
        if self.n_steps:
            frac = self.plant.k / self.n_steps
            eta_s = wall * (1.0 - frac) / frac if frac > 0 else float("nan")
            self.get_logger().info(f"progress: t = {t:.0f} s of {self.n_steps * self.dt:.0f} s "
                                   f"({100 * frac:.1f} %), wall {wall:.0f} s, ETA {eta_s:.0f} s")
        else:
            self.get_logger().info(f"progress: t = {t:.0f} s, wall {wall:.0f} s")

    def complete(self):
        """Log the summary line and end: the run reached duration_s."""
        bad = sum(self.rejected.values())
        wall = time.monotonic() - self.wall_start
        self.get_logger().info(
            f"run complete: {self.plant.k} steps, t = {self.plant.k * self.dt:.1f} s, "
            f"wall {wall:.3f} s, rejected commands: {bad} {self.rejected}, states resent: "
            f"{self.resent}, repeated answers ignored: {self.repeats}")
        self.finish()

    # -- callbacks -----------------------------------------------------------------------
    def on_supervise(self):
        """Start gate, lockstep resend and timeout (every 50 ms of wall time)."""
        if self.done:
            return
        now = time.monotonic()
        p = self.settings
        if not self.started:
            if self.subscribers_seen is None:
                missing = self._start_missing()
                if missing:
                    if self.lockstep and now - self.wall_start > p.startup_timeout_s:
                        self.fail(f"lockstep: no {self._what} for step 0 within "
                                  f"{p.startup_timeout_s:g} s: {missing} (is a controller "
                                  f"running on ROS_DOMAIN_ID?)")
                    return
                self.subscribers_seen = now
            if now - self.subscribers_seen >= p.start_delay_s:
                self.started = True
                self.last_progress = self.wall_start = now
                self.publish_state()
                if not self.lockstep:
                    self.realtime_timer = self.create_timer(self.dt / p.rate,
                                                            self.on_realtime_tick)
            return
        if self.lockstep and not self.pace_pending:
            limit = p.startup_timeout_s if self.tau_step is None else p.lockstep_timeout_s
            if now - self.last_progress > limit:
                self.fail(f"lockstep: no {self._what} for step {self.plant.k} within "
                          f"{limit:g} s (is a controller running on ROS_DOMAIN_ID?)")
            elif now - self.last_sent > p.resend_after_s:
                self.resent += 1
                self.pub_state.publish(self.state_msg)    # the same state k again
                if self.thrusters:
                    self.pub_thrusters.publish(self.thruster_msg)
                self.last_sent = now

    def _start_missing(self):
        """Return what the start still waits for ('' when nothing).

        Matched subscriptions of `state`, and a matched publisher of `tau`: always in
        lockstep, in realtime when the run waits for readers (a realtime plant started alone
        drifts at once).
        """
        have, want = self.pub_state.get_subscription_count(), self.settings.wait_for_subscribers
        if have < want:
            return f"`state` has {have} of {want} subscribers"
        if (self.lockstep or want) and self.sub_tau.get_publisher_count() < 1:
            return f"no publisher of `{self.command_topic}` matched"
        return ""

    def on_tau(self, msg):
        """Apply (lockstep: step) or hold (realtime) a valid command; reject a bad one."""
        if self.done or not self.started:
            return
        k = self.plant.k
        if self.lockstep and msg.step < k and self.tau_step is not None:
            self.repeats += 1     # a second answer to a resent state: already applied
            return
        tau = np.array(msg.tau, dtype=float)
        if not np.all(np.isfinite(tau)):
            self.rejected["nonfinite"] += 1
            self.get_logger().warn(
                f"rejected ControlForce for step {msg.step}: non-finite tau {tau.tolist()} "
                f"(rejected so far: {self.rejected['nonfinite']}); holding the previous tau")
            if self.lockstep and msg.step == k:
                self.tau_step = k
                self.advance(self.tau_valid)
            return
        if self.lockstep:
            if msg.step != k:
                self.rejected["wrong_step"] += 1
                self.get_logger().warn(
                    f"rejected ControlForce answering step {msg.step} while waiting for step {k} "
                    f"(rejected so far: {self.rejected['wrong_step']})")
                return
            self.tau_valid = tau
            self.tau_step = k
            self.advance(tau)
        else:
            if msg.step > k or (self.tau_step is not None and msg.step < self.tau_step):
                self.rejected["wrong_step"] += 1
                self.get_logger().warn(
                    f"rejected ControlForce answering step {msg.step} at step {k}")
                return
            self.tau_valid = tau
            self.tau_step = msg.step
            self.watchdog_warned = False

    def on_thruster_command(self, msg):
        """Thrusters mode: apply (lockstep: step) or hold (realtime) a valid command.

        A command with the wrong number of entries or NaN/Inf is rejected (counted, logged)
        and the previous valid command is held.
        """
        if self.done or not self.started:
            return
        k = self.plant.k
        if self.lockstep and msg.step < k and self.tau_step is not None:
            self.repeats += 1
            return
        m = self.plant.layout.m
        rpm, angle = np.array(msg.rpm, dtype=float), np.array(msg.angle, dtype=float)
        bad = None
        if rpm.shape != (m,) or angle.shape != (m,):
            bad = f"{rpm.size} rpm and {angle.size} angles for {m} thrusters"
        elif not (np.all(np.isfinite(rpm)) and np.all(np.isfinite(angle))):
            bad = f"non-finite rpm {rpm.tolist()} or angle {angle.tolist()}"
        if bad is not None:
            self.rejected["nonfinite"] += 1
            self.get_logger().warn(
                f"rejected ThrusterCommand for step {msg.step}: {bad} (rejected so far: "
                f"{self.rejected['nonfinite']}); holding the previous command")
            if self.lockstep and msg.step == k:
                self.tau_step = k
                self.advance(self.cmd_valid)
            return
        if self.lockstep:
            if msg.step != k:
                self.rejected["wrong_step"] += 1
                self.get_logger().warn(
                    f"rejected ThrusterCommand answering step {msg.step} while waiting for "
                    f"step {k} (rejected so far: {self.rejected['wrong_step']})")
                return
            self.cmd_valid = (rpm, angle)
            self.tau_step = k
            self.advance(self.cmd_valid)
        else:
            if msg.step > k or (self.tau_step is not None and msg.step < self.tau_step):
                self.rejected["wrong_step"] += 1
                self.get_logger().warn(
                    f"rejected ThrusterCommand answering step {msg.step} at step {k}")
                return
            self.cmd_valid = (rpm, angle)
            self.tau_step = msg.step
            self.watchdog_warned = False

    def on_realtime_tick(self):
        """Realtime: advance with the latest tau (zero when older than tau_timeout_s)."""
        if self.done:
            return
        k = self.plant.k
        tau = self.cmd_valid if self.thrusters else self.tau_valid
        age = math.inf if self.tau_step is None else (k - self.tau_step) * self.dt
        if age > self.settings.tau_timeout_s:
            tau = ((np.zeros(self.plant.layout.m), self.cmd_valid[1]) if self.thrusters
                   else np.zeros(3))
            if not self.watchdog_warned:
                self.watchdog_warned = True
                self.get_logger().warn(
                    f"watchdog: tau is {age:.2f} s old at t = {k * self.dt:.1f} s "
                    f"(limit {self.settings.tau_timeout_s} s); commanding zero until a fresh "
                    f"one")
        self.advance(tau)


def main(args=None):
    """Entry point of plant_node."""
    raise SystemExit(run(PlantNode, "plant_node", args))


if __name__ == "__main__":
    main()
