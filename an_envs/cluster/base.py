"""What every cluster definition provides: ``C = KIN(R)`` (eq 6), its inverse, ``J``, ``J^-1``.

A definition supplies two element-wise functions, ``_forward`` (robot space to cluster space) and
``_inverse`` (cluster space to robot space), each written once. The Jacobians come from evaluating
them on dual numbers (:mod:`an_envs.cluster._dual`): ``J(R) = d KIN / dR`` and
``J^-1(R) = d KIN^-1 / dC`` at ``C = KIN(R)``, exact to rounding, with no matrix inversion.
The simulator's hot path runs the same two functions compiled to straight-line code with their
Jacobian-vector products (:mod:`an_envs.cluster._trace`).
"""

from __future__ import annotations

import abc
from dataclasses import dataclass

import numpy as np

from .._validation import _TWO_PI, MAX_LENGTH, as_array, real
from . import _dual
from ._trace import BACKENDS, CompiledMap

_COMPILED: dict[tuple[type, str, str], CompiledMap] = {}

#: A formation closer than this (in sine or cosine of an angle) to degenerate is rejected.
DEGENERATE_TOL = 1e-6


#: The cluster frame's rules, before each definition's shape rules, as ``shape_rules`` gives
#: them; Phi_C's is tested as ``|cos Phi_C cos Theta_C|`` (:meth:`_rule_values`).
_FRAME_RULES = (
    ("Theta_C", "|cos|", "is the roll-pitch-yaw gimbal lock of B20 (|Theta_C| = pi/2)"),
    ("Phi_C", "|cos|", "stands Z_C horizontal, where robot headings relative to the cluster "
     "frame (B21) are undefined"),
)  # fmt: skip


def angle_difference(C_a, C_b, angle_weight):
    """``C_a - C_b`` with the variables where ``angle_weight`` is 1 wrapped to ``[-pi, pi)``.

    ``angle_weight`` is 1.0 at angle variables and 0.0 elsewhere. On NumPy arrays and, compiled,
    in the numba backend's control period (:mod:`an_envs.flight`).
    """
    diff = np.subtract(C_a, C_b)
    # wrap_angle's arithmetic with the turn count zeroed off the angles: the same bits as
    # np.where(angle_mask, wrap_angle(diff), diff), in half the NumPy calls.
    turns = np.floor((diff + np.pi) / _TWO_PI)
    turns *= angle_weight
    return diff - _TWO_PI * turns


def robot_columns(*pairs: tuple[np.ndarray, np.ndarray]) -> np.ndarray:
    """``R`` of eq 5 (or ``R_dot``) transposed, ``(4 n k, B)``, from per-drone ``(xyz, psi)`` pairs.

    Each pair is ``(B, n, 3)`` and ``(B, n)``; the ``k`` pairs' columns follow one another, as
    :meth:`CompiledMap.run_columns <an_envs.cluster._trace.CompiledMap.run_columns>` reads them.
    """
    B, n = pairs[0][1].shape
    if B == 1 and len(pairs) == 1:
        # One cluster's R (a single env's true KIN and eq 8, every step): one join of its
        # columns, at about 60 % of the cost of the scatter into a new array below.
        xyz, psi = pairs[0]
        return np.concatenate((xyz[0], psi.T), axis=1).reshape(-1, 1)
    cols = np.empty((len(pairs), n, 4, B))
    for k, (xyz, psi) in enumerate(pairs):
        cols[k, :, :3] = xyz.transpose(1, 2, 0)
        cols[k, :, 3] = psi.T
    return cols.reshape(-1, B)


