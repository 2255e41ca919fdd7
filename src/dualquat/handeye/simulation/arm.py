"""A six-axis arm as the simulator's robot: DH kinematics, joint-encoder noise and DH errors.

The arm is a chain of six revolute joints in the standard (distal) Denavit-Hartenberg
convention: link i is ``A_i = Rz(θ_i) Tz(d_i) Tx(a_i) Rx(α_i)`` with ``θ_i = q_i +
offset_i``, and the flange pose is ``T_base_gripper = A_1 A_2 ... A_6`` (DH frame 0 is
the robot base frame, frame 6 the flange, i.e. the simulator's gripper frame).  A DH
table is an array ``(6, 4)`` of rows ``(a, α, d, offset)``: lengths in metres (or the
scene's unit), angles in radians.  :data:`UR5_DH` is Universal Robots' published table
of the UR5 (an 0.85 m reach arm, the size of the simulator's workspace).

How the arm measures (:class:`ArmRobot`; ``simulate(..., robot_model="arm")``):

- the controller holds the joints at ``q`` (the stations are chosen in joint space,
  through the NOMINAL table: inverse kinematics of the commanded flange poses, or
  joint-space motions of a subset of joints);
- the flange really is at ``T_true = FK(DH_true, q)``: the true table is the nominal
  one plus the DH errors (drawn once per scene);
- the encoders read ``q + δq``, ``δq ~ N(0, diag(σ_q²))`` independently per pose, and
  the robot reports ``T_base_gripper = FK(DH_nominal, q + δq)``.

Jacobians are in the residual convention of :mod:`dualquat.handeye.model`: a change
of the flange pose ``[R t; 0 1]`` is ``R -> R Exp(δω)`` (δω in the flange's own frame)
and ``t -> t + δt`` (δt in the base frame), ordered ``(δω, δt)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ... import quaternion as quat
from ...errors import DualQuatError

__all__ = [
    "MIXED_FAMILIES",
    "UR5_DH",
    "ArmRobot",
    "forward_kinematics",
    "inverse_kinematics",
    "joint_covariance",
    "joint_origins",
]

Array = NDArray[np.float64]

#: The UR5's standard DH table, rows ``(a [m], α [rad], d [m], offset [rad])`` for the
#: joints base, shoulder, elbow, wrist 1, wrist 2, wrist 3 (Universal Robots' published values).
UR5_DH = np.array(
    [
        [0.0, math.pi / 2, 0.089159, 0.0],
        [-0.425, 0.0, 0.0, 0.0],
        [-0.39225, 0.0, 0.0, 0.0],
        [0.0, math.pi / 2, 0.10915, 0.0],
        [0.0, -math.pi / 2, 0.09465, 0.0],
        [0.0, 0.0, 0.0823, 0.0],
    ]
)
UR5_DH.flags.writeable = False

#: The motion families of ``joints="mixed"``, one per block of poses: every joint
#: (stations through inverse kinematics), the wrist, the arm, shoulder-elbow-wrist 1
#: (parallel axes: planar motions) and the last two wrist joints.
MIXED_FAMILIES: tuple[tuple[int, ...] | None, ...] = (None, (3, 4, 5), (0, 1, 2), (1, 2, 3), (4, 5))

# Inverse kinematics: the start configurations (elbow up and down, wrist flipped or not,
# shoulder either way round), Gauss-Newton iterations from each, the largest joint step
# (radians) and the error accepted as converged (radians, metres).
_IK_STARTS = np.array(
    [
        [0.0, -math.pi / 2, math.pi / 2, -math.pi / 2, -math.pi / 2, 0.0],
        [math.pi, -math.pi / 2, math.pi / 2, -math.pi / 2, -math.pi / 2, 0.0],
        [0.0, -math.pi / 2, -math.pi / 2, -math.pi / 2, math.pi / 2, 0.0],
        [math.pi, -math.pi / 2, -math.pi / 2, -math.pi / 2, math.pi / 2, 0.0],
        [math.pi / 2, -math.pi / 3, math.pi / 2, 0.0, math.pi / 2, 0.0],
        [-math.pi / 2, -math.pi / 3, math.pi / 2, 0.0, math.pi / 2, 0.0],
    ]
)
_IK_ITERATIONS = 30
_IK_MAX_STEP = 0.5
_IK_TOL = 1e-12


def _links(dh: Array, q: Array) -> list[Array]:
    """The six link transforms ``A_i`` ``(..., 4, 4)`` at joint angles ``(..., 6)``."""
    shape = q.shape[:-1]
    out = []
    for i in range(6):
        a, alpha, d, offset = dh[i]
        theta = q[..., i] + offset
        c, s = np.cos(theta), np.sin(theta)
        ca, sa = math.cos(alpha), math.sin(alpha)
        A = np.zeros((*shape, 4, 4))
        A[..., 0, 0], A[..., 0, 1], A[..., 0, 2], A[..., 0, 3] = c, -s * ca, s * sa, a * c
        A[..., 1, 0], A[..., 1, 1], A[..., 1, 2], A[..., 1, 3] = s, c * ca, -c * sa, a * s
        A[..., 2, 1], A[..., 2, 2], A[..., 2, 3] = sa, ca, d
        A[..., 3, 3] = 1.0
        out.append(A)
    return out


def forward_kinematics(dh: ArrayLike, q: ArrayLike, *, jacobian: bool = False) -> Array | tuple[Array, Array]:
    """The flange pose ``T_base_gripper`` ``(..., 4, 4)`` at joint angles ``(..., 6)``, and its Jacobian.

    Parameters
    ----------
    dh : array_like, shape (6, 4)
        Rows ``(a, α, d, offset)`` of the standard DH convention (module docstring).
    q : array_like, shape (..., 6)
        Joint angles, radians.
    jacobian : bool
        Also return ``d(δω, δt) / dq`` ``(..., 6, 6)``: column j is joint j's
        rotation axis ``z`` in the flange frame (``Rᵀ z``) over its lever
        ``z × (t - o)`` in the base frame (``o`` a point of the axis).
    """
    table = np.asarray(dh, dtype=np.float64)
    joints = np.asarray(q, dtype=np.float64)
    T = np.broadcast_to(np.eye(4), (*joints.shape[:-1], 4, 4)).copy()
    axes, origins = [], []
    for A in _links(table, joints):
        axes.append(T[..., :3, 2])
        origins.append(T[..., :3, 3])
        T = T @ A
    if not jacobian:
        return T
    z = np.stack(axes, axis=-1)  # (..., 3, 6): joint j's axis z_{j-1}, base frame
    o = np.stack(origins, axis=-1)
    lever = np.cross(z, T[..., :3, 3, None] - o, axisa=-2, axisb=-2, axisc=-2)
    J = np.concatenate([np.swapaxes(T[..., :3, :3], -1, -2) @ z, lever], axis=-2)
    return T, J


def joint_origins(dh: ArrayLike, q: ArrayLike) -> Array:
    """The origins ``(..., 6, 3)`` of DH frames 1 to 6 (the last is the flange), base frame."""
    T = np.broadcast_to(np.eye(4), (*np.shape(q)[:-1], 4, 4))
    out = []
    for A in _links(np.asarray(dh, dtype=np.float64), np.asarray(q, dtype=np.float64)):
        T = T @ A
        out.append(T[..., :3, 3])
    return np.stack(out, axis=-2)


def _pose_error(T: Array, T_goal: Array) -> Array:
    """``(log(Rᵀ R_goal), t_goal - t)`` ``(..., 6)``: the module's convention."""
    R_err = np.swapaxes(T[..., :3, :3], -1, -2) @ T_goal[..., :3, :3]
    return np.concatenate([quat.as_rotvec(quat.from_matrix(R_err)), T_goal[..., :3, 3] - T[..., :3, 3]], axis=-1)


