"""PyBullet simulation: world (ground, physics clock), robot (URDF, v/omega -> wheels), camera."""
