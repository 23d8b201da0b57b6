"""What eq 8's kinematics at the held measured pose cost, per call, on one cluster or a batch.

    python examples/held_pose_cost.py [--batch 1] [--calls 2000]
    PYTHONPATH=OLD_TREE python examples/held_pose_cost.py        # the same on another tree
    python examples/held_pose_cost.py --batch 1024 --matrices    # the matrices for a batch

For each cluster it times ``ClusterKinematics.hold_pose`` (once per GPS sample) and the two
products eq 8 takes every step, ``held_jacobian_product`` (``J R_dot``) and
``held_inverse_jacobian_product`` (``J^-1 C_dot``), in loops of ``--calls`` calls (microseconds
per call, the mean of the loop). It uses only what older trees have too, so run it on each tree
in turn to compare them (docs/performance.md, "A batch of one, a fourth time").

``--matrices`` also times what holding ``J`` and ``J^-1`` as matrices would cost a batch, which
is not shipped: the generated entries (``_trace._jacobian_entries``) as batched ufunc code, and
a stacked ``np.matmul`` by them; and the same for ``J^-1`` alone (its entries scattered into a
``(B, 4n, 4n)`` matrix, against the inverse map's own held nodes and held product, with the
forward map left as held nodes). This needs this tree.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from an_envs.cluster import Prism, Tetrahedron


def per_call(fn, calls: int) -> float:
    fn()  # compiles the generated code on first use
    tic = time.perf_counter()
    for _ in range(calls):
        fn()
    return (time.perf_counter() - tic) / calls * 1e6


def batched_entries(cm, batch: int, with_values: bool) -> tuple:
    """A map's nonzero Jacobian entries as generated batched ufunc code (not shipped).

    Returns ``(fn, registers, pairs, source)``: ``fn(*columns, registers)`` gives the map's
    values first if ``with_values``, then the entries at ``pairs`` (``(row, column)``, from
    ``_trace._jacobian_entries``), each a ``(batch,)`` column or a constant.
    """
    from an_envs.cluster._trace import _emit_into, _jacobian_entries

    graph, outputs, tangents, _ = cm._graph_parts
    pairs, entries = _jacobian_entries(graph, tangents, cm.n)
    nodes = (list(outputs) if with_values else []) + entries
    source, registers = _emit_into(graph, nodes, cm.n, "entries")
    namespace = {"np": np}
    exec(source, namespace)
    return namespace["entries"], list(np.empty((registers, batch))), pairs, source


def matrices_for_a_batch(kin, pos, yaw, calls: int) -> tuple[float, float]:
    """``(building J and J^-1's entries, two stacked products)``, us, on the batched code."""
    from an_envs.cluster.base import robot_columns

    B = yaw.shape[0]
    fwd, fwd_regs, _, _ = batched_entries(kin._compiled("forward"), B, with_values=True)
    inv, inv_regs, _, _ = batched_entries(kin._compiled("inverse"), B, with_values=True)
    m = kin._compiled("forward").m

    def build():
        out = fwd(*robot_columns((pos, yaw)), fwd_regs)
        inv(*np.array(out[:m]), inv_regs)

    J = np.random.default_rng(0).normal(size=(B, kin.dim, kin.dim))
    v = np.ones((B, kin.dim, 1))
    return per_call(build, max(1, calls // 100)), 2 * per_call(lambda: np.matmul(J, v), calls // 10)


def inverse_matrix_calls(kin, pos, yaw) -> tuple[dict[str, int], dict[str, object]]:
    """The four calls :func:`inverse_matrix_for_a_batch` times, for the pose ``(pos, yaw)``.

    Returns ``(counts, calls)``: how many NumPy calls the per-sample code of the first two makes
    (one generated statement each) and how many entries of ``J^-1`` are not always zero, and
    the calls by name.

    ``"held nodes"`` and ``"entries"`` run once per sample: the inverse map's held nodes
    (``CompiledMap.hold``), and its generated entries of ``J^-1`` scattered into ``(B, 4n, 4n)``
    (returned). ``"held product"`` and ``"matmul"`` run every step, on one fixed ``C_dot``:
    the held nodes' ``J^-1 C_dot``, ``(B, 4n)``, and a stacked ``np.matmul`` by the
    entries' matrices, ``(B, 4n, 1)``.
    """
    B = yaw.shape[0]
    cm = kin._compiled("inverse")
    C_cols = np.ascontiguousarray(kin.forward_of_drones(pos, yaw).T)
    held, _ = cm.hold(C_cols)
    C_dot = np.random.default_rng(1).normal(size=(B, kin.dim))
    C_dot_cols = np.ascontiguousarray(C_dot.T)
    entries, regs, pairs, source = batched_entries(cm, B, with_values=False)
    where = [row * cm.n + k for row, k in pairs]
    flat = np.zeros((B, cm.m * cm.n))

    def build():
        for k, column in zip(where, entries(*C_cols, regs)):
            flat[:, k] = column  # a constant entry broadcasts
        return flat.reshape(B, cm.m, cm.n)

    J_inv = build()
    hold_source = cm.held_source.split("\ndef ")[0]  # the hold, then the held product
    counts = {"held nodes": _ufunc_calls(hold_source), "entries": _ufunc_calls(source),
              "nonzero entries": len(pairs)}  # fmt: skip
    return counts, {
        "held nodes": lambda: cm.hold(C_cols),
        "entries": build,
        "held product": lambda: cm.tangent_held(held, C_dot_cols),
        "matmul": lambda: np.matmul(J_inv, C_dot[..., None]),
    }


def _ufunc_calls(source: str) -> int:
    """How many NumPy calls a generated function's source makes: one statement each."""
    return sum(line.lstrip().startswith("np.") for line in source.splitlines())


def inverse_matrix_for_a_batch(kin, pos, yaw, calls: int) -> tuple[dict, dict[str, float]]:
    """``J^-1`` alone as a batch's matrices against its held nodes: ufunc calls and us per call.

    Per sample (``calls // 100`` calls): the held nodes against the entries; per step
    (``calls // 10``): the held product against the stacked one (:func:`inverse_matrix_calls`).
    """
    counts, fns = inverse_matrix_calls(kin, pos, yaw)
    per_sample = max(1, calls // 100)
    return counts, {
        name: per_call(fn, per_sample if name in ("held nodes", "entries") else calls // 10)
        for name, fn in fns.items()
    }


def held_pose_costs(kin, batch: int, calls: int, rng) -> dict[str, float]:
    """Microseconds per call of holding the pose and of eq 8's two products at it."""
    n = kin.n_robots
    C = kin.nominal(position=(1.0, 2.0, 60.0)) + rng.normal(0.0, 0.01, (batch, kin.dim))
    R = kin.inverse(C).reshape(batch, n, 4)
    pos, yaw = R[..., :3].copy(), R[..., 3].copy()
    vel, yaw_rate = rng.normal(size=(batch, n, 3)), rng.normal(size=(batch, n))
    C_dot = rng.normal(size=(batch, kin.dim))
    held = kin.hold_pose(pos, yaw)
    return {
        "hold_pose": per_call(lambda: kin.hold_pose(pos, yaw), calls),
        "J R_dot": per_call(lambda: kin.held_jacobian_product(held, vel, yaw_rate), calls),
        "J^-1 C_dot": per_call(lambda: kin.held_inverse_jacobian_product(held, C_dot), calls),
        "pose": (pos, yaw),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--batch", type=int, default=1)
    parser.add_argument("--calls", type=int, default=2000)
    parser.add_argument("--matrices", action="store_true",
                        help="also the matrices for a batch (this tree only)")  # fmt: skip
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    calls = max(10, args.calls // args.batch)
    for kin in (Tetrahedron(), Prism()):
        costs = held_pose_costs(kin, args.batch, calls, rng)
        pos, yaw = costs.pop("pose")
        cells = ", ".join(f"{k} {v:.1f} us" for k, v in costs.items())
        print(f"{type(kin).__name__}, B = {args.batch}: {cells}")
        if args.matrices:
            build, products = matrices_for_a_batch(kin, pos, yaw, calls)
            print(f"  as matrices: entries {build:.1f} us, two stacked products {products:.1f} us")
            counts, inv = inverse_matrix_for_a_batch(kin, pos, yaw, calls)
            print(
                f"  J^-1 alone: per sample, held nodes {inv['held nodes']:.1f} us, entries "
                f"{inv['entries']:.1f} us; per step, held product {inv['held product']:.1f} us, "
                f"stacked product {inv['matmul']:.1f} us (ufunc calls: held nodes "
                f"{counts['held nodes']}, entries {counts['entries']} for "
                f"{counts['nonzero entries']} nonzero)"
            )


if __name__ == "__main__":
    main()