@dataclass(frozen=True, eq=False)
class HeldPose:
    """A cluster pose's share of eq 8's kinematics (:meth:`ClusterKinematics.hold_pose`).

    For a batch, ``forward`` and ``inverse`` are the generated code's held nodes, one ``(B,)``
    array each; for one cluster, the matrices ``J(R)`` and ``J^-1(C)`` themselves.
    """

    cluster: np.ndarray  #: ``C = KIN(R)``, ``(B, 4 n)``
    forward: tuple | np.ndarray  #: what ``J(R) v`` needs of ``R`` alone, or ``J`` (4 n, 4 n)
    inverse: tuple | np.ndarray  #: what ``J^-1(C) v`` needs of ``C`` alone, or ``J^-1``

    @property
    def is_matrix(self) -> bool:
        """True for one cluster's pose, held as the matrices ``J`` and ``J^-1``."""
        return isinstance(self.forward, np.ndarray)

    def update_rows(self, rows: np.ndarray, part: HeldPose) -> None:
        """Overwrite ``rows`` (indices) with ``part``, the held pose of those rows alone.

        Both are a batch's held nodes (``hold_pose(..., as_batch=True)`` for ``part``).
        """
        self.cluster[rows] = part.cluster
        for mine, theirs in zip(self.forward + self.inverse, part.forward + part.inverse):
            mine[rows] = theirs


