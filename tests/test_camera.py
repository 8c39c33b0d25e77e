"""Camera geometry: projection and inverse perspective mapping agree."""

import numpy as np

from lsacpid.sim.camera import (
    CameraConfig,
    apply_homography,
    eye_from_robot,
    ground_from_pixel,
    intrinsics,
    project_ground_points,
    view_matrix,
    world_to_robot,
)


def test_projection_round_trip():
    cam = CameraConfig()
    pts = np.array([[0.5, 0.0], [0.6, 0.1], [0.45, -0.08]])
    uv, inside = project_ground_points(cam, pts)
    assert inside.all()
    back = apply_homography(ground_from_pixel(cam), uv)
    np.testing.assert_allclose(back, pts, atol=1e-9)


def test_axis_conventions():
    cam = CameraConfig()
    # A point straight ahead projects onto the middle column; a point to the left (y > 0)
    # appears left of it (smaller u); a nearer point appears lower in the image (larger v).
    uv, _ = project_ground_points(cam, np.array([[0.6, 0.0], [0.6, 0.1], [0.45, 0.0]]))
    assert abs(uv[0, 0] - (cam.width / 2 - 0.5)) < 1e-9
    assert uv[1, 0] < uv[0, 0]
    assert uv[2, 1] > uv[0, 1]


def test_view_matrix_agrees_with_the_projection_model():
    # The renderer's view matrix (constant mount composed with the body pose) puts world ground
    # points where project_ground_points puts them in the robot frame: same camera, same pixels.
    cam = CameraConfig(pitch_deg=62.0, mount_x=0.25, mount_z=0.35)
    pose = (1.3, -0.7, 2.1)
    x, y, yaw = pose
    ahead = np.array([[0.5, 0.0], [0.6, 0.1], [0.45, -0.08]])  # robot frame
    c, s = np.cos(yaw), np.sin(yaw)
    world = ahead @ np.array([[c, s], [-s, c]]) + [x, y]
    eye = np.column_stack([world, np.zeros(3), np.ones(3)]) @ view_matrix(eye_from_robot(cam), *pose).T
    p_cam = eye[:, :3] * [1.0, -1.0, -1.0]  # OpenGL eye (x right, y up, -z ahead) -> OpenCV
    uv_view = (p_cam @ intrinsics(cam).T)[:, :2] / p_cam[:, 2:3]
    uv, inside = project_ground_points(cam, world_to_robot(pose, world))
    assert inside.all()
    np.testing.assert_allclose(uv_view, uv, atol=1e-9)
