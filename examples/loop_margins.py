"""How far the control period and the position gains go before a drone's loop is unstable.

    python examples/loop_margins.py [--fly]

Eq 8 closes two kinds of loop through each drone's eq 2 channels (x, y, z, psi;
``VehicleParams.ku`` and ``kv``). A velocity-controlled variable closes one on the onboard
velocity every control period ``dt``: the first table prints that loop's sampled pole
(:func:`an_envs.controller.sampled_velocity_pole`, at eq 8's velocity gain 0.6) against ``dt``;
the envs refuse a ``dt`` at which it is -1 or below. A position-controlled variable closes one on
the GPS position once per sample (1 s), on a command held over it: the second table prints the
spectral radius of that two-state system (``v' = Ku u - Kv v``, ``p' = v``, ``u = -Kp p``,
sampled at 1 s) against the position gain ``Kp``; the envs check no position gain.

A third table puts the default gains' largest on each channel of a level tetrahedron (0.15 in
x and y, LB4's 0.5 in z, the relative yaws' 0.5 in psi) against the sensor period
(``SensorConfig.rate_hz``): the GPS and compass samples are what the loop closes on.

``--fly`` then hovers a tetrahedron (SourceSeeking, seed 0, from (0, 0, 300 m), heading 0) for
200 s under the paper's gusts with noise off, every position gain set to each ``Kp`` in turn, and
prints its formation lengths' RMS error and the drones' fastest horizontal speed over the last
two thirds (``docs/paper-notes.md``, "Controller"); and for 300 s at the default gains with the
sensors sampling at each rate of :data:`SENSOR_RATES` (noise off), printing the same and the
largest relative yaw over the last two thirds (``docs/paper-notes.md``, "Sensors").
"""

from __future__ import annotations

import argparse

import numpy as np

from an_envs.controller import CHANNELS, POSITION_GAINS, VELOCITY_GAINS, sampled_velocity_pole
from an_envs.dynamics import VehicleParams, held_command_response

PERIODS = (0.1, 0.2, 0.25, 0.3, 0.5, 1.0)
GAINS = (0.1, 0.15, 0.2, 0.25, 0.3, 0.4, 0.5)
GPS_PERIOD = 1.0
SENSOR_RATES = (1.0, 0.5, 0.25)
_TETRAHEDRON = POSITION_GAINS["tetrahedron"]
#: The default position gains' largest on each channel (x, y, z, psi) of a level tetrahedron:
#: level, its attitude, lengths and shape angles move x and y, LB4 z, the relative yaws psi.
LEVEL_GAINS = (
    *[max(_TETRAHEDRON[kind] for kind in ("attitude", "length", "angle"))] * 2,
    _TETRAHEDRON["LB4"],
    _TETRAHEDRON["yaw"],
)


def position_loop_radius(kp: float, ku: float, k: float, period: float = GPS_PERIOD) -> float:
    """Spectral radius of one channel's position loop, its command held over each sample.

    ``k`` is the channel's damping (``VehicleParams.damping``). Over a sample eq 2 takes the
    state ``(p, v)`` to ``(p + c v + Ku P u, a v + Ku c u)``, with ``(a, c, P)`` from
    :func:`~an_envs.dynamics.held_command_response`, and ``u = -Kp p``.
    """
    a, c, pos = held_command_response(k, period)
    step = np.array([[1.0 - kp * ku * pos, c], [-kp * ku * c, a]])
    return float(np.max(np.abs(np.linalg.eigvals(step))))


def fly(kp: float | None = None, rate_hz: float = 1.0,
        seconds: float = 200.0) -> tuple[np.ndarray, float, float]:  # fmt: skip
    """A hover's length RMS errors (m), fastest horizontal drone speed (m/s), largest relative yaw.

    ``kp`` sets every position gain (None: the defaults); the sensors sample at ``rate_hz``,
    noiseless. Each figure is over the last two thirds of the ``seconds``.
    """
    import gymnasium as gym

    import an_envs  # noqa: F401  (registers the ids)
    from an_envs.sensors import SensorConfig

    gains = {} if kp is None else {"controller": {"position_gains": [kp] * 16}}
    env = gym.make("an_envs/SourceSeeking-v0", noise=SensorConfig.noiseless(rate_hz), **gains)
    env.reset(seed=0, options={"start": (0.0, 0.0, 300.0, 0.0)})
    engine = env.unwrapped.engine
    lengths, nominal = engine.kin.length_index, engine.nominal
    errors, speeds, yaws = [], [], []
    steps = round(seconds / engine.dt)
    for _ in range(steps):
        info = env.step(np.zeros(3, np.float32))[-1]
        errors.append(info["true_cluster"][lengths] - nominal[lengths])
        speeds.append(float(np.abs(engine.sim.state.vel[0, :, :2]).max()))
        yaws.append(float(np.abs(info["true_cluster"][-engine.kin.n_robots :]).max()))
    last = slice(steps // 3, None)
    rms = np.sqrt((np.array(errors[last]) ** 2).mean(axis=0))
    return rms, max(speeds[last]), max(yaws[last])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--fly", action="store_true", help="also hover at each position gain")
    args = parser.parse_args()
    vehicle = VehicleParams()
    kp_v = VELOCITY_GAINS["position"]
    print(f"velocity loop's sampled pole at eq 8's velocity gain {kp_v:g} (stable above -1)")
    print("dt (s)  " + "".join(f"{c:>8s}" for c in CHANNELS))
    for dt in PERIODS:
        poles = [
            sampled_velocity_pole(ku * kp_v, k, dt) for ku, k in zip(vehicle.ku, vehicle.damping)
        ]
        print(f"{dt:6.2f}  " + "".join(f"{p:8.3f}" for p in poles))
    print(f"\nposition loop's spectral radius, sampled every {GPS_PERIOD:g} s (stable below 1)")
    print("Kp      " + "".join(f"{c:>8s}" for c in CHANNELS))
    for kp in GAINS:
        radii = [position_loop_radius(kp, ku, k) for ku, k in zip(vehicle.ku, vehicle.damping)]
        print(f"{kp:6.2f}  " + "".join(f"{r:8.3f}" for r in radii))
    print(
        "\nposition loop's spectral radius at the default gains, level: "
        + ", ".join(f"{c} {g:g}" for c, g in zip(CHANNELS, LEVEL_GAINS))
    )
    print("period  " + "".join(f"{c:>8s}" for c in CHANNELS))
    for period in (1.0 / rate for rate in SENSOR_RATES):
        radii = [position_loop_radius(g, ku, k, period)
                 for g, ku, k in zip(LEVEL_GAINS, vehicle.ku, vehicle.damping)]  # fmt: skip
        print(f"{period:6.2f}  " + "".join(f"{r:8.3f}" for r in radii))
    if args.fly:
        print("\nhovering 200 s, every position gain at Kp: length RMS errors (m), fastest |v_xy|")
        for kp in GAINS:
            rms, speed, _ = fly(kp)
            print(f"{kp:6.2f}  " + " ".join(f"{r:5.2f}" for r in rms) + f"   {speed:5.2f} m/s")
        print(
            "\nhovering 300 s at the default gains, sensors at rate_hz: length RMS errors (m), "
            "fastest |v_xy|, largest |psi_i|"
        )
        for rate in SENSOR_RATES:
            rms, speed, yaw = fly(rate_hz=rate, seconds=300.0)
            print(f"{rate:6.2f}  " + " ".join(f"{r:6.2f}" for r in rms)
                  + f"   {speed:5.2f} m/s   {yaw:5.3f} rad")  # fmt: skip


if __name__ == "__main__":
    main()
