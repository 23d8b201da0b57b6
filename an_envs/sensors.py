"""Sensors: GPS positions, compass headings, scalar readings and the onboard velocity estimate.

Sec. II: position noise is band-limited white noise whose standard deviation is the receiver's
RMS accuracy, 1.8 m per axis; scalar-sensor noise is scaled the same way from the sensor's
sigma. Here both are sampled on one sensor clock at ``rate_hz``, by every drone at the same instants
(as eq 9's synchronised gradient estimate assumes), and held between samples.

The cluster controller (eq 8) also needs the cluster velocity ``C_dot_act``. A finite difference of
1.8 m GPS noise is useless for that, so, as on the AR.Drone, each vehicle reports its own onboard
velocity estimate (optical flow fused with inertial sensing): the true velocity plus small white
noise ``velocity_sigma``, refreshed every control step. Headings come from the compass with
``yaw_sigma``, on the sensor clock.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from ._validation import MAX_LENGTH, at_most, non_negative, positive
from .dynamics import RobotVectors

#: Largest noise sigma accepted, in each sensor's units: the longest length accepted
#: (``MAX_LENGTH``, m). Eq 9's plane fit overflowed for a GPS sigma near 1e100 m and for a
#: scalar one near 1e300; a noise twelve orders above any signal measures nothing either way.
MAX_SIGMA = MAX_LENGTH


@dataclass(frozen=True)
class SensorConfig:
    """Sensor noise and timing.

    Args:
        gps_sigma: GPS position noise, m per axis (1.8 m, Sec. II).
        rate_hz: sensor clock (GPS, compass, scalar) in Hz, 1 Hz by default (the usual output
            rate of consumer GPS receivers); its period must be a whole number of control periods.
            The default position gains need 1 Hz or faster: at 0.5 Hz the drones' yaw loop is
            unstable (docs/paper-notes.md, "Sensors"); it is not checked.
        scalar_sigma: scalar-sensor noise sigma in field units; None takes the field's documented
            default (``an_envs.fields.default_sensor_sigma``), or 0 for a field without one.
        velocity_sigma: onboard velocity-estimate noise, m/s per axis.
        yaw_sigma: compass heading noise, rad.
        yaw_rate_sigma: gyro yaw-rate noise, rad/s.

    Each sigma is at most :data:`MAX_SIGMA` in its units.
    """

    gps_sigma: float = 1.8
    rate_hz: float = 1.0
    scalar_sigma: float | None = None
    velocity_sigma: float = 0.1
    yaw_sigma: float = 0.02
    yaw_rate_sigma: float = 0.01

    def __post_init__(self) -> None:
        positive("SensorConfig.rate_hz", self.rate_hz)
        for name in ("gps_sigma", "scalar_sigma", "velocity_sigma", "yaw_sigma", "yaw_rate_sigma"):
            sigma = getattr(self, name)
            if sigma is not None:  # scalar_sigma's None: the field's default
                label = f"SensorConfig.{name}"
                at_most(label, non_negative(label, sigma), MAX_SIGMA)

    @classmethod
    def noiseless(cls, rate_hz: float = 1.0) -> SensorConfig:
        """Perfect sensors (still sampled and held at ``rate_hz``)."""
        return cls(0.0, rate_hz, 0.0, 0.0, 0.0, 0.0)

    def with_scalar_sigma(self, sigma: float) -> SensorConfig:
        """A copy whose scalar noise is ``sigma``."""
        return replace(self, scalar_sigma=sigma)

    def period_steps(self, dt: float) -> int:
        """Control steps per sensor sample; raises ``ValueError`` if not a whole number."""
        k = 1.0 / (self.rate_hz * dt)  # inf for a subnormal dt
        steps = round(k) if math.isfinite(k) else 0
        if steps < 1 or abs(k - steps) > 1e-9 * max(1.0, k):
            raise ValueError(
                f"SensorConfig.rate_hz={self.rate_hz!r} needs a period that is a whole number of "
                f"control periods dt={dt!r} (1 / (rate_hz dt) = {k!r})"
            )
        return steps


@dataclass
class Measurement(RobotVectors):
    """What the cluster senses, ``(B, n, ...)``. Policies see only this, never the truth."""

    pos: np.ndarray  # (B, n, 3) GPS positions, m
    yaw: np.ndarray  # (B, n) compass headings, rad
    reading: np.ndarray  # (B, n) scalar readings
    vel: np.ndarray  # (B, n, 3) onboard velocity estimates, m/s
    yaw_rate: np.ndarray  # (B, n) gyro yaw rates, rad/s
    sample_time: np.ndarray  # (B,) sim time of the last GPS/scalar sample, s

    def copy(self) -> Measurement:
        """A deep copy."""
        return Measurement(*(np.array(getattr(self, f)) for f in self.__dataclass_fields__))


def rate_estimates(vel, yaw_rate, noise):
    """The onboard estimates ``(vel, yaw_rate)``: the true rates plus :meth:`Sensors.rate_noise`.

    On NumPy arrays; the numba backend's control period (:mod:`an_envs.flight`) adds the same
    noise channel by channel.
    """
    return vel + noise[..., :3], yaw_rate + noise[..., 3]


class Sensors:
    """Draws measurements for a batch; every draw comes from the generator passed in."""

    def __init__(self, config: SensorConfig, scalar_sigma: float) -> None:
        self.config = config
        self.scalar_sigma = non_negative("scalar sensor sigma", scalar_sigma)
        c = config
        self._sample_sigma = np.array([c.gps_sigma] * 3 + [c.yaw_sigma, self.scalar_sigma])
        self._rate_sigma = np.array([c.velocity_sigma] * 3 + [c.yaw_rate_sigma])
        self._sample_noisy = bool(self._sample_sigma.any())
        self._rate_noisy = bool(self._rate_sigma.any())

    def sample_normals(self, shape: tuple[int, int]) -> int:
        """How many normals :meth:`sample_noise` takes for ``shape`` ``(B, n)``."""
        return shape[0] * shape[1] * 5 if self._sample_noisy else 0

    def rate_normals(self, shape: tuple[int, int]) -> int:
        """How many normals :meth:`rate_noise` takes for ``shape`` ``(B, n)``."""
        return shape[0] * shape[1] * 4 if self._rate_noisy else 0

    def sample_noise(self, rng: np.random.Generator, shape: tuple[int, int]) -> np.ndarray:
        """Noise for one GPS/compass/scalar sample: ``(B, n, 5)`` (x, y, z, yaw, scalar)."""
        if not self._sample_noisy:
            return np.zeros(shape + (5,))
        return rng.standard_normal(shape + (5,)) * self._sample_sigma

    def rate_noise(self, rng: np.random.Generator, shape: tuple[int, int]) -> np.ndarray:
        """Noise for the onboard rate estimates: ``(B, n, 4)`` (vx, vy, vz, yaw rate)."""
        if not self._rate_noisy:
            return np.zeros(shape + (4,))
        return rng.standard_normal(shape + (4,)) * self._rate_sigma
