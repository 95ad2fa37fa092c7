"""A saturated PD law as a plugin of the DPS suite (docs/plugins.md).

``tau_cmd = -Kp e - Kd e_dot`` per DOF, with ``e = J(psi)^T (eta - eta_d)`` (heading
wrapped), ``e_dot = nu - J(psi)^T eta_d_dot`` (body frame), ``Kp = m wn^2``,
``Kd = 2 zeta wn m - d`` from the nominal diagonals (the suite's PD core), then saturated to
``limit_fraction`` of the vessel's force limits (N, N, N*m). No integral action: it settles
off station in a current, which the scores show.

Use it as ``dps_example_law.saturated_pd:SaturatedPD`` (this folder on PYTHONPATH) or, once
installed (``pip install examples/dps_example_law``), by its entry point name
``saturated_pd`` (group ``dps.controllers``).
"""
from dataclasses import dataclass

from dps_control.law_api import (DOFS, ControllerBase, ControlOutput, PDGains, body_errors,
                                 plain_status, saturate, setting)


@dataclass
class SaturatedPDGains(PDGains):
    """Gains of the saturated PD: the PD core (wn, zeta) and the share of the limits used."""

    wn: tuple = setting((0.08, 0.08, 0.08), "natural frequency; Kp = m wn^2", "rad/s",
                        min=1e-4, max=10.0, live=True, elements=DOFS)
    zeta: tuple = setting((1.0, 1.0, 1.0), "damping ratio; Kd = 2 zeta wn m - d",
                          min=1e-3, max=20.0, live=True, elements=DOFS)
    limit_fraction: float = setting(0.9, "share of the vessel's force limits the law "
                                    "commands at most", min=0.05, max=1.0, live=True)


class SaturatedPD(ControllerBase):
    """PD with a box saturation at limit_fraction of tau_min, tau_max (no adaptive state)."""

    name = "saturated_pd"
    uses_fuzzy = False
    gains_class = SaturatedPDGains

    def _compute(self, eta, nu, eta_d, eta_d_dot):
        _, e, e_dot = body_errors(eta, nu, eta_d, eta_d_dot)
        tau_cmd = -self.Kp * e - self.Kd * e_dot
        f = self.gains.limit_fraction
        tau, sat = saturate(tau_cmd, f * self.tau_min, f * self.tau_max)
        return ControlOutput(tau, tau_cmd, sat, plain_status(self.batch, e_dot + self.lam * e))
