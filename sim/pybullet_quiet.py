"""Import pybullet without its build-time banner on stdout.

pybullet's C extension prints ``pybullet build time: ...`` to file descriptor 1 when it is imported.
Commands such as ``mulebot urdf > robot.urdf`` must keep stdout clean, so the import runs with fd 1
pointed at stderr.
"""

from __future__ import annotations

import ctypes
import os
import sys
from types import ModuleType


def import_pybullet() -> ModuleType:
    """The ``pybullet`` module, imported with its banner sent to stderr instead of stdout."""
    cached: ModuleType | None = sys.modules.get("pybullet")
    if cached is not None:
        return cached
    sys.stdout.flush()
    saved = os.dup(1)
    try:
        os.dup2(2, 1)
        import pybullet
    finally:
        ctypes.CDLL(None).fflush(None)  # the banner sits in C's stdio buffer until flushed
        os.dup2(saved, 1)
        os.close(saved)
    module: ModuleType = pybullet
    return module
