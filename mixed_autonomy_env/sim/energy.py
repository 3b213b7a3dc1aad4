"""Tractive energy of a vehicle (Flow's energy_consumption power model)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

GRAVITY = 9.81  # [m/s^2]


@dataclass(frozen=True)
class PowerModel:
    """P = M·v·a + M·g·C_r·v + ½·ρ·A·C_a·v³, counting positive power only.

    Attributes:
        mass: Vehicle mass M [kg].
        rolling_resistance: C_r [].
        drag_coefficient: C_a [].
        air_density: ρ [kg/m^3].
        frontal_area: A [m^2].
    """

    mass: float = 1200.0
    rolling_resistance: float = 0.005
    drag_coefficient: float = 0.3
    air_density: float = 1.225
    frontal_area: float = 2.6

    def power(self, speed: np.ndarray, accel: np.ndarray) -> np.ndarray:
        """Tractive power, clipped at zero [W]."""
        p = (
            self.mass * speed * accel
            + self.mass * GRAVITY * self.rolling_resistance * speed
            + 0.5
            * self.air_density
            * self.frontal_area
            * self.drag_coefficient
            * speed**3
        )
        return np.maximum(p, 0.0)

    def energy(self, speed: np.ndarray, accel: np.ndarray, dt: float) -> np.ndarray:
        """Energy spent over a step of ``dt`` seconds [J]."""
        return self.power(speed, accel) * dt