class ClusterKinematics(abc.ABC):
    """Forward and inverse cluster-space kinematics with a leading batch axis.

    Robot space ``R`` is ``(..., 4 n)``, ordered ``(x, y, z, psi)`` per robot as in eq 5. Cluster
    space ``C`` is ``(..., 4 n)`` ordered as :attr:`names`.
    """

    #: Number of robots ``n``.
    n_robots: int
    #: Cluster variable names in the paper's order.
    names: tuple[str, ...]
    #: Names of the shape-length variables (formation RMS errors are reported for these).
    length_names: tuple[str, ...]
    #: Names of the variables that are angles (wrapped when differenced).
    angle_names: tuple[str, ...]
    #: The nominal shape (Table V or X): every shape variable, lengths in m, angles in rad.
    nominal_shape: dict[str, float]
    #: The shape angles a formation needs away from degenerate: ``(name, test, why)``, where
    #: ``test`` of the angle (``"sin"``, ``"|sin|"`` or ``"|cos|"``) must be at least
    #: :data:`DEGENERATE_TOL`, and ``why`` ends the message that rejects it.
    shape_rules: tuple[tuple[str, str, str], ...]

    def __init__(self, backend: str = "numpy") -> None:
        """A cluster definition.

        Args:
            backend: how the hot path runs the generated kinematics: ``"numpy"`` (the default)
                or ``"numba"`` (compiled; needs the ``fast`` extra). Both compute the same maps.
        """
        if backend not in BACKENDS:
            raise ValueError(f"backend must be one of {list(BACKENDS)}, got {backend!r}")
        self.backend = backend
        self._index = {name: i for i, name in enumerate(self.names)}
        self.angle_mask = np.isin(np.array(self.names), self.angle_names)
        self._angle_weight = self.angle_mask.astype(float)
        self.length_index = np.array([self._index[n] for n in self.length_names])
        # _rule_values' angles and tests: the frame's two, then each shape rule's. (Phi_C's
        # test is replaced there by its product with Theta_C's cosine.)
        rules = (*_FRAME_RULES, *self.shape_rules)
        self._rule_reasons = tuple((key, why) for key, _, why in rules)
        self._rule_index = np.array([self._index[key] for key, _, _ in rules])
        self._rule_sin = np.array([test in ("sin", "|sin|") for _, test, _ in rules])
        self._rule_abs = np.array([test.startswith("|") for _, test, _ in rules])

    # --- the two equations, written once by each definition ---------------------------------

    @abc.abstractmethod
    def _forward(self, r: list) -> list:
        """Robot-space components (4 n batched scalars) to cluster-space components."""

    @abc.abstractmethod
    def _inverse(self, c: list) -> list:
        """Cluster-space components to robot-space components."""

    def _rule_values(self, C: np.ndarray) -> np.ndarray:
        """What each formation rule tests of ``C``, ``(..., rules)``: below the tolerance fails.

        In :attr:`_rule_reasons`' order: ``|cos Theta_C|`` (B20's gimbal lock),
        ``|cos Phi_C cos Theta_C|`` (``Z_C``'s vertical component, which B21's inverse divides
        by), then each of :attr:`shape_rules`, all in one pass: a reset checks its start once or
        three times, and a test at a time cost 45-100 us on one row.
        """
        angles = C[..., self._rule_index]
        cos = np.cos(angles)
        value = np.where(self._rule_sin, np.sin(angles), cos)
        value = np.where(self._rule_abs, np.abs(value), value)
        value[..., 1] = np.abs(cos[..., 1] * cos[..., 0])
        return value

    def _check_cluster(self, C: np.ndarray, name: str) -> None:
        """Raise ``ValueError`` for a length outside ``(0, MAX_LENGTH]`` or a bad formation.

        A bad formation is singular (gimbal lock, ``Z_C`` horizontal) or degenerate (robots
        collinear or coplanar, :attr:`shape_rules`). The message names the first test failed.
        """
        lengths = C[..., self.length_index]
        degenerate = self._rule_values(C) < DEGENERATE_TOL
        if ((lengths > 0.0) & (lengths <= MAX_LENGTH)).all() and not degenerate.any():
            return
        for j, key in enumerate(self.length_names):
            v = lengths[..., j]
            if np.any(v <= 0.0):
                raise ValueError(f"{name}: length {key} must be positive, got {float(np.min(v))!r}")
            if np.any(v > MAX_LENGTH):
                raise ValueError(
                    f"{name}: length {key} must be at most {MAX_LENGTH:g} m, "
                    f"got {float(np.max(v))!r}"
                )
        for j, (key, why) in enumerate(self._rule_reasons):
            flags = degenerate[..., j]
            if flags.any():
                angle = C[..., self.index(key)]
                raise ValueError(f"{name}: {key} = {float(angle[flags].flat[0])!r} rad {why}")

    # --- public API ---------------------------------------------------------------------------

    @property
    def dim(self) -> int:
        """Number of cluster (and robot) variables, ``4 n``."""
        return 4 * self.n_robots

    def nominal(
        self,
        position=(0.0, 0.0, 0.0),
        attitude=(0.0, 0.0, 0.0),
        shape: dict | None = None,
        relative_yaws=None,
    ) -> np.ndarray:
        """A cluster pose ``C`` in the nominal shape, with any ``shape`` entries overridden.

        Args:
            position: cluster position (m).
            attitude: roll, pitch, yaw of the cluster frame (rad).
            shape: shape variables to override, by name.
            relative_yaws: robot headings relative to the cluster frame (rad); zeros if None.
        """
        values = dict(self.nominal_shape)
        if shape is not None and not isinstance(shape, dict):
            raise ValueError(f"shape must be a dict of shape variables by name, got {shape!r}")
        for key, val in (shape or {}).items():
            if key not in values:
                raise ValueError(
                    f"unknown {type(self).__name__} shape variable {key!r}; known: {list(values)}"
                )
            values[key] = real(f"shape[{key!r}]", val)
        yaws = (np.zeros(self.n_robots) if relative_yaws is None
                else as_array("relative_yaws", relative_yaws, (self.n_robots,)))  # fmt: skip
        for name, value in (("position", position), ("attitude", attitude), ("yaws", yaws)):
            if np.ndim(value) != 1:
                raise ValueError(f"{name} must be a flat vector, got {value!r}")
        C = np.concatenate([
            as_array("position", position, (3,)), as_array("attitude", attitude, (3,)),
            [values[name] for name in self.names[6 : self.dim - self.n_robots]],
            np.asarray(yaws, float),
        ])  # fmt: skip
        self._check_cluster(C, "shape")
        return C

    def index(self, name: str) -> int:
        """Position of cluster variable ``name`` in ``C``."""
        try:
            return self._index[name]
        except KeyError:
            raise ValueError(
                f"unknown cluster variable {name!r}; known: {list(self.names)}"
            ) from None

    def forward(self, R: np.ndarray) -> np.ndarray:
        """Cluster pose ``C = KIN(R)`` (eq 6).

        Raises:
            ValueError: if ``R`` has the wrong shape, a non-finite entry, or a degenerate formation.
        """
        R = as_array("R", R, (self.dim,))
        C = self._generated("forward", R)
        self._check_finite_result(C, "R", "forward kinematics")
        self._check_cluster(C, "KIN(R)")
        return C

    def inverse(self, C: np.ndarray) -> np.ndarray:
        """Robot pose ``R = KIN^-1(C)``, analytic.

        Raises:
            ValueError: if ``C`` has the wrong shape, a non-finite entry, a negative length, a
                degenerate formation, or lengths so small or large that the map's arithmetic
                under- or overflows to an undefined robot pose.
        """
        C = as_array("C", C, (self.dim,))
        self._check_cluster(C, "C")
        R = self._generated("inverse", C)
        self._check_finite_result(R, "C", "inverse kinematics")
        return R

    def _generated(self, which: str, x: np.ndarray) -> np.ndarray:
        """The map ``which`` of ``x`` by its generated code, NaN where its arithmetic fails.

        The generated code of the definition (tested against it), not its dual numbers: a reset
        maps its starts with the inverse, and checks a start both ways. One row on floats costs
        a twentieth of the dual numbers' evaluation; the numba backend's compiled loop maps a
        few rows in a twentieth of NumPy's ufunc calls.
        """
        try:
            with np.errstate(all="ignore"):  # the caller reports a non-finite result
                return self._compiled(which).value(x)
        except (ArithmeticError, ValueError):  # math's functions or numba's loop: 1 / 0, sin(inf)
            return np.full(x.shape[:-1] + (self.dim,), np.nan)

    def jacobian(self, R: np.ndarray) -> np.ndarray:
        """``J(R) = d KIN / dR`` (eq 7), shape ``(..., 4n, 4n)``."""
        R = as_array("R", R, (self.dim,))
        self.forward(R)  # validates the formation
        return _dual.jacobian(self._forward, R)[1]

    def inverse_jacobian(self, R: np.ndarray) -> np.ndarray:
        """``J^-1(R)``, the Jacobian of the inverse kinematics at ``C = KIN(R)`` (eq 8)."""
        C = self.forward(R)
        return _dual.jacobian(self._inverse, C)[1]

    # --- hot path: no validation, one tangent, compiled -----------------------------------------

    def _compiled(self, which: str) -> CompiledMap:
        # One generated map per (definition, backend, map), shared by every instance: a
        # SyncVectorEnv of a thousand envs traces and compiles each once.
        key = (type(self), self.backend, which)
        if key not in _COMPILED:
            fn = {
                "forward": self._forward,
                "inverse": self._inverse,
                # Only the cluster point's three outputs: the generator drops every other node.
                "point": lambda r: self._forward(r)[:3],
            }[which]
            _COMPILED[key] = CompiledMap(fn, self.dim, self.backend)
        return _COMPILED[key]

    def forward_jvp(self, R: np.ndarray, R_dot: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(KIN(R), J(R) R_dot)`` without input checks (the simulator's inner loop)."""
        return self._compiled("forward").jvp(R, R_dot)

    def forward_unchecked(self, R: np.ndarray) -> np.ndarray:
        """``KIN(R)`` without input checks."""
        return self._compiled("forward").value(R)

    def forward_of_drones(self, pos: np.ndarray, yaw: np.ndarray) -> np.ndarray:
        """:meth:`forward_unchecked` of ``R = (pos, yaw)`` per drone, ``(B, n, 3)`` and ``(B, n)``.

        The simulator holds its state per drone; this fills the generated code's input columns
        from it directly, where ``R`` would be joined and then transposed (two copies).
        """
        return self._compiled("forward").run_columns("value", robot_columns((pos, yaw)))

    def forward_jvp_of_drones(self, pos, yaw, vel, yaw_rate) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`forward_jvp` of ``R = (pos, yaw)`` and ``R_dot = (vel, yaw_rate)`` per drone."""
        out = self._compiled("forward").run_columns(
            "jvp", robot_columns((pos, yaw), (vel, yaw_rate))
        )
        return out[..., : self.dim], out[..., self.dim :]

    def hold_pose(self, pos: np.ndarray, yaw: np.ndarray, as_batch: bool = False) -> HeldPose:
        """What eq 8's ``J`` and ``J^-1`` need of the pose ``R = (pos, yaw)`` alone, and ``KIN(R)``.

        ``pos`` is ``(B, n, 3)`` and ``yaw`` ``(B, n)``. With it, :meth:`held_jacobian_product`
        and :meth:`held_inverse_jacobian_product` do only the work that depends on the rates:
        the simulator holds the measured pose from one GPS sample to the next.

        A batch holds the generated code's pose-only nodes (NumPy's batched code, on any
        backend), and its products have the bits of :meth:`forward_jvp_of_drones` and
        :meth:`inverse_jacobian_product`. One cluster, unless ``as_batch`` (a row to go into a
        batch's held pose), holds the matrices ``J`` and ``J^-1`` on floats
        (:meth:`CompiledMap.value_and_jacobian
        <an_envs.cluster._trace.CompiledMap.value_and_jacobian>`): each product is then one
        matrix-vector product, equal to the direct ones to rounding.
        """
        if pos.shape[0] == 1 and not as_batch:
            R = robot_columns((pos, yaw)).ravel().tolist()  # one row: R itself
            C, J = self._compiled("forward").value_and_jacobian(R)
            _, J_inv = self._compiled("inverse").value_and_jacobian(C.tolist())
            return HeldPose(C[None], J, J_inv)
        forward, C = self._compiled("forward").hold(robot_columns((pos, yaw)))
        inverse, _ = self._compiled("inverse").hold(np.ascontiguousarray(np.moveaxis(C, -1, 0)))
        return HeldPose(C, forward, inverse)

    def held_jacobian_product(self, held: HeldPose, vel, yaw_rate) -> np.ndarray:
        """``J(R) R_dot`` (eq 7) at the held pose, for ``R_dot = (vel, yaw_rate)`` per drone."""
        if held.is_matrix:
            return (held.forward @ robot_columns((vel, yaw_rate)).ravel())[None]
        return self._compiled("forward").tangent_held(held.forward,
                                                      robot_columns((vel, yaw_rate)))  # fmt: skip

    def held_inverse_jacobian_product(self, held: HeldPose, C_dot: np.ndarray) -> np.ndarray:
        """``J^-1 C_dot`` (eq 8) at the held pose's ``C = KIN(R)``; ``C_dot`` is ``(B, 4 n)``."""
        if held.is_matrix:
            return (held.inverse @ C_dot[0])[None]
        # C_dot's transpose is already the columns tangent_held reads.
        return self._compiled("inverse").tangent_held(held.inverse, np.ascontiguousarray(C_dot.T))

    def point_velocity(self, R: np.ndarray, R_dot: np.ndarray) -> np.ndarray:
        """Velocity of the cluster point: ``C[:3]``'s rate, the first rows of eq 7's ``J R_dot``."""
        return self._compiled("point").tangent(R, R_dot)

    def inverse_jvp(self, C: np.ndarray, C_dot: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(KIN^-1(C), J^-1 C_dot)`` without input checks."""
        return self._compiled("inverse").jvp(C, C_dot)

    def inverse_jacobian_product(self, C: np.ndarray, C_dot: np.ndarray) -> np.ndarray:
        """``J^-1 C_dot`` alone, without input checks (eq 8's ``J^-1 . C_dot_com``)."""
        return self._compiled("inverse").tangent(C, C_dot)

    # --- helpers -------------------------------------------------------------------------------

    def difference(self, C_a: np.ndarray, C_b: np.ndarray) -> np.ndarray:
        """``C_a - C_b`` with angle variables wrapped to ``[-pi, pi)`` (eq 8's error terms)."""
        return angle_difference(C_a, C_b, self._angle_weight)

    def _check_finite_result(self, C: np.ndarray, name: str, what: str) -> None:
        if not np.all(np.isfinite(C)):
            raise ValueError(f"{name} is a degenerate formation: {what} is undefined there")
