# Pioneer 3-AT-like skid-steer base and its front camera:
# exactly the fields of lsacpid.sim.robot.RobotConfig (camera: lsacpid.sim.camera.CameraConfig).
urdf: p3at.urdf               # in lsacpid/assets/, or a path
wheel_radius: 0.111           # m (matches the URDF)
track_width: 0.40             # m (matches the URDF)
skid_factor: 1.0              # effective track = skid_factor * track_width
max_wheel_torque: 10.0        # N m per wheel motor
max_wheel_speed: 9.0          # rad/s
wheel_friction: 0.9           # wheel-ground friction coefficient
lateral_friction_scale: 0.1   # anisotropic friction along the wheel axle
camera:
  width: 80
  height: 60
  fov_deg: 50.0               # vertical
  mount_x: 0.30               # m ahead of the base centre
  mount_z: 0.30               # m above the ground
  pitch_deg: 55.0             # down from horizontal
  near: 0.02
  far: 5.0
