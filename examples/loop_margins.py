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

``--fly`` then hovers a tetrahedron (SourceSeeking, seed 0, from (0, 0, 300 m), heading 0) for
200 s under the paper's gusts with noise off, every position gain set to each ``Kp`` in turn, and
prints its formation lengths' RMS error and the drones' fastest horizontal speed over the last
two thirds (``docs/paper-notes.md``, "Controller").
"""

from __future__ import annotations

import argparse
import math

import numpy as np

from an_envs.controller import CHANNELS, VELOCITY_GAINS, sampled_velocity_pole
from an_envs.dynamics import VehicleParams

PERIODS = (0.1, 0.2, 0.25, 0.3, 0.5, 1.0)
POSITION_GAINS = (0.1, 0.15, 0.2, 0.25, 0.3, 0.4, 0.5)
GPS_PERIOD = 1.0


def position_loop_radius(kp: float, ku: float, kv: float, period: float = GPS_PERIOD) -> float:
    """Spectral radius of one channel's position loop, its command held over each sample."""
    a = math.exp(-kv * period)
    c = (1.0 - a) / kv  # the position one period of a unit velocity decaying adds
    b_v, b_p = ku / kv * (1.0 - a), ku / kv * (period - c)
    step = np.array([[1.0 - kp * b_p, c], [-kp * b_v, a]])
    return float(np.max(np.abs(np.linalg.eigvals(step))))


def fly(kp: float) -> tuple[np.ndarray, float]:
    """The length RMS errors (m) and fastest horizontal drone speed (m/s) of a 200 s hover."""
    import gymnasium as gym

    import an_envs  # noqa: F401  (registers the ids)

    env = gym.make("an_envs/SourceSeeking-v0", noise="off",
                   controller={"position_gains": [kp] * 16})  # fmt: skip
    env.reset(seed=0, options={"start": (0.0, 0.0, 300.0, 0.0)})
    engine = env.unwrapped.engine
    lengths, nominal = engine.kin.length_index, engine.nominal
    errors, speeds = [], []
    for _ in range(2000):
        info = env.step(np.zeros(3, np.float32))[-1]
        errors.append(info["true_cluster"][lengths] - nominal[lengths])
        speeds.append(float(np.abs(engine.sim.state.vel[0, :, :2]).max()))
    errors = np.array(errors[700:])
    return np.sqrt((errors**2).mean(axis=0)), max(speeds[700:])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--fly", action="store_true", help="also hover at each position gain")
    args = parser.parse_args()
    vehicle = VehicleParams()
    kp_v = VELOCITY_GAINS["position"]
    print(f"velocity loop's sampled pole at eq 8's velocity gain {kp_v:g} (stable above -1)")
    print("dt (s)  " + "".join(f"{c:>8s}" for c in CHANNELS))
    for dt in PERIODS:
        poles = [sampled_velocity_pole(ku * kp_v, kv, dt) for ku, kv in zip(vehicle.ku, vehicle.kv)]
        print(f"{dt:6.2f}  " + "".join(f"{p:8.3f}" for p in poles))
    print(f"\nposition loop's spectral radius, sampled every {GPS_PERIOD:g} s (stable below 1)")
    print("Kp      " + "".join(f"{c:>8s}" for c in CHANNELS))
    for kp in POSITION_GAINS:
        radii = [position_loop_radius(kp, ku, kv) for ku, kv in zip(vehicle.ku, vehicle.kv)]
        print(f"{kp:6.2f}  " + "".join(f"{r:8.3f}" for r in radii))
    if args.fly:
        print("\nhovering 200 s, every position gain at Kp: length RMS errors (m), fastest |v_xy|")
        for kp in POSITION_GAINS:
            rms, speed = fly(kp)
            print(f"{kp:6.2f}  " + " ".join(f"{r:5.2f}" for r in rms) + f"   {speed:5.2f} m/s")


if __name__ == "__main__":
    main()
