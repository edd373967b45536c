"""The actuator's time constant and the chattering frequency it causes (eqs. 18-22): the
rule `ranges.derivatives` defaults by, so it sits below the configuration it serves."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol


class Actuator(Protocol):
    """The servo-valve's and the hydraulic circuit's lags ([actuator], `ActuatorConfig`)."""

    @property
    def omega_v(self) -> float: ...
    @property
    def zeta_v(self) -> float: ...
    @property
    def omega_h(self) -> float: ...
    @property
    def zeta_h(self) -> float: ...
    @property
    def K_omega(self) -> float: ...


@dataclass(frozen=True)
class Chattering:
    """mu = max(mu_v, mu_h), mu = 1 / (zeta w0) for the servo-valve and the hydraulic circuit,
    and w_c = K_omega / mu."""

    mu_v: float
    mu_h: float
    mu: float
    dominant: str
    omega_c: float


def chattering(actuator: Actuator) -> Chattering:
    """The slower of the two second-order lags sets mu, and mu sets the chattering frequency."""
    mu_v = 1.0 / (actuator.zeta_v * actuator.omega_v)
    mu_h = 1.0 / (actuator.zeta_h * actuator.omega_h)
    mu = max(mu_v, mu_h)
    dominant = "servo-valve" if mu_v >= mu_h else "hydraulic circuit"
    return Chattering(mu_v, mu_h, mu, dominant, actuator.K_omega / mu)
