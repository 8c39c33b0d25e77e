"""Track geometry: loading and closure checks, primitives, progress, deviation, laps, texture."""

import math

import numpy as np
import pytest
import yaml

from lsacpid.errors import ConfigError
from lsacpid.track import draw_texture, load_path, track_from_dict


def oval(**extra):
    """A 3 m x R 1.5 m oval as a dict (the same shape as path1)."""
    return {
        "start": {"x": 0.0, "y": 0.0, "yaw": 0.0},
        "segments": [
            {"straight": 3.0}, {"arc": {"radius": 1.5, "angle": 180}},
            {"straight": 3.0}, {"arc": {"radius": 1.5, "angle": 180}},
        ],
        **extra,
    }


def write(tmp_path, data, name="p.yaml"):
    f = tmp_path / name
    f.write_text(yaml.safe_dump(data))
    return str(f)


def test_open_loop_is_rejected_with_the_miss(tmp_path):
    data = oval()
    data["segments"][2] = {"straight": 2.0}
    with pytest.raises(ConfigError, match=r"misses the start by 1\.000 m"):
        load_path(write(tmp_path, data))
    data = oval()
    data["segments"][3] = {"arc": {"radius": 1.5, "angle": 90}}
    with pytest.raises(ConfigError, match=r"-90\.0 deg in heading"):
        track_from_dict(data)


@pytest.mark.parametrize(
    "mutate, key",
    [
        (lambda d: d.update(segmnts=[]), "segmnts"),
        (lambda d: d["segments"].append({"arc": {"radius": 1.0, "angel": 90}}), "angel"),
        (lambda d: d["segments"].append({"arc": {"radius": -1.0, "angle": 90}}), "radius"),
        (lambda d: d["segments"].append({"straight": "far"}), "straight"),
        (lambda d: d["start"].pop("x"), "x"),
        (lambda d: d.update(forks=[{"at": 1.0, "angle": 30}]), "length"),
        (lambda d: d.update(interference=[{"type": "smudge", "at": 1.0}]), "type"),
        (lambda d: d.update(interference=[{"type": ["gap"], "at": 1.0}]), "type"),  # was a TypeError
        (lambda d: d.update(interference=[{"type": "gap", "at": 1.0, "radius": 0.1}]), "radius"),
        (lambda d: d.update(interference=[{"type": "gap", "at": 1.0, "length": 0.5}]), "length"),
        (lambda d: d.update(interference=[{"type": "noise", "at": 1.0, "count": 10**8}]), "count' .* <= 10000"),
    ],
)
def test_schema_errors_name_the_key(mutate, key):
    data = oval()
    mutate(data)
    with pytest.raises(ConfigError, match=key):
        track_from_dict(data)


def test_missing_and_malformed_files(tmp_path):
    with pytest.raises(ConfigError, match="unknown path 'nope'"):
        load_path("nope")
    with pytest.raises(ConfigError, match="not found"):
        load_path(str(tmp_path / "absent.yaml"))
    bad = tmp_path / "bad.yaml"
    bad.write_text("start: [1, 2\n")
    with pytest.raises(ConfigError, match="not valid YAML"):
        load_path(str(bad))


def test_primitive_lengths_and_curvature():
    t = track_from_dict(oval())
    assert t.length == pytest.approx(6.0 + 3.0 * math.pi)
    assert t.curvature_at(1.0) == 0.0
    assert t.curvature_at(4.0) == pytest.approx(1 / 1.5)
    assert t.curvature_at(t.length + 1.0) == 0.0  # wraps
    # the far end of the first half circle: 3 m up
    x, y, h = t.point_at(3.0 + 1.5 * math.pi)
    assert (x, y) == pytest.approx((3.0, 3.0), abs=1e-9)
    assert math.cos(h) == pytest.approx(-1.0)
    # a right-hand figure: every arc curves negative, and the loop closes clockwise
    square = track_from_dict(
        {"start": {"x": 0, "y": 0, "yaw": 90}, "segments": [{"straight": 1.0}, {"arc": {"radius": 0.5, "angle": -90}}] * 4}
    )
    assert square.length == pytest.approx(4.0 + math.pi)
    assert square.curvature_at(1.2) == pytest.approx(-2.0)
    assert square.start_pose[2] == pytest.approx(math.pi / 2)


