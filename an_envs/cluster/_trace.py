"""Compile the cluster kinematics to straight-line code, with its Jacobian-vector product.

The forward kinematics (eq 6) and the analytic inverse kinematics of each cluster are written once,
as element-wise code (:mod:`an_envs.cluster.tetrahedron`, :mod:`an_envs.cluster.prism`). Running
that code on :class:`Traced` symbols records it as an expression graph; differentiating the graph
in forward mode gives ``J . v`` (eq 7) or ``J^-1 . v`` (eq 8) as more nodes of the same graph.
Identical sub-expressions are shared, constants are folded and unused nodes dropped; the result is
emitted as one Python function of plain scalars and compiled with NumPy's ufuncs, so it runs on
whole batches with no per-operation Python objects and no dense solve. It is the simulator's hot
path; :mod:`an_envs.cluster._dual` (the same definitions on dual numbers) gives full Jacobians
and is the reference the generated code is tested against.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np

_FOLD = {
    "add": lambda a, b: a + b,
    "sub": lambda a, b: a - b,
    "mul": lambda a, b: a * b,
    "div": lambda a, b: a / b,
    "neg": lambda a: -a,
    "sqrt": math.sqrt,
    "sin": math.sin,
    "cos": math.cos,
    "atan2": math.atan2,
}
_EMIT = {
    "add": "{} + {}",
    "sub": "{} - {}",
    "mul": "{} * {}",
    "div": "{} / {}",
    "neg": "-{}",
    "sqrt": "sqrt({})",
    "sin": "sin({})",
    "cos": "cos({})",
    "atan2": "atan2({}, {})",
}
#: Each operation as the ufunc that writes into a preallocated register (the batched path).
_UFUNC = {
    "add": "np.add", "sub": "np.subtract", "mul": "np.multiply", "div": "np.true_divide",
    "neg": "np.negative", "sqrt": "np.sqrt", "sin": "np.sin", "cos": "np.cos",
    "atan2": "np.arctan2",
}  # fmt: skip
#: The functions the generated code calls, for batched NumPy arrays.
NUMPY_NAMESPACE = {"sqrt": np.sqrt, "sin": np.sin, "cos": np.cos, "atan2": np.arctan2}
#: The same for one row of plain floats, where a NumPy call's overhead would dominate.
MATH_NAMESPACE = {"sqrt": math.sqrt, "sin": math.sin, "cos": math.cos, "atan2": math.atan2}


class Graph:
    """A hash-consed expression graph: node ``i`` is ``(op, args)``, args are ids or floats."""

    def __init__(self) -> None:
        self.nodes: list[tuple[str, tuple]] = []
        self._ids: dict[tuple[str, tuple], int] = {}

    def input(self, k: int) -> Traced:
        """The symbol for input ``k``."""
        return Traced(self, self._add("input", (k,)))

    def _add(self, op: str, args: tuple) -> int:
        key = (op, args)
        if key not in self._ids:
            self._ids[key] = len(self.nodes)
            self.nodes.append(key)
        return self._ids[key]

    def apply(self, op: str, *args: object) -> object:
        """``op(*args)`` as a node, or a float when every argument is constant."""
        ids = tuple(a.id if isinstance(a, Traced) else float(a) for a in args)
        if not any(isinstance(a, Traced) for a in args):
            return _FOLD[op](*ids)
        simplified = _simplify(op, ids)
        if simplified is not None:
            return self._wrap(simplified)
        return Traced(self, self._add(op, ids))

    def _wrap(self, ref: int | float) -> object:
        return Traced(self, ref) if isinstance(ref, int) else ref


def _simplify(op: str, args: tuple) -> int | float | None:
    """Identities that drop a node: ``x + 0``, ``x * 1``, ``x * 0`` and so on."""
    a = args[0]
    b = args[1] if len(args) > 1 else None
    if op == "add":
        if a == 0.0 and isinstance(a, float):
            return b
        if b == 0.0 and isinstance(b, float):
            return a
    elif op == "sub" and isinstance(b, float) and b == 0.0:
        return a
    elif op == "mul":
        for x, y in ((a, b), (b, a)):
            if isinstance(x, float) and x == 1.0:
                return y
            if isinstance(x, float) and x == 0.0:
                return 0.0
    elif op == "div" and isinstance(b, float) and b == 1.0:
        return a
    return None


class Traced:
    """A symbolic batched scalar: arithmetic on it records nodes in its :class:`Graph`."""

    __slots__ = ("graph", "id")
    # Make NumPy scalars defer to our reflected operators (np.float64 * Traced -> Traced).
    __array_ufunc__ = None

    def __init__(self, graph: Graph, node_id: int) -> None:
        self.graph = graph
        self.id = node_id

    def __add__(self, o):
        return self.graph.apply("add", self, o)

    def __radd__(self, o):
        return self.graph.apply("add", o, self)

    def __sub__(self, o):
        return self.graph.apply("sub", self, o)

    def __rsub__(self, o):
        return self.graph.apply("sub", o, self)

    def __mul__(self, o):
        return self.graph.apply("mul", self, o)

    def __rmul__(self, o):
        return self.graph.apply("mul", o, self)

    def __truediv__(self, o):
        return self.graph.apply("div", self, o)

    def __rtruediv__(self, o):
        return self.graph.apply("div", o, self)

    def __neg__(self):
        return self.graph.apply("neg", self)


def _tangents(graph: Graph, n_inputs: int) -> list[object]:
    """Forward-mode tangent of every node, as nodes or floats (0.0 where structurally zero).

    Input ``k``'s tangent is the symbol for input ``n_inputs + k`` (the direction ``v``).
    """
    g = graph.apply
    val = [Traced(graph, i) for i in range(len(graph.nodes))]
    tan: list[object] = []

    def arg(a):
        return val[a] if isinstance(a, int) else a

    def darg(a):
        return tan[a] if isinstance(a, int) else 0.0

    for i in range(len(graph.nodes)):
        op, args = graph.nodes[i]
        if op == "input":
            k = args[0]
            tan.append(graph.input(n_inputs + k) if k < n_inputs else 0.0)
            continue
        x, dx = arg(args[0]), darg(args[0])
        if len(args) > 1:
            y, dy = arg(args[1]), darg(args[1])
        if op == "add":
            t = g("add", dx, dy)
        elif op == "sub":
            t = g("sub", dx, dy)
        elif op == "neg":
            t = g("neg", dx)
        elif op == "mul":
            t = g("add", g("mul", dx, y), g("mul", x, dy))
        elif op == "div":
            t = g("div", g("sub", dx, g("mul", val[i], dy)), y)
        elif op == "sqrt":
            t = g("div", g("mul", 0.5, dx), val[i])
        elif op == "sin":
            t = g("mul", dx, g("cos", x))
        elif op == "cos":
            t = g("neg", g("mul", dx, g("sin", x)))
        elif op == "atan2":  # d atan2(y, x) = (x dy - y dx) / (x^2 + y^2), with y = args[0]
            r2 = g("add", g("mul", x, x), g("mul", y, y))
            t = g("div", g("sub", g("mul", y, dx), g("mul", x, dy)), r2)
        else:  # pragma: no cover - the op table above is complete
            raise AssertionError(op)
        tan.append(t)
    return tan


def _schedule(
    graph: Graph, outputs: Sequence[object], given: dict[int, str] | None = None
) -> tuple[list[str], list[str]]:
    """Straight-line statements computing ``outputs`` from inputs ``x0, x1, ...``.

    ``given`` names nodes whose values the caller passes in (they are not computed). Returns the
    statements (``"r3 = r1 * x0"``) and the expression of each output.
    """
    given = given or {}
    needed: set[int] = set()
    stack = [o.id for o in outputs if isinstance(o, Traced)]
    while stack:
        i = stack.pop()
        if i in needed or i in given:
            continue
        needed.add(i)
        if graph.nodes[i][0] != "input":
            stack.extend(a for a in graph.nodes[i][1] if isinstance(a, int))
    order = [i for i in sorted(needed) if graph.nodes[i][0] != "input"]
    keep = {o.id for o in outputs if isinstance(o, Traced)}
    last_use: dict[int, int] = {}
    for line, i in enumerate(order):
        for a in graph.nodes[i][1]:
            if isinstance(a, int) and a not in given and graph.nodes[a][0] != "input":
                last_use[a] = line
    # Linear-scan register allocation: a node's name is reused once its value is dead, so on
    # batches the temporaries are freed as they go instead of hundreds staying alive (and out of
    # cache) until the function returns.
    register: dict[int, str] = {}
    free: list[str] = []

    def ref(a):
        if isinstance(a, int):
            if a in given:
                return given[a]
            op, args = graph.nodes[a]
            return f"x{args[0]}" if op == "input" else register[a]
        return repr(float(a))

    steps = []
    for line, i in enumerate(order):
        op, args = graph.nodes[i]
        refs = tuple(ref(a) for a in args)
        for a in set(args):
            if isinstance(a, int) and last_use.get(a) == line and a not in keep:
                free.append(register[a])
        register[i] = free.pop() if free else f"r{len(register)}"
        steps.append((register[i], op, refs))
    return steps, [ref(o.id) if isinstance(o, Traced) else repr(float(o)) for o in outputs]


def _held_nodes(graph: Graph, outputs: Sequence[object], n_held: int) -> list[int]:
    """The nodes that carry everything ``outputs`` need from inputs ``x0 .. x{n_held - 1}``.

    A node is *held* if it depends on those inputs only and a node that also depends on the
    others (or an output) uses it: computed once for given held inputs, these values are all the
    rest needs. Ordered by node id.
    """
    moving: dict[int, bool] = {}
    for i, (op, args) in enumerate(graph.nodes):
        if op == "input":
            moving[i] = args[0] >= n_held
        else:
            moving[i] = any(moving[a] for a in args if isinstance(a, int))
    held: set[int] = {o.id for o in outputs if isinstance(o, Traced) and not moving[o.id]}
    seen: set[int] = set()
    stack = [o.id for o in outputs if isinstance(o, Traced) and moving[o.id]]
    while stack:
        i = stack.pop()
        if i in seen:
            continue
        seen.add(i)
        for a in graph.nodes[i][1] if graph.nodes[i][0] != "input" else ():
            if not isinstance(a, int):
                continue
            if moving[a]:
                stack.append(a)
            else:
                held.add(a)
    return sorted(held)


def _jacobian_entries(graph: Graph, tangents: Sequence[object], n: int):
    """The nonzero entries of ``d tangents / d v``: the matrix that :func:`_tangents` applies to v.

    The tangents are linear in the direction inputs ``x{n} .. x{2n - 1}``; re-reading their
    nodes with those inputs as basis vectors gives each entry ``(i, k)`` as a node of ``x``
    alone, built with the tangents' own operations (a column is the tangent at ``v = e_k``, up
    to the rounding that multiplying by one and adding zero leave out). Returns the ``(i, k)``
    pairs, row by row, and the entries.
    """
    g = graph.apply
    linear: dict[int, dict[int, object]] = {}  # node -> {k: coefficient}, for nodes using v

    def form(a):
        return linear.get(a) if isinstance(a, int) else None

    def combine(op, p, q):
        out = dict(p)
        for k, c in q.items():
            out[k] = g(op, out[k], c) if k in out else (c if op == "add" else g("neg", c))
        return out

    for i, (op, args) in enumerate(graph.nodes[:]):  # the entries' own nodes come after
        if op == "input":
            if args[0] >= n:
                linear[i] = {args[0] - n: 1.0}
            continue
        forms = [form(a) for a in args]
        if all(f is None for f in forms):
            continue
        other = args[forms.index(None)] if None in forms and len(args) == 2 else None
        node = Traced(graph, other) if isinstance(other, int) else other
        if op in ("add", "sub") and all(
            f is not None or a == 0.0 and isinstance(a, float) for f, a in zip(forms, args)
        ):
            linear[i] = combine(op, *(f or {} for f in forms))  # 0.0 - dy: a tangent's -dy
        elif op == "neg":
            linear[i] = {k: g("neg", c) for k, c in forms[0].items()}
        elif op == "mul" and None in forms:
            f = forms[0] if forms[0] is not None else forms[1]
            linear[i] = {k: g("mul", c, node) for k, c in f.items()}
        elif op == "div" and forms[1] is None:
            linear[i] = {k: g("div", c, node) for k, c in forms[0].items()}
        else:  # pragma: no cover - _tangents builds only linear forms of v
            raise AssertionError(f"tangent node {i} ({op}) is not linear in the direction")
    pairs, entries = [], []
    for row, t in enumerate(tangents):
        for k, c in sorted(((form(t.id) if isinstance(t, Traced) else None) or {}).items()):
            if not (isinstance(c, float) and c == 0.0):
                pairs.append((row, k))
                entries.append(c)
    return pairs, entries


def _statements(steps) -> list[str]:
    return [f"{reg} = {_EMIT[op].format(*refs)}" for reg, op, refs in steps]


def _plain_source(name: str, args: Sequence[str], steps, outs: Sequence[str]) -> str:
    """Python source of ``name(*args) -> tuple`` running ``steps`` (:func:`_schedule`)."""
    lines = [f"def {name}({', '.join(args)}):"]
    lines += [f"    {st}" for st in _statements(steps)]
    lines.append(f"    return ({', '.join(outs)},)")
    return "\n".join(lines) + "\n"


def _into_source(name: str, args: Sequence[str], steps, outs: Sequence[str]) -> tuple[str, int]:
    """:func:`_plain_source` as ufunc calls into registers ``R``, and the register count."""
    regs = sorted({reg for reg, _, _ in steps}, key=lambda r: int(r[1:]))
    lines = [f"def {name}({', '.join([*args, 'R'])}):"]
    if regs:
        lines.append(f"    {', '.join(regs)}, = R")
    lines += [f"    {_UFUNC[op]}({', '.join(refs)}, {reg})" for reg, op, refs in steps]
    lines.append(f"    return ({', '.join(outs)},)")
    return "\n".join(lines) + "\n", len(regs)


def _emit(graph: Graph, outputs: Sequence[object], n_args: int, name: str) -> str:
    """Python source of ``name(x0, ..., x{n_args-1}) -> tuple`` computing ``outputs``."""
    steps, outs = _schedule(graph, outputs)
    return _plain_source(name, [f"x{k}" for k in range(n_args)], steps, outs)


def _emit_into(graph: Graph, outputs: Sequence[object], n_args: int, name: str) -> tuple[str, int]:
    """Source of ``name(x0, ..., R)`` for batches, allocating nothing, and its register count.

    The statements of :func:`_emit` as ufunc calls writing into ``R``, a list of preallocated
    ``(B,)`` arrays, one per register (``np.multiply(a, b, r3)`` computes exactly ``a * b``).
    The returned outputs are registers: read them before the next call.
    """
    steps, outs = _schedule(graph, outputs)
    return _into_source(name, [f"x{k}" for k in range(n_args)], steps, outs)


def _emit_split(graph: Graph, outputs: Sequence[object], n_held: int, n_args: int, name: str,
                extra: Sequence[object] = ()) -> dict[str, object]:  # fmt: skip
    """``name`` split at its first ``n_held`` inputs into a *held* part and a *moving* part.

    ``{name}_held(x0 .. x{n_held - 1})`` computes the :func:`_held_nodes`, then the ``extra``
    outputs (which depend on those inputs only); ``{name}_moving(h0 .., x{n_held} ..)`` computes
    ``outputs`` from the held nodes and the other inputs. The two run exactly the statements of
    :func:`_emit`, so the outputs have the same bits; while the held inputs do not change, the
    held part need not run again. The sources are for batches writing into registers
    (``"held"``, ``"moving"``), with their register counts (``"held_registers"``, ...).
    """
    held = [Traced(graph, i) for i in _held_nodes(graph, outputs, n_held)]
    given = {h.id: f"h{j}" for j, h in enumerate(held)}
    held_steps, held_outs = _schedule(graph, held + list(extra))
    moving_steps, moving_outs = _schedule(graph, outputs, given)
    held_args = [f"x{k}" for k in range(n_held)]
    moving_args = [f"h{j}" for j in range(len(held))] + [f"x{k}" for k in range(n_held, n_args)]
    out = {"n_held": len(held)}
    for key, fn, args, steps, outs in (
        ("held", f"{name}_held", held_args, held_steps, held_outs),
        ("moving", f"{name}_moving", moving_args, moving_steps, moving_outs),
    ):
        out[key], out[key + "_registers"] = _into_source(fn, args, steps, outs)
    return out


def _emit_loop(graph: Graph, outputs: Sequence[object], n_args: int, name: str) -> str:
    """Source of ``name(X, out)``: the statements of :func:`_emit` in a loop over rows.

    ``X`` is ``(B, n_args)``; ``out`` ``(B, len(outputs))`` is filled. This is what a compiler
    (the numba backend) takes.
    """
    steps, outs = _schedule(graph, outputs)
    lines = [f"def {name}(X, out):", "    for b in range(X.shape[0]):"]
    lines += [f"        x{k} = X[b, {k}]" for k in range(n_args)]
    lines += [f"        {st}" for st in _statements(steps)]
    lines += [f"        out[b, {j}] = {o}" for j, o in enumerate(outs)]
    return "\n".join(lines) + "\n"


BACKENDS = ("numpy", "numba")


def _one_row(fn, args: list, batch: tuple[int, ...]) -> np.ndarray:
    """A generated function on one row of Python floats, shaped ``batch + (outputs,)``.

    NumPy's per-call cost would dominate the arithmetic of one row.
    """
    return np.array(fn(*args), float).reshape(batch + (-1,))


class CompiledMap:
    """A kinematic map ``y = f(x)`` and its JVP ``(f(x), (df/dx) v)`` as generated code.

    Args:
        fn: the element-wise definition, a function of a list of ``n`` batched scalars returning a
            list of ``m`` of them (``ClusterKinematics._forward`` or ``_inverse``).
        n: number of inputs.
        backend: ``"numpy"`` runs the code on whole batches with NumPy's ufuncs; ``"numba"``
            compiles the same statements in a loop over the batch (:mod:`._numba`).
    """

    def __init__(
        self, fn: Callable[[list], Sequence[object]], n: int, backend: str = "numpy"
    ) -> None:
        if backend not in BACKENDS:
            raise ValueError(f"backend must be one of {list(BACKENDS)}, got {backend!r}")
        self.backend = backend
        graph = Graph()
        outputs = list(fn([graph.input(k) for k in range(n)]))
        self.n, self.m = n, len(outputs)
        self._n_outputs = {"value": self.m, "jvp": 2 * self.m, "tangent": self.m}
        tan = _tangents(graph, n)
        tangents = [tan[o.id] if isinstance(o, Traced) else 0.0 for o in outputs]
        self.value_source = _emit(graph, outputs, n, "value")
        self.jvp_source = _emit(graph, outputs + tangents, 2 * n, "jvp")
        # Tangents alone (eq 8 needs J^-1 C_dot, not the robot poses): value-only nodes drop out.
        self.tangent_source = _emit(graph, tangents, 2 * n, "tangent")
        self.loop_source = "".join(
            _emit_loop(graph, outs, k, name) + "\n"
            for outs, k, name in (
                (outputs, n, "value"), (outputs + tangents, 2 * n, "jvp"),
                (tangents, 2 * n, "tangent"),
            )
        )  # fmt: skip
        self.n_nodes = len(graph.nodes)
        source = self.value_source + self.jvp_source + self.tangent_source
        scalar = dict(MATH_NAMESPACE)
        exec(compile(source, f"<kinematics {fn.__qualname__}>", "exec"), scalar)
        names = ("value", "jvp", "tangent")
        self._scalar = {name: scalar[name] for name in names}
        # The batched path: the same statements as ufunc calls into preallocated registers.
        into = [
            _emit_into(graph, outs, k, name)
            for outs, k, name in (
                (outputs, n, "value"), (outputs + tangents, 2 * n, "jvp"),
                (tangents, 2 * n, "tangent"),
            )
        ]  # fmt: skip
        self.into_source = "".join(text + "\n" for text, _ in into)
        namespace = {"np": np}
        exec(compile(self.into_source, f"<kinematics {fn.__qualname__} (batched)>", "exec"),
             namespace)  # fmt: skip
        self._into = {name: namespace[name] for name in names}
        self._n_registers = {name: count for name, (_, count) in zip(names, into)}
        # J v split at x: what depends on x alone (and f(x)) is held while x does not change.
        split = _emit_split(graph, tangents, n, 2 * n, "tangent", extra=outputs)
        self.held_source = split["held"] + split["moving"]
        name = fn.__qualname__
        exec(compile(self.held_source, f"<kinematics {name} (held, batched)>", "exec"), namespace)
        self._held_fns = (namespace["tangent_held"], namespace["tangent_moving"])
        self._n_held = split["n_held"]
        # One row holds the matrix itself (value_and_jacobian), generated on first use: batches
        # never need it, and it is a fifth of the maps' build time.
        self._graph_parts = (graph, outputs, tangents, name)
        self._jacobian: tuple | None = None
        self._n_registers["tangent_held"] = split["held_registers"]
        self._n_registers["tangent_moving"] = split["moving_registers"]
        self._registers: dict[tuple[str, tuple[int, ...]], list[np.ndarray]] = {}
        self._loops = None
        if backend == "numba":
            from . import _numba

            self._loops = _numba.compile_loops(self.loop_source, names)

    def _run(self, name: str, parts: Sequence[np.ndarray]) -> np.ndarray:
        """Generated function ``name`` on the inputs ``parts`` ``(..., k_i)``, in order.

        Returns its outputs, ``(..., m)``. The inputs are never joined into one array: a batch
        copies each part once, into the columns the generated code reads.
        """
        parts = [np.asarray(p, float) for p in parts]
        batch = parts[0].shape[:-1]
        k = sum(p.shape[-1] for p in parts)
        if self._loops is not None:
            X = parts[0] if len(parts) == 1 else np.concatenate(parts, axis=-1)
            return self._run_loop(name, X.reshape(-1, k)).reshape(batch + (self._n_outputs[name],))
        if math.prod(batch) == 1:
            args = parts[0].reshape(-1).tolist()
            for p in parts[1:]:
                args += p.reshape(-1).tolist()
            return _one_row(self._scalar[name], args, batch)
        cols = np.empty((k,) + batch)
        start = 0
        for p in parts:
            cols[start : start + p.shape[-1]] = np.moveaxis(p, -1, 0)
            start += p.shape[-1]
        return self.run_columns(name, cols)

    def run_columns(self, name: str, cols: np.ndarray) -> np.ndarray:
        """Generated function ``name`` on inputs given as columns ``(k, ...)``: ``(..., m)``.

        The layout the batched code reads, so a caller holding its inputs per drone (the
        simulator's state) fills it directly instead of joining ``R`` first.
        """
        batch = cols.shape[1:]
        if self._loops is not None:
            rows = np.ascontiguousarray(cols.reshape(cols.shape[0], -1).T)
            return self._run_loop(name, rows).reshape(batch + (self._n_outputs[name],))
        if math.prod(batch) == 1:
            return _one_row(self._scalar[name], cols.reshape(-1).tolist(), batch)
        return self._stack(self._into[name](*cols, self._registers_for(name, batch)), batch)

    def _run_loop(self, name: str, rows: np.ndarray) -> np.ndarray:
        # The numba backend: the compiled loop over rows (B, k).
        out = np.empty((rows.shape[0], self._n_outputs[name]))
        self._loops[name](np.ascontiguousarray(rows), out)
        return out

    def _registers_for(self, name: str, batch: tuple[int, ...]) -> list[np.ndarray]:
        key = (name, batch)
        regs = self._registers.get(key)
        if regs is None:
            # Batch shapes recur step after step; the few odd ones (partial resets, resampled
            # rows) must not pile up buffers.
            if len(self._registers) >= 8:
                self._registers.clear()
            regs = list(np.empty((self._n_registers[name],) + batch))
            self._registers[key] = regs
        return regs

    def hold(self, cols: np.ndarray) -> tuple[tuple, np.ndarray]:
        """What ``(df/dx) v`` needs of ``x`` alone, and ``f(x)``, at ``x`` given as columns.

        ``cols`` is ``(n, ...)``, as :meth:`run_columns` reads it. Returns ``(held, f(x))``:
        pass ``held`` to :meth:`tangent_held` for any ``v`` while ``x`` does not change. The
        held values are the caller's own (a fresh set per call). The batched code, for any batch
        (rows of a batch must have the batch's bits: ``math`` and NumPy's ``sin`` can differ in
        the last bit); one cluster holds :meth:`value_and_jacobian` instead.
        """
        batch = cols.shape[1:]
        held_batch, _ = self._held_fns
        out = held_batch(*cols, list(np.empty((self._n_registers["tangent_held"],) + batch)))
        return out[: self._n_held], self._stack(out[self._n_held :], batch)

    def tangent_held(self, held: tuple, v_cols: np.ndarray) -> np.ndarray:
        """``(df/dx) v`` from :meth:`hold`'s ``held`` and ``v`` as columns ``(n, ...)``.

        The same bits as :meth:`tangent` at the ``x`` that was held.
        """
        batch = v_cols.shape[1:]
        registers = self._registers_for("tangent_moving", batch)
        return self._stack(self._held_fns[1](*held, *v_cols, registers), batch)

    def value_and_jacobian(self, x: Sequence[float]) -> tuple[np.ndarray, np.ndarray]:
        """``(f(x), df/dx)`` for one row ``x`` of ``n`` Python floats: ``(m,)`` and ``(m, n)``.

        The matrix's nonzero entries are generated code of ``x`` alone
        (:func:`_jacobian_entries`); while ``x`` is held, each ``(df/dx) v`` is then one
        matrix-vector product instead of the tangent's hundreds of operations. It equals
        :meth:`tangent` to rounding (the sums run in another order).
        """
        if self._jacobian is None:
            self._jacobian = self._build_jacobian()
        fn, index = self._jacobian
        out = fn(*x)
        jac = np.zeros(self.m * self.n)
        jac[index] = out[self.m :]
        return np.array(out[: self.m]), jac.reshape(self.m, self.n)

    def _build_jacobian(self) -> tuple:
        # f(x) and the nonzero entries of df/dx as one function of floats, and where each goes.
        graph, outputs, tangents, name = self._graph_parts
        pairs, entries = _jacobian_entries(graph, tangents, self.n)
        source = _emit(graph, outputs + entries, self.n, "value_and_jacobian")
        scalar = dict(MATH_NAMESPACE)
        exec(compile(source, f"<kinematics {name} (Jacobian)>", "exec"), scalar)
        index = np.array([row * self.n + k for row, k in pairs], dtype=np.intp)
        return scalar["value_and_jacobian"], index

    def value(self, x: np.ndarray) -> np.ndarray:
        """``f(x)`` for ``x`` of shape ``(..., n)``."""
        return self._run("value", (x,))

    def jvp(self, x: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(f(x), (df/dx) v)`` for ``x`` and ``v`` of shape ``(..., n)``."""
        out = self._run("jvp", (x, v))
        return out[..., : self.m], out[..., self.m :]

    def tangent(self, x: np.ndarray, v: np.ndarray) -> np.ndarray:
        """``(df/dx) v`` alone, for ``x`` and ``v`` of shape ``(..., n)``."""
        return self._run("tangent", (x, v))

    @staticmethod
    def _stack(columns: Sequence[object], batch: tuple[int, ...]) -> np.ndarray:
        out = np.empty(batch + (len(columns),))
        for i, c in enumerate(columns):
            out[..., i] = c
        return out
