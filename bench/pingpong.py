"""Bare DDS ping-pong with the suite's topology and message types, and no computation.

Roles (one process each, or all three as nodes of one process: ROLE ``composed``), as in
the lockstep loop:
  plant:      publishes state (+ odom, environment/force, /clock) for step k, waits for tau k
  waypoint:   answers each state with a reference of the same step and, as waypoint_node's
              send_ahead (default) does, one of the next step
  controller: answers each (state, reference) pair with tau (+ tau_wrench, controller/status)
This is the floor that plant_node + waypoint_node + rafc_node are measured against (and, with
``composed``, the same nodes composed in one process and one executor). As in
the suite, a message lost at the start (sent before its reader matched) is recovered: the
plant resends state k after RESEND_S without tau k, the waypoint answers a repeated state
with its references again, the controller a repeated, answered state with the same tau; the
plant prints how often it resent (PINGPONG_RESENT), which a measurement should show as 0.

usage: python bench/pingpong.py plant|waypoint|controller|composed N_STEPS
"""
import sys
import time

import rclpy
from rclpy.task import Future
from dps_common import topics
from dps_common.node import make_executor
from dps_msgs.msg import ControlForce, ControllerStatus, EnvironmentForce, Reference, VesselState
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Clock

RESEND_S = 1.0   # the plant resends a state unanswered this long (wall s)


def set_done(state, value):
    """Set a role's ``done`` flag; True completes its ``ended`` future (ends the spin)."""
    state["done"] = value
    if value and not state["ended"].done():
        state["ended"].set_result(True)


def make_role(role, n):
    """Create ROLE's node for n steps; return (node, its state dict, start function or None).

    The plant's state dict has ``done`` once step n is answered, ``t0``, ``sent`` (wall s
    of the last state sent) and ``resent``; its start function waits until both peers
    subscribe to state and sends step 0.
    """
    node = rclpy.create_node(f"pingpong_{role}")
    qos, qos_in = topics.publisher_qos(), topics.subscription_qos()   # the suite's QoS
    state = {"k": 0, "done": False, "t0": None, "sent": 0.0, "resent": 0, "ended": Future()}
    if role == "plant":
        pub = node.create_publisher(VesselState, topics.STATE, qos)
        pub_env = node.create_publisher(EnvironmentForce, topics.ENVIRONMENT, qos)
        pub_odom = node.create_publisher(Odometry, topics.ODOM, topics.publisher_qos())
        pub_clock = node.create_publisher(Clock, topics.CLOCK, topics.publisher_qos())
        msg, env, odom, clock = VesselState(), EnvironmentForce(), Odometry(), Clock()

        def send():
            msg.step = env.step = state["k"]
            topics.stamp_from_seconds(msg.header.stamp, state["k"] * 0.1)
            clock.clock = odom.header.stamp = env.header.stamp = msg.header.stamp
            pub.publish(msg)
            pub_clock.publish(clock)
            pub_odom.publish(odom)
            if state["k"]:
                pub_env.publish(env)

        def on_tau(m):
            if m.step != state["k"]:
                return
            state["k"] += 1
            if state["k"] > n:
                set_done(state, True)
                return
            send()
            state["sent"] = time.perf_counter()

        def start():
            while pub.get_subscription_count() < 2:
                time.sleep(0.05)  # discovery runs in the middleware threads
            state["t0"] = state["sent"] = time.perf_counter()
            send()

        state["send"] = send
        node.create_subscription(ControlForce, topics.TAU, on_tau, qos_in)
        return node, state, start
    if role == "waypoint":
        pub = node.create_publisher(Reference, topics.REFERENCE, qos)
        ref = Reference()
        seen, sent = set(), set()

        def on_state(m):
            repeat = m.step in seen
            seen.add(m.step)
            for j in (m.step, m.step + 1):     # step k's reference normally went ahead
                if repeat or j not in sent:
                    ref.step = j
                    topics.stamp_from_seconds(ref.header.stamp, j * 0.1)
                    pub.publish(ref)
                    sent.add(j)
            set_done(state, m.step >= n)

        node.create_subscription(VesselState, topics.STATE, on_state, qos_in)
        return node, state, None
    pub = node.create_publisher(ControlForce, topics.TAU, qos)
    pub_w = node.create_publisher(WrenchStamped, topics.WRENCH, topics.publisher_qos())
    pub_s = node.create_publisher(ControllerStatus, topics.STATUS, qos)
    tau, wrench, status = ControlForce(), WrenchStamped(), ControllerStatus()
    state["answered"] = False
    pending = {"state": {}, "ref": {}}

    def pair(kind, m):
        if kind == "state" and m.step == tau.step and state["answered"]:
            pub.publish(tau)                # a repeated state: the same answer
            return
        pending[kind][m.step] = m
        for k in sorted(set(pending["state"]) & set(pending["ref"])):
            s = pending["state"].pop(k)
            pending["ref"].pop(k)
            tau.step, tau.header.stamp = k, s.header.stamp
            wrench.header.stamp = status.header.stamp = s.header.stamp
            pub.publish(tau)
            pub_w.publish(wrench)
            pub_s.publish(status)
            state["answered"] = True
            set_done(state, k >= n)

    node.create_subscription(VesselState, topics.STATE, lambda m: pair("state", m), qos_in)
    node.create_subscription(Reference, topics.REFERENCE, lambda m: pair("ref", m), qos_in)
    return node, state, None


def main():
    """Play ROLE for N_STEPS lockstep steps; the plant prints the wall time (PINGPONG_WALL).

    ROLE ``composed``: the three roles as nodes of this one process on one executor.
    """
    role, n = sys.argv[1], int(sys.argv[2])
    roles = ("waypoint", "controller", "plant") if role == "composed" else (role,)
    rclpy.init()
    made = {r: make_role(r, n) for r in roles}
    executor = make_executor()  # the same executor as the suite's nodes
    for node, _, _ in made.values():
        executor.add_node(node)
    # the plant's process (the composed one included) ends with the plant, a peer's by itself
    ends, plant = made.get("plant", made[roles[0]])[1], None
    timeout = 0.5
    if "plant" in made:
        _, plant, start = made["plant"]
        timeout = 0.1
        start()
    while not ends["done"]:
        # as dps_common.node.run_nodes spins: no Python between callbacks until the end
        executor.spin_until_future_complete(ends["ended"], timeout_sec=timeout)
        if plant is not None and not plant["done"] and \
                time.perf_counter() - plant["sent"] > RESEND_S:
            plant["send"]()
            plant["sent"] = time.perf_counter()
            plant["resent"] += 1
    if plant is not None:
        print(f"PINGPONG_WALL {time.perf_counter() - plant['t0']:.6f}", flush=True)
        print(f"PINGPONG_RESENT {plant['resent']}", flush=True)
    for node, _, _ in made.values():
        node.destroy_node()
    rclpy.shutdown()


if __name__ == "__main__":
    main()
