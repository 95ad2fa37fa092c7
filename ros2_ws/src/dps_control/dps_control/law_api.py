"""What a control law of your own builds on: the built-in laws' base class and helpers.

``ControllerBase`` is the base of every built-in law (dps_control.controllers): it takes
``(vessel, dt, batch, gains)``, checks them, derives the PD core (Kp = m wn^2,
Kd = 2 zeta wn m - d per DOF, so ``gains_class`` must have ``wn`` and ``zeta``, e.g. by
subclassing ``PDGains``), batches and checks the inputs of ``update`` and calls the law's
``_compute(eta, nu, eta_d, eta_d_dot)`` with (B, 3) arrays (eta NED m, m, rad; nu body m/s,
m/s, rad/s). ``_compute`` returns a ``ControlOutput`` (tau, tau_cmd body N, N, N*m, saturated
flags, ``status``, e.g. ``plain_status``). ``set_gains`` (live gains), ``use_applied_force``
/ ``applied`` (the thrust allocation's feedback) and ``export_state`` / ``import_state`` (a
redundant pair) come with it. ``body_errors`` gives the body-frame errors, ``saturate`` the
suite's one saturation rule. The interface in full: docs/plugins.md.
"""
import numpy as np
from dps_common.marine import DOFS, saturate
from dps_common.schema import setting

from dps_control.controllers import ControlOutput, PDGains, body_errors
from dps_control.controllers import _Controller as ControllerBase

__all__ = ["ControllerBase", "ControlOutput", "PDGains", "DOFS", "body_errors", "saturate",
           "setting", "plain_status", "STATUS_KEYS"]

#: the entries of ControlOutput.status (each (B, 3); projection_active bool)
STATUS_KEYS = ("s", "delta_rc", "theta_min", "theta_max", "theta_norm", "projection_active")


def plain_status(batch, s=None):
    """Status of a law without fuzzy consequents: ``s`` (B, 3) (or zeros), zeros elsewhere."""
    out = {k: np.zeros((batch, 3)) for k in STATUS_KEYS[:-1]}
    out["projection_active"] = np.zeros((batch, 3), dtype=bool)
    if s is not None:
        out["s"] = np.asarray(s, dtype=float)
    return out
