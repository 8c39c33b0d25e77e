"""Front camera model: mount, pinhole intrinsics, ground-plane homography.

Pure geometry (numpy only) shared by the renderer and by perception, so that the image the
simulator draws and the inverse perspective mapping perception applies are the same camera.

Conventions
- Robot frame: x forward, y left, z up; origin on the ground under the base centre.
- Camera frame (OpenCV): x right, y down, z along the optical axis.
- Pixel coordinates (u, v): u = column, v = row, origin top-left, pixel *centres* at integers,
  so the image spans u in [-0.5, W - 0.5]. This matches an OpenGL render with a vertical field
  of view ``fov_deg`` and aspect W/H (square pixels).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class CameraConfig:
    """Camera mount and intrinsics (see ``configs/robot/`` and ``configs/sim/``)."""

    width: int = 80
    height: int = 60
    fov_deg: float = 50.0  # vertical field of view
    mount_x: float = 0.30  # m ahead of the base centre
    mount_z: float = 0.30  # m above the ground
    pitch_deg: float = 55.0  # downward tilt of the optical axis from horizontal
    near: float = 0.02
    far: float = 5.0


def intrinsics(cam: CameraConfig) -> np.ndarray:
    """3x3 pinhole matrix K for pixel-centre coordinates (see module docstring)."""
    f = (cam.height / 2.0) / np.tan(np.radians(cam.fov_deg) / 2.0)
    return np.array(
        [[f, 0.0, cam.width / 2.0 - 0.5], [0.0, f, cam.height / 2.0 - 0.5], [0.0, 0.0, 1.0]]
    )


def mount_pose(cam: CameraConfig) -> tuple[np.ndarray, np.ndarray]:
    """Camera centre C (robot frame) and rotation R whose columns are the camera axes in the
    robot frame (x right, y down, z forward), so that p_robot = R @ p_cam + C."""
    p = np.radians(cam.pitch_deg)
    forward = np.array([np.cos(p), 0.0, -np.sin(p)])
    right = np.array([0.0, -1.0, 0.0])
    down = np.cross(forward, right)
    return np.array([cam.mount_x, 0.0, cam.mount_z]), np.column_stack([right, down, forward])


def pixel_from_ground(cam: CameraConfig) -> np.ndarray:
    """Homography mapping robot-frame ground points (x, y, 1) to pixels (u, v, 1) up to scale."""
    c, r = mount_pose(cam)
    rt = r.T
    return intrinsics(cam) @ np.column_stack([rt[:, 0], rt[:, 1], -rt @ c])


def ground_from_pixel(cam: CameraConfig) -> np.ndarray:
    """Inverse perspective mapping: pixels (u, v, 1) to robot-frame ground (x, y, 1) up to scale.
    Valid for pixels below the horizon only."""
    return np.linalg.inv(pixel_from_ground(cam))


def apply_homography(h: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """Apply a 3x3 homography to an (N, 2) array of points; returns (N, 2)."""
    pts = np.asarray(pts, dtype=float).reshape(-1, 2)
    q = np.column_stack([pts, np.ones(len(pts))]) @ h.T
    return q[:, :2] / q[:, 2:3]


def project_ground_points(cam: CameraConfig, pts_robot: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Project robot-frame ground points (N, 2) to pixels (N, 2); also returns a mask of the
    points in front of the camera and inside the image."""
    pts = np.asarray(pts_robot, dtype=float).reshape(-1, 2)
    c, r = mount_pose(cam)
    p_cam = (np.column_stack([pts, np.zeros(len(pts))]) - c) @ r  # rows: R^T (p - C)
    z = p_cam[:, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        uv = (p_cam @ intrinsics(cam).T)[:, :2] / z[:, None]
    inside = (
        (z > cam.near)
        & (uv[:, 0] >= -0.5) & (uv[:, 0] <= cam.width - 0.5)
        & (uv[:, 1] >= -0.5) & (uv[:, 1] <= cam.height - 0.5)
    )
    return uv, inside
