# Path 2: many curvatures, 27.67 m: S-bends (R 1.0, R 1.2), a tight turn (R 0.6), a wide turn
# (R 2.0), a bump (R 0.7 right-left-right), and a left end of mixed radii (0.8, 1.2, 0.9).
# Three spur forks, stains, noise specks and short gaps fool a naive per-row centroid detector.
# Schema: see lsacpid/track.py (angles in degrees, + = left/CCW; `at` is arc length in m).
name: path2
start: {x: 0.0, y: 0.0, yaw: 0.0}
segments:
  - straight: 5.5                       # s  0.000 -  5.500  east
  - arc: {radius: 1.0, angle: -45}      # S-bend
  - arc: {radius: 1.0, angle: 45}
  - straight: 1.5                       # s  7.071 -  8.571
  - arc: {radius: 0.6, angle: 90}       # tight left, now north
  - straight: 1.1743
  - arc: {radius: 2.0, angle: 90}       # wide left, now west   s 10.688 - 13.829
  - straight: 1.5                       # s 13.829 - 15.329
  - arc: {radius: 0.7, angle: -70}      # bump
  - arc: {radius: 0.7, angle: 140}
  - arc: {radius: 0.7, angle: -70}
  - straight: 1.0                       # s 18.750 - 19.750
  - arc: {radius: 1.2, angle: -40}      # S-bend
  - arc: {radius: 1.2, angle: 40}
  - straight: 0.927                     # s 21.426 - 22.353
  - arc: {radius: 0.8, angle: 120}
  - arc: {radius: 1.2, angle: -60}
  - arc: {radius: 0.9, angle: 120}      # now east again
  - straight: 0.5                       # s 27.170 - 27.670
forks:
  - {at: 2.5, angle: 35, length: 0.45}
  - {at: 14.5, angle: -40, length: 0.4}
  - {at: 19.2, angle: 45, length: 0.35}
interference:
  - {type: stain, at: 3.8, offset: 0.10, radius: 0.045}
  - {type: gap, at: 4.6, length: 0.03}
  - {type: noise, at: 8.0, offset: -0.12, radius: 0.06, count: 20, size: 0.012, seed: 2}
  - {type: stain, at: 12.0, offset: -0.13, radius: 0.05}
  - {type: gap, at: 16.9, length: 0.025}
  - {type: stain, at: 20.2, offset: 0.09, radius: 0.035}
  - {type: gap, at: 22.0, length: 0.03}
  - {type: noise, at: 26.0, offset: 0.12, radius: 0.05, count: 15, size: 0.012, seed: 5}
