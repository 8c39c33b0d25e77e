"""A PyBullet ``DIRECT`` client of one's own, connected without PyBullet's stdout chatter."""

from __future__ import annotations

import os
import sys

import pybullet as p
from pybullet_utils import bullet_client


def connect_direct() -> bullet_client.BulletClient:
    """A new ``DIRECT`` client; the C library's connect message (``argv[0]=``) is swallowed so
    command output and error messages stay clean."""
    sys.stdout.flush()
    saved, devnull = os.dup(1), os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 1)
        return bullet_client.BulletClient(connection_mode=p.DIRECT)
    finally:
        os.dup2(saved, 1)
        os.close(saved)
        os.close(devnull)
