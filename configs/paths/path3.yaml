# Path 3: sharp corners, 24.17 m: 90 deg corners of R = 0.5 m (the tightest radius whose arc the
# default camera still sees from on the line), a zig-zag (right then left) and a right-hand
# hairpin of R = 0.6 m; three spur forks, stains, noise and short gaps.
# Schema: see lsacpid/track.py (angles in degrees, + = left/CCW; `at` is arc length in m).
name: path3
start: {x: 0.0, y: 0.0, yaw: 0.0}
segments:
  - straight: 2.5                       # s  0.000 -  2.500  east
  - arc: {radius: 0.5, angle: -90}      # zig-zag: right ...
  - straight: 0.8
  - arc: {radius: 0.5, angle: 90}       # ... then left
  - straight: 1.5                       # s  4.871 -  6.371
  - arc: {radius: 0.5, angle: 90}       # now north
  - straight: 4.3                       # s  7.156 - 11.456
  - arc: {radius: 0.5, angle: 90}       # now west
  - straight: 1.2
  - arc: {radius: 0.5, angle: 90}       # now south
  - straight: 0.8
  - arc: {radius: 0.6, angle: -90}      # hairpin: right ...
  - arc: {radius: 0.6, angle: -90}      # ... and right again, now north
  - straight: 0.8
  - arc: {radius: 0.5, angle: 90}       # now west
  - straight: 1.6                       # s 18.497 - 20.097
  - arc: {radius: 0.5, angle: 90}       # now south
  - straight: 2.5                       # s 20.882 - 23.382
  - arc: {radius: 0.5, angle: 90}       # now east again
forks:
  - {at: 1.2, angle: 40, length: 0.5}
  - {at: 8.5, angle: -35, length: 0.5}
  - {at: 21.8, angle: 45, length: 0.4}
interference:
  - {type: gap, at: 5.5, length: 0.03}
  - {type: stain, at: 10.0, offset: 0.11, radius: 0.045}
  - {type: noise, at: 13.0, offset: -0.10, radius: 0.06, count: 18, size: 0.012, seed: 3}
  - {type: gap, at: 17.0, length: 0.025}
  - {type: stain, at: 19.0, offset: -0.10, radius: 0.04}
  - {type: gap, at: 22.6, length: 0.03}
