"""Camera geometry: projection and inverse perspective mapping agree."""

import numpy as np

from lsacpid.sim.camera import (
    CameraConfig,
    apply_homography,
    ground_from_pixel,
    project_ground_points,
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
