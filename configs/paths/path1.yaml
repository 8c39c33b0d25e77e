# Path 1: a gentle loop (an oval: two 3 m straights joined by R = 1.5 m half circles), 15.42 m.
# No forks or interference. Schema: see lsacpid/track.py (angles in degrees, + = left/CCW).
name: path1
start: {x: 0.0, y: 0.0, yaw: 0.0}
segments:
  - straight: 3.0
  - arc: {radius: 1.5, angle: 180}
  - straight: 3.0
  - arc: {radius: 1.5, angle: 180}
