"""``mujoco.mjx``, imported with its optional-Warp notice kept off stdout.

mujoco.mjx prints "Failed to import warp: ..." when the optional MuJoCo Warp is absent; that
is not ours to report (wr_jax does not use it), and stdout carries our results.  Every module
of the package takes ``mjx`` from here.
"""

import contextlib
import io

with contextlib.redirect_stdout(io.StringIO()):
    from mujoco import mjx
    from mujoco.mjx._src.support import jac_dot  # not re-exported by mujoco.mjx

__all__ = ["jac_dot", "mjx"]
