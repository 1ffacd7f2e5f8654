"""The emulated rig: the core's plant model seen through an encoder and a servo (no rclpy).

Times in s since the emulator started, angles in rad.  The device count is
``direction * plant counts + count_offset`` so the bridge must be zeroed; faults
(frozen counts, a sudden jump) are applied here so both device emulators share them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Optional

from wdm_core.encoder import nearest_count
from wdm_core.model import PlantModel, equilibrium_theta
from wdm_core.params import load_plant_params, load_test_model
from wdm_core.plant import Plant
from wdm_core.servo import ServoParams, servo_params


@dataclass(frozen=True)
class RigOptions:
    plant: str = 'experiment'          # wdm_core plant parameter set (name or YAML path)
    test_model: str = 'delta_wing'     # 'none', 'delta_wing', 'f18' or a YAML path
    counts_per_rev: int = 2048
    direction: int = 1
    count_offset: int = 0
    wing_counts_per_rev: int = 4096
    theta0: Optional[float] = None     # rad; None = rest angle at phi = 0 (servo at 0), else at rest there
                                       # with the servo at the trim incidence
    servo: ServoParams = field(default_factory=servo_params)  # the plant_sim servo defaults (wdm_core/servo.py)
    integration_rate_hz: float = 1000.0


class Rig:
    """Holds the plant; ``advance(t, phi_cmd)`` moves it to time t (s) under the held phi_cmd (rad)."""

    def __init__(self, opts: RigOptions) -> None:
        self.opts = opts
        p = load_plant_params(opts.plant)
        tm = load_test_model(opts.test_model)
        model = PlantModel(p, tm)
        theta0 = opts.theta0 if opts.theta0 is not None else equilibrium_theta(0.0, p, tm)
        self.plant = Plant(model, opts.servo, counts_per_rev=opts.counts_per_rev, theta0=theta0,
                           integration_rate_hz=opts.integration_rate_hz,
                           phi0=0.0 if opts.theta0 is None else None)
        self.t = 0.0
        self.frozen = False
        self.jump = 0
        self._frozen_counts: Optional[int] = None
        self.sample = self.plant.sample()

    def advance(self, t: float, phi_cmd: float) -> None:
        if t > self.t:
            self.plant.advance(phi_cmd, t)
            self.t = t
            self.sample = self.plant.sample()

    @property
    def theta(self) -> float:
        """True pitch angle, rad (what an inclinometer reads)."""
        return self.sample.theta_true

    @property
    def phi(self) -> float:
        """Actual wing incidence, rad."""
        return self.sample.phi_measured

    def counts(self) -> int:
        """The encoder's device count (not wrapped; the device emulators wrap it)."""
        live = self.opts.direction * int(self.sample.counts) + self.opts.count_offset + self.jump
        if self.frozen:
            if self._frozen_counts is None:
                self._frozen_counts = live
            return self._frozen_counts
        self._frozen_counts = None
        return live

    def wing_counts(self) -> int:
        return nearest_count(self.phi * self.opts.wing_counts_per_rev / (2.0 * math.pi))