def inverse_kinematics(
    dh: ArrayLike, T_goal: ArrayLike, *, min_height: float = -math.inf
) -> tuple[Array, NDArray[np.bool_]]:
    """Joint angles ``(m, 6)`` that put the flange at ``(m, 4, 4)`` poses, and which converged ``(m,)``.

    Gauss-Newton on ``(log(Rᵀ R_goal), t_goal - t)`` with the Jacobian of
    :func:`forward_kinematics`, from a few start configurations at once (each pose
    keeps the solution of the first start, in a fixed order, that reaches it).  A
    solution counts when its error is below 1e-12 (radians, metres; lengths in the
    table's unit) and every joint origin (DH frames 1 to 5) is above ``z = min_height``
    in the base frame.  Angles are wrapped to ``[-π, π)``.  Poses no start reaches are
    marked False (their angles are zero).
    """
    table = np.asarray(dh, dtype=np.float64)
    goal = np.asarray(T_goal, dtype=np.float64)
    m, k = len(goal), len(_IK_STARTS)
    # Every start for every pose in one batch: row s * m + i is start s of pose i.
    q = np.repeat(_IK_STARTS, m, axis=0)
    goals = np.tile(goal, (k, 1, 1))
    active = np.arange(k * m)
    solved = np.zeros(k * m, dtype=bool)
    for _ in range(_IK_ITERATIONS):
        if not len(active):
            break
        T, J = forward_kinematics(table, q[active], jacobian=True)
        e = _pose_error(T, goals[active])
        done = np.max(np.abs(e), axis=-1) < _IK_TOL
        solved[active[done]] = True
        active, J, e = active[~done], J[~done], e[~done]
        Jt = np.swapaxes(J, -1, -2)
        # A tiny damping keeps the steps finite at singular configurations.
        step = np.linalg.solve(Jt @ J + 1e-12 * np.eye(6), (Jt @ e[..., None]))[..., 0]
        size = np.linalg.norm(step, axis=-1, keepdims=True)
        q[active] += step * np.minimum(1.0, _IK_MAX_STEP / np.maximum(size, 1e-300))
    q = np.mod(q + math.pi, 2 * math.pi) - math.pi
    solved &= np.all(joint_origins(table, q)[..., :5, 2] > min_height, axis=-1)
    solved_by_start = solved.reshape(k, m)
    first = np.argmax(solved_by_start, axis=0)  # the first start that reached each pose
    found = solved_by_start[first, np.arange(m)]
    out = np.where(found[:, None], q.reshape(k, m, 6)[first, np.arange(m)], 0.0)
    return out, found


