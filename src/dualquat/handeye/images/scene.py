"""Synthetic image sets with known truth: simulated robot stations, a board, a camera, and its views.

:func:`simulate_views` places the stations with :func:`dualquat.handeye.simulate`
(either setup, its reachable workspace and its robot noise), puts a board in OpenCV's
frame (centred where the simulator's target is, facing the camera) and keeps the
stations whose view shows every board point inside the image.  It returns the truth
and the detections a perfect detector would make with isotropic Gaussian pixel noise
(``pixel_noise``): the pixel-noise model of :mod:`dualquat.handeye.images.refine`
exactly.  :meth:`SimulatedViews.render` draws the same views as images
(:func:`dualquat.handeye.images.render.render_view`), for the whole pipeline from pixels.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ...errors import DualQuatError
from ..camera import CameraIntrinsics, project
from ..simulation import simulate
from .board import Board
from .detect import Detection
from .render import Lighting, board_texture, render_view

__all__ = ["DEFAULT_BOARDS", "DEFAULT_CAMERA", "SimulatedViews", "simulate_views"]

Array = NDArray[np.float64]

#: The camera of the synthetic sets: 1280 x 960, a 1100 px focal length (a 60 degree
#: horizontal field of view) and a moderate barrel distortion.
DEFAULT_CAMERA = CameraIntrinsics(1100.0, 1100.0, 641.3, 478.6, np.array([-0.12, 0.09, 4e-4, -3e-4, 0.0]), 1280, 960)
#: Boards that fill a good part of that camera's view in each setup (eye-in-hand: 0.3-0.6 m
#: away; eye-to-hand: 1.0-1.5 m away), metres.
DEFAULT_BOARDS = {
    ("eye-in-hand", "charuco"): Board("charuco", 7, 9, 0.02, 0.015, "DICT_6X6_250"),
    ("eye-in-hand", "chessboard"): Board("chessboard", 7, 10, 0.02),
    ("eye-to-hand", "charuco"): Board("charuco", 7, 9, 0.04, 0.03, "DICT_6X6_250"),
    ("eye-to-hand", "chessboard"): Board("chessboard", 7, 10, 0.04),
}

# The board frame from the simulator's target frame: a half turn about x (OpenCV's z
# points into the board, the simulator's out of its face), the board's centre at the origin.
_FLIP = np.diag([1.0, -1.0, -1.0, 1.0])
#: Views seen more obliquely than this (board normal against the line of sight) are skipped.
MAX_OBLIQUITY_DEG = 65.0


@dataclass(frozen=True, eq=False)
class SimulatedViews:
    """A synthetic set: truth, measured robot poses and the detections of every view.

    Attributes
    ----------
    setup : str
    board : Board
    camera : CameraIntrinsics
    X, Y : ndarray, shape (4, 4)
        The truth (Y in the board's OpenCV frame).
    T_base_gripper : ndarray, shape (N, 4, 4)
        Measured robot poses (with the robot noise).
    T_base_gripper_true, T_camera_target : ndarray, shape (N, 4, 4)
        The noise-free robot poses and the board's true pose in each view.
    detections : tuple of Detection
        All board points at their true pixels plus Gaussian noise of `pixel_noise`.
    pixel_noise : float
    robot_noise : (float, float)
    seed : int
    """

    setup: str
    board: Board
    camera: CameraIntrinsics
    X: Array
    Y: Array
    T_base_gripper: Array
    T_base_gripper_true: Array
    T_camera_target: Array
    detections: tuple[Detection, ...]
    pixel_noise: float
    robot_noise: tuple[float, float]
    seed: int

    @property
    def true_pixels(self) -> tuple[Array, ...]:
        """The exact pixels of every board point in each view."""
        P = self.board.object_points()
        out = []
        for T in self.T_camera_target:
            uv = project(P @ T[:3, :3].T + T[:3, 3], self.camera)
            assert isinstance(uv, np.ndarray)
            out.append(uv)
        return tuple(out)

    def render(
        self, *, blur: float = 0.8, noise: float = 3.0, lighting_spread: float = 0.3, supersample: int = 3
    ) -> list[NDArray[np.uint8]]:
        """The views as 8-bit grey images, with varied light (gain, offset, gradient, vignetting) per view."""
        rng = np.random.default_rng([self.seed, 7])
        texture = board_texture(self.board)
        images = []
        for T in self.T_camera_target:
            light = Lighting(
                gain=220.0 * (1 - lighting_spread * rng.uniform(0, 1)),
                offset=rng.uniform(5, 25),
                gradient=tuple(lighting_spread * rng.uniform(-1, 1, 2)),
                vignetting=lighting_spread * rng.uniform(0, 1),
            )
            images.append(
                render_view(
                    self.board,
                    self.camera,
                    T,
                    blur=blur,
                    noise=noise,
                    lighting=light,
                    supersample=supersample,
                    texture=texture,
                    rng=rng,
                )
            )
        return images


def _visible(board: Board, camera: CameraIntrinsics, T: Array) -> bool:
    P = board.object_points()
    pc = P @ T[:3, :3].T + T[:3, 3]
    if np.any(pc[:, 2] <= 0):
        return False
    normal_towards_camera = -T[:3, 2]
    centre = pc.mean(axis=0)
    cos_obliquity = float(normal_towards_camera @ (-centre) / np.linalg.norm(centre))
    if cos_obliquity < np.cos(np.radians(MAX_OBLIQUITY_DEG)):
        return False
    uv = project(pc, camera)
    assert isinstance(uv, np.ndarray) and camera.width is not None and camera.height is not None
    step = board.square if board.square is not None else board.spacing
    assert step is not None
    margin = float(step * camera.fx / pc[:, 2].max())  # one square of margin for the detector
    return bool(
        np.all(uv[:, 0] > margin)
        and np.all(uv[:, 0] < camera.width - 1 - margin)
        and np.all(uv[:, 1] > margin)
        and np.all(uv[:, 1] < camera.height - 1 - margin)
    )


def simulate_views(
    setup: str,
    n_views: int,
    *,
    board: Board | None = None,
    camera: CameraIntrinsics = DEFAULT_CAMERA,
    pixel_noise: float = 0.5,
    robot_noise: tuple[float, float] = (0.0, 0.0),
    seed: int = 0,
) -> SimulatedViews:
    """A synthetic image set (see the module docstring), lengths in metres.

    Parameters
    ----------
    setup : {"eye-in-hand", "eye-to-hand"}
    n_views : int
    board : Board, optional
        Default: the ChArUco board of :data:`DEFAULT_BOARDS` for the setup.
    camera : CameraIntrinsics
    pixel_noise : float
        σ of the isotropic Gaussian noise on every detected pixel (per axis).
    robot_noise : (float, float)
        ``(σ_r, σ_t)`` of the robot poses, radians and metres (the simulator's model).
    seed : int
    """
    if board is None:
        board = DEFAULT_BOARDS[(setup, "charuco")]
    w, h = board.extent
    x0, y0 = board.pattern_origin
    centre = np.eye(4)
    centre[:3, 3] = [-(x0 + w / 2), -(y0 + h / 2), 0.0]
    board_in_target = _FLIP @ centre  # board frame -> simulator target frame
    kept: list[int] = []
    for attempt in range(4):
        n_draw = 4 * n_views * (attempt + 1)
        sim = simulate(setup, n_draw, robot_noise=robot_noise, seed=seed + 1000 * attempt)
        C_all = sim.T_camera_target_true @ board_in_target
        kept = [i for i in range(n_draw) if _visible(board, camera, C_all[i])][:n_views]
        if len(kept) == n_views:
            break
    else:
        raise DualQuatError(f"Could not place {n_views} views with the whole board in the image; only {len(kept)}.")
    idx = np.array(kept)
    C = C_all[idx]
    rng = np.random.default_rng([seed, 3])
    P = board.object_points()
    ids = np.arange(len(P))
    detections = []
    for k, T in enumerate(C):
        uv = project(P @ T[:3, :3].T + T[:3, 3], camera)
        assert isinstance(uv, np.ndarray)
        noisy = uv + pixel_noise * rng.standard_normal(uv.shape)
        detections.append(Detection(ids, noisy, (camera.width or 0, camera.height or 0), None, f"view {k}"))
    return SimulatedViews(
        setup=setup,
        board=board,
        camera=camera,
        X=sim.X.copy(),
        Y=sim.Y @ board_in_target,
        T_base_gripper=sim.T_base_gripper[idx].copy(),
        T_base_gripper_true=sim.T_base_gripper_true[idx].copy(),
        T_camera_target=C,
        detections=tuple(detections),
        pixel_noise=float(pixel_noise),
        robot_noise=(float(robot_noise[0]), float(robot_noise[1])),
        seed=seed,
    )
