"""Fly a 4-drone tetrahedron and a 9-drone prism in formation through Von Karman wind.

Each cluster cruises for 300 s with its translational velocity commanded (Q' = diag(1, 1, 1, 0,
...), as the paper's primitives command it) while eq 8 holds every other cluster variable, under
the paper's 1.8 m GPS noise and 5 m/s wind. It prints the RMS error of each formation length (true
length minus setpoint), which the paper reports within 0.5-2 times the GPS sigma.

    python examples/hold_formation.py [--clusters 8] [--seconds 300] [--seed 0]
"""

import argparse
import time

import numpy as np

from an_envs import ClusterSetpoint, ClusterSim

GPS_SIGMA = 1.8


def fly(cluster: str, speed: float, clusters: int, seconds: float, seed: int):
    sim = ClusterSim(cluster, "seek_static", batch_size=clusters, rng=seed)
    kin = sim.kin
    start = kin.nominal(position=(-300.0, 0.0, 100.0))
    sim.reset(kin.inverse(start))
    velocity = np.zeros(kin.dim)
    velocity[:3] = (speed, 0.0, 0.0)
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
    travelled = sim.true_cluster()[:, 0].mean() - start[0]
    return kin.length_names, rms, travelled, wall


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--clusters", type=int, default=8, help="clusters flown in one batch")
    parser.add_argument("--seconds", type=float, default=300.0)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    print(
        f"{args.clusters} clusters each, {args.seconds:.0f} s, GPS sigma {GPS_SIGMA} m, "
        "Von Karman wind W20 = 5 m/s, seed",
        args.seed,
    )
    for cluster, speed in (("tetrahedron", 3.0), ("prism", 5.0)):
        names, rms, travelled, wall = fly(cluster, speed, args.clusters, args.seconds, args.seed)
        print(
            f"\n{cluster}: commanded {speed} m/s along x, flew {travelled:.0f} m "
            f"({args.seconds / wall:.0f}x real time)"
        )
        print(f"  {'length':6s} {'RMS m':>7s} {'sd':>5s} {'x sigma':>8s}  paper band 0.5-2 sigma")
        for j, name in enumerate(names):
            m, s = rms[:, j].mean(), rms[:, j].std()
            verdict = "in band" if 0.5 <= m / GPS_SIGMA <= 2.0 else "OUT OF BAND"
            print(f"  {name:6s} {m:7.2f} {s:5.2f} {m / GPS_SIGMA:8.2f}  {verdict}")


if __name__ == "__main__":
    main()