def joint_covariance(dh: ArrayLike, q: ArrayLike, joint_sigma: ArrayLike) -> Array:
    """Covariance ``(..., 6, 6)`` of ``FK(dh, q + δq)`` for ``δq ~ N(0, diag(σ²))``, to first order.

    ``J diag(σ²) Jᵀ`` with the Jacobian of :func:`forward_kinematics` at q: the
    covariance of ``(δω, δt)``, δω in the flange frame, δt in the base frame (the
    robot-noise convention of :mod:`dualquat.handeye.model`).
    """
    _, J = forward_kinematics(dh, q, jacobian=True)
    var = np.broadcast_to(np.asarray(joint_sigma, dtype=np.float64) ** 2, (6,))
    cov = np.einsum("...ik,k,...jk->...ij", J, var, J)
    return np.asarray(0.5 * (cov + np.swapaxes(cov, -1, -2)))


@dataclass(frozen=True, eq=False)
class ArmRobot:
    """The six-axis arm of ``simulate(..., robot_model=ArmRobot(...))`` (``"arm"``: all defaults).

    Attributes
    ----------
    dh : array_like, shape (6, 4), optional
        The NOMINAL DH table, rows ``(a, α, d, offset)`` (lengths in the scene's
        ``units``, angles in radians): what the robot's controller believes and
        reports through.  Default :data:`UR5_DH` (scaled to the units).
    joint_noise : float or array_like, shape (6,), default 0
        Standard deviation of each joint encoder's reading, radians (one for all
        joints, or one per joint), independent per pose.
    dh_error : (float, float), default (0, 0)
        ``(σ_length in metres, σ_angle in radians)``: the true table is the nominal one
        plus independent Gaussian errors of ``a`` and ``d`` (σ_length) and of ``α`` and
        the joint offset (σ_angle), drawn once per scene.
    joints : None, tuple of int or "mixed", default None
        Which joints move between stations.  None: all of them (the simulator's usual
        stations, reached by inverse kinematics of the nominal arm).  A tuple of joint
        indices (0 base, 1 shoulder, 2 elbow, 3 wrist 1, 4 wrist 2, 5 wrist 3), e.g.
        ``(3, 4, 5)`` for a wrist-only motion: one base configuration (of 16 usual
        stations, the one whose view keeps the target farthest inside the image) and the
        listed joints moved from it by up to `joint_range_deg` each.
        ``"mixed"``: blocks of `block_size` poses, each of a family of
        :data:`MIXED_FAMILIES` drawn by the seed, around its own base configuration.
    joint_range_deg : float, default 30
        The largest change of a moving joint from the base configuration, degrees
        (uniform in ``±joint_range_deg``).
    block_size : int, default 10
        Poses per block of ``joints="mixed"``.
    """

    dh: Any = None
    joint_noise: Any = 0.0
    dh_error: Any = (0.0, 0.0)
    joints: Any = None
    joint_range_deg: float = 30.0
    block_size: int = 10

    def __post_init__(self) -> None:
        if self.dh is not None:
            table = np.array(self.dh, dtype=np.float64)
            if table.shape != (6, 4):
                raise DualQuatError(f"Expected the arm's `dh` to have shape (6, 4), got {table.shape}.")
            if not np.all(np.isfinite(table)):
                raise DualQuatError("The arm's `dh` table contains NaN or inf.")
            table.flags.writeable = False
            object.__setattr__(self, "dh", table)
        sigma = np.array(self.joint_noise, dtype=np.float64) if _is_numeric(self.joint_noise) else np.array(np.nan)
        if sigma.shape not in ((), (6,)) or not np.all(np.isfinite(sigma) & (sigma >= 0)):
            raise DualQuatError(
                "Expected the arm's `joint_noise` to be a finite non-negative number or 6 of them (radians), "
                f"got {self.joint_noise!r}."
            )
        sigma = np.broadcast_to(sigma, (6,)).copy()
        sigma.flags.writeable = False
        object.__setattr__(self, "joint_noise", sigma)
        try:
            pair = tuple(float(v) for v in self.dh_error)
        except (TypeError, ValueError):
            pair = ()
        if len(pair) != 2 or not all(math.isfinite(v) and v >= 0 for v in pair):
            raise DualQuatError(
                "Expected the arm's `dh_error` to be a pair (length sigma in metres, angle sigma in radians) "
                f"of finite non-negative numbers, got {self.dh_error!r}."
            )
        object.__setattr__(self, "dh_error", pair)
        object.__setattr__(self, "joints", _check_joints(self.joints))
        span = float(self.joint_range_deg) if _is_numeric(self.joint_range_deg) else math.nan
        if not 0 < span <= 180:
            raise DualQuatError(
                f"Expected the arm's `joint_range_deg` to be a number in (0, 180], got {self.joint_range_deg!r}."
            )
        object.__setattr__(self, "joint_range_deg", span)
        if isinstance(self.block_size, bool) or not isinstance(self.block_size, int) or self.block_size < 2:
            raise DualQuatError(
                f"Expected the arm's `block_size` to be an integer of at least 2, got {self.block_size!r}."
            )

    def nominal_table(self, scale: float = 1.0) -> Array:
        """The nominal DH table in metres: `dh` divided by `scale` (the length of one metre in the scene's units)."""
        if self.dh is None:
            return np.array(UR5_DH)
        table = np.array(self.dh, dtype=np.float64)
        table[:, [0, 2]] /= scale
        return table

    def true_table(self, nominal: Array, rng: np.random.Generator) -> Array:
        """The true DH table in metres: `nominal` (metres) plus the DH errors drawn from `rng`."""
        sigma_length, sigma_angle = self.dh_error
        error = rng.standard_normal((6, 4)) * np.array([sigma_length, sigma_angle, sigma_length, sigma_angle])
        return np.asarray(nominal + error)

    def __repr__(self) -> str:
        table = "UR5" if self.dh is None else "a 6 x 4 table"
        return (
            f"ArmRobot(dh={table}, joint_noise={self.joint_noise.tolist()}, dh_error={self.dh_error}, "
            f"joints={self.joints!r}, joint_range_deg={self.joint_range_deg:g}, block_size={self.block_size})"
        )


def _is_numeric(value: Any) -> bool:
    try:
        np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        return False
    return not isinstance(value, bool | str)


def _check_joints(joints: Any) -> tuple[int, ...] | str | None:
    if joints is None or joints == "mixed":
        return joints
    wording = f"Expected the arm's `joints` to be None, 'mixed' or distinct joint indices in 0-5, got {joints!r}."
    if isinstance(joints, str):
        raise DualQuatError(wording)
    try:
        out = tuple(int(j) for j in joints if not isinstance(j, bool) and int(j) == j)
        valid = len(out) == len(tuple(joints))
    except (TypeError, ValueError):
        raise DualQuatError(wording) from None
    if not valid or not out or len(set(out)) != len(out) or not all(0 <= j <= 5 for j in out):
        raise DualQuatError(wording)
    return tuple(sorted(out))
