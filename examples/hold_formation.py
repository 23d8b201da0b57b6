"""Fly a 4-drone tetrahedron and a 9-drone prism in formation through Von Karman wind.

Each cluster cruises for 300 s along its own X_C axis with its translational velocity commanded
(Q' = diag(1, 1, 1, 0, ...), as the paper's primitives command it) while eq 8 holds every other
cluster variable, under the paper's 1.8 m GPS noise and 5 m/s wind. It prints the RMS error of
each formation length (true length minus setpoint), which the paper reports within 0.5-2 times
the GPS sigma.

    python examples/hold_formation.py [--clusters 8] [--seconds 300] [--seed 0]
                                      [--only prism] [--pitch-deg 60] [--speed 0]
                                      [--gain L_C6=1.5 --gain L_C8=1.5]

``--pitch-deg`` pitches the clusters (plume following pitches the prism 45-70 degrees),
``--speed`` replaces the cruise speed (0: hover) and ``--gain NAME=VALUE`` overrides a
variable's (or kind's) position gain in the default table of each cluster that has it
(``an_envs.controller``); a name no cluster has is an error.
"""

import argparse
import time

import numpy as np

from an_envs import ClusterSetpoint, ClusterSim
from an_envs.cluster.frames import frame_from_euler
from an_envs.controller import (
    POSITION_GAINS,
    ControllerConfig,
    gains_by_kind,
    position_gain_table,
)

GPS_SIGMA = 1.8
SPEEDS = {"tetrahedron": 3.0, "prism": 5.0}


def fly(cluster: str, speed: float, clusters: int, seconds: float, seed: int,
        pitch: float = 0.0, gains: dict | None = None):  # fmt: skip
    """Per-cluster length RMS errors ``(clusters, lengths)``, the distance flown and wall time."""
    controller = None
    if gains:
        kin = ClusterSim(cluster, "seek_static").kin
        table = dict(position_gain_table(kin))
        table.update((k, v) for k, v in gains.items() if k in table or k in kin.names)
        controller = ControllerConfig(position_gains=tuple(gains_by_kind(kin, table)))
    sim = ClusterSim(cluster, "seek_static", batch_size=clusters, rng=seed,
                     controller=controller)  # fmt: skip
    kin = sim.kin
    start = kin.nominal(position=(-300.0, 0.0, 100.0), attitude=(0.0, pitch, 0.0))
    sim.reset(kin.inverse(start))
    axis = np.array(frame_from_euler(0.0, pitch, 0.0)[0], float)  # X_C (eq B20)
    velocity = np.zeros(kin.dim)
    velocity[:3] = speed * axis
    mask = np.zeros(kin.dim, bool)
    mask[:3] = True
    setpoint = ClusterSetpoint(start, velocity, mask)
    errors = []
    tic = time.perf_counter()
    for _ in range(round(seconds / sim.dt)):
        sim.step(setpoint)
        errors.append(sim.true_cluster()[:, kin.length_index] - start[kin.length_index])
    wall = time.perf_counter() - tic
    rms = np.sqrt(np.mean(np.square(errors), axis=0))  # (clusters, lengths)
    travelled = np.linalg.norm(sim.true_cluster()[:, :3].mean(axis=0) - start[:3])
    return kin.length_names, rms, travelled, wall


def _gain(text: str) -> tuple[str, float]:
    name, _, value = text.partition("=")
    try:
        return name, float(value)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--gain needs NAME=VALUE, got {text!r}") from None


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--clusters", type=int, default=8, help="clusters flown in one batch")
    parser.add_argument("--seconds", type=float, default=300.0)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--only", choices=sorted(SPEEDS), help="fly one cluster kind")
    parser.add_argument("--pitch-deg", type=float, default=0.0)
    parser.add_argument("--speed", type=float, help="cruise speed along X_C (default 3 or 5 m/s)")
    parser.add_argument("--gain", type=_gain, action="append", default=[], metavar="NAME=VALUE")
    args = parser.parse_args()
    known = {name for c in SPEEDS for name in ClusterSim(c, "seek_static").kin.names}
    known |= {kind for table in POSITION_GAINS.values() for kind in table}
    unknown = sorted({name for name, _ in args.gain} - known)
    if unknown:
        parser.error(f"--gain names no cluster variable or kind: {unknown}")
    print(
        f"{args.clusters} clusters each, {args.seconds:.0f} s, GPS sigma {GPS_SIGMA} m, "
        f"Von Karman wind W20 = 5 m/s, pitch {args.pitch_deg:g} deg, seed",
        args.seed,
    )
    for cluster, default_speed in SPEEDS.items():
        if args.only not in (None, cluster):
            continue
        speed = default_speed if args.speed is None else args.speed
        names, rms, travelled, wall = fly(cluster, speed, args.clusters, args.seconds, args.seed,
                                          np.radians(args.pitch_deg), dict(args.gain))  # fmt: skip
        print(
            f"\n{cluster}: commanded {speed:g} m/s along X_C, flew {travelled:.0f} m "
            f"({args.seconds / wall:.0f}x real time)"
        )
        print(f"  {'length':6s} {'RMS m':>7s} {'sd':>5s} {'x sigma':>8s}  paper band 0.5-2 sigma")
        for j, name in enumerate(names):
            m, s = rms[:, j].mean(), rms[:, j].std()
            verdict = "in band" if 0.5 <= m / GPS_SIGMA <= 2.0 else "OUT OF BAND"
            print(f"  {name:6s} {m:7.2f} {s:5.2f} {m / GPS_SIGMA:8.2f}  {verdict}")
        print(f"  mean   {rms.mean():7.2f}")


if __name__ == "__main__":
    main()