def test_shipped_paths_load():
    lengths = {n: load_path(n).length for n in ("path1", "path2", "path3")}
    assert 25.0 <= lengths["path2"] <= 35.0
    assert load_path("path3").forks and load_path("path2").forks
    assert {i.type for i in load_path("path2").interference} == {"stain", "gap", "noise"}
    for n in lengths:  # feasible: no radius below 0.5 m
        k = [abs(seg.curvature) for seg in load_path(n).segments]
        assert max(k) <= 2.0 + 1e-9


def test_progress_is_monotonic_along_the_centre_line():
    t = load_path("path2")
    s_true = np.arange(0.0, t.length, 0.05)
    pts, hd = t.sample(s_true)
    offset = 0.05 * np.sin(s_true)  # wander either side of the line
    pts = pts + offset[:, None] * np.column_stack([-np.sin(hd), np.cos(hd)])
    prev, got = None, []
    for x, y in pts:
        prev = t.progress(x, y, prev)
        got.append(prev)
    got = np.array(got)
    assert np.all(np.diff(got) > 0)
    np.testing.assert_allclose(got, s_true, atol=0.01)
    # and without a hint, the global search agrees
    assert t.progress(*pts[100]) == pytest.approx(s_true[100], abs=0.01)


def test_lateral_deviation_sign_and_size():
    t = track_from_dict(oval())
    assert t.lateral_deviation(1.0, 0.1) == pytest.approx(0.1)  # left of an eastward straight
    assert t.lateral_deviation(1.0, -0.2) == pytest.approx(-0.2)
    # on the first (left) arc, centre (3, 1.5): inside the bend is left
    assert t.lateral_deviation(3.0 + 1.3, 1.5) == pytest.approx(0.2, abs=1e-4)
    assert t.lateral_deviation(3.0 + 1.6, 1.5) == pytest.approx(-0.1, abs=1e-4)
    # on the way back (westward straight at y = 3) left is -y
    assert t.lateral_deviation(1.5, 2.9) == pytest.approx(0.1)
    assert t.heading_error(1.0, 0.0, 0.3) == pytest.approx(0.3)
    assert t.heading_error(1.5, 3.0, -3.0) == pytest.approx(math.pi - 3.0)


def test_lap_tracker_fires_at_the_end_of_one_lap_only():
    t = track_from_dict(oval())
    lap = t.lap_tracker()
    s = np.arange(0.0, t.length + 0.5, 0.05)
    pts, _ = t.sample(s % t.length)
    fired = [lap.update(x, y) for x, y in pts]
    first = fired.index(True)
    assert s[first] == pytest.approx(t.length - 0.3, abs=0.06)
    assert not any(fired[: first])
    # near the start at the beginning is not a lap; going backwards undoes progress
    lap = t.lap_tracker()
    assert not lap.update(0.0, 0.0)
    for x, y in pts[:40]:
        lap.update(x, y)
    for x, y in pts[:40][::-1]:
        assert not lap.update(x, y)
    assert lap.travelled == pytest.approx(0.0, abs=1e-9)


def test_texture_draws_line_gaps_stains_and_forks():
    data = oval(
        forks=[{"at": 1.0, "angle": 45, "length": 0.4}],
        interference=[
            {"type": "gap", "at": 2.0, "length": 0.04},
            {"type": "stain", "at": 2.5, "offset": 0.1, "radius": 0.03},
            {"type": "noise", "at": 0.5, "offset": -0.2, "radius": 0.05, "count": 8, "seed": 1},
        ],
    )
    t = track_from_dict(data)
    tex = draw_texture(t, line_width=0.025, line_gray=0, background_gray=200, m_per_px=0.0025)

    def gray(x, y):
        c, r = np.round(tex.to_px(np.array([x, y]))[0]).astype(int)
        return int(tex.image[r, c])

    assert gray(0.5, 0.0) == 0 and gray(0.5, 0.01) == 0  # on the 2.5 cm line
    assert gray(0.5, 0.03) == 200  # beside it
    assert gray(2.02, 0.0) == 200  # in the gap
    assert gray(2.5, 0.1) == 0  # the stain
    assert gray(1.0 + 0.2, 0.2) == 0  # the fork, 45 deg to the left
    assert (tex.image[(tex.image < 100)].size * 0.0025**2) == pytest.approx(
        0.025 * (t.length + 0.4 - 0.04) + math.pi * 0.03**2, rel=0.05
    )
