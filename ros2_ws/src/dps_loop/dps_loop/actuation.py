"""Actuation stage ``thrusters`` of the in-memory loop: allocation plus the thruster plant.

Step k, exactly as the lockstep ROS loop does it (thrust_allocator and plant_node with
``actuation:=thrusters``):

1. the controller's saturated tau_k (ControlForce.tau) and the thrusters' state at t_k
   (thrusters/state: thrust, angle, available) go to the allocator
   (dps_control.allocation.Allocator, one per vessel);
2. the controller is told the force the allocation attains (thrusters/allocation
   tau_allocated), which its anti-windup uses (use_applied_force);
3. the plant (dps_sim.thrusters.ThrusterPlant) integrates step k with the commanded
   propeller speeds and angles (thrusters/command).

The stage adds per step k (B, n, m) arrays ``thrust`` (measured at t_k, N), ``rpm``,
``angle`` (rad), ``available``, ``thrust_cmd`` (N), ``rpm_cmd``, ``angle_cmd`` and (B, n, 3)
``tau_allocated``, ``tau_unattained``, ``tau_applied`` (the plant's mean force over the
step, VesselState.tau of step k + 1).
"""
import numpy as np
from dps_common.faults import check_targets
from dps_common.thrusters import load_layout
from dps_control.allocation import Allocator, AllocatorConfig
from dps_sim.thrusters import ThrusterPlant


class ThrusterActuation:
    """Actuation stage ``thrusters`` (see the module docstring)."""

    #: fault targets this stage models (dps_common.faults.Fault.target kinds)
    FAULT_TARGETS = ("thruster",)

    @staticmethod
    def check_faults(sc, faults):
        """Raise a one-line ValueError for a thruster fault the scenario's layout lacks."""
        check_targets(faults, thrusters=load_layout(sc.thrusters_file).m)

    @staticmethod
    def make_plant(sc, seeds):
        """Build the plant of a run: ThrusterPlant with the scenario's layout and faults."""
        return ThrusterPlant(sc.plant_config(), seeds, layout=load_layout(sc.thrusters_file),
                             faults=sc.faults)

    def __init__(self, sc, plant):
        if not isinstance(plant, ThrusterPlant):
            raise ValueError(f"scenario {sc.name}: actuation 'thrusters' needs a ThrusterPlant")
        self.plant = plant
        self.layout = plant.layout
        config = sc.allocator if sc.allocator is not None else AllocatorConfig()
        self.allocators = [Allocator(self.layout, sc.dt, config) for _ in range(plant.batch)]
        self.controller = None

    def bind_controller(self, controller):
        """Give the controller the attained force from now on (its anti-windup uses it)."""
        controller.use_applied_force(True)
        self.controller = controller

    def outputs(self, B, n):
        """Per-thruster and allocation arrays of every step."""
        m = self.layout.m
        out = {key: np.empty((B, n, m)) for key in ("thrust", "rpm", "angle", "thrust_cmd",
                                                    "rpm_cmd", "angle_cmd")}
        out["available"] = np.empty((B, n, m), dtype=bool)
        for key in ("tau_allocated", "tau_unattained", "tau_applied"):
            out[key] = np.empty((B, n, 3))
        return out

    def apply(self, k, res, out):
        """Allocate tau_k, feed the attained force back, integrate step k."""
        p = self.plant
        thrust, angle, available = p.thrust.copy(), p.alpha.copy(), p.available
        out["thrust"][:, k], out["rpm"][:, k] = thrust, p.rpm
        out["angle"][:, k], out["available"][:, k] = angle, available
        B, m = thrust.shape
        rpm = np.empty((B, m))
        ang = np.empty((B, m))
        att = np.empty((B, 3))
        for b, alloc in enumerate(self.allocators):
            a = alloc.allocate(res.tau[b], thrust[b], angle[b], available[b])
            rpm[b], ang[b], att[b] = a.rpm, a.angle, a.tau_allocated
            out["thrust_cmd"][b, k] = a.thrust
            out["tau_unattained"][b, k] = a.tau_unattained
        out["rpm_cmd"][:, k], out["angle_cmd"][:, k] = rpm, ang
        out["tau_allocated"][:, k] = att
        if self.controller is not None:
            self.controller.applied(att)
        out["tau_applied"][:, k] = p.step_thrusters(rpm, ang)
