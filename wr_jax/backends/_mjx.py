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

__all__ = ["jac_dot", "mjx", "put_model"]


def put_model(mj, device=None):
    """``mjx.put_model`` with the one static field our models never use made canonical.

    ``_impl.geom_rbound_hfield`` is a numpy copy of the geoms' bounding radii, read only by
    height-field collisions (this robot has no height field, and contacts are disabled).  As a
    static field it would make models that differ only in geometry (a link length, the pad
    radius) compile separately; zeroed, they stack into one program like any other array leaf.
    """
    m = mjx.put_model(mj, device=device)
    bound = m._impl.geom_rbound_hfield
    return m.tree_replace({"_impl.geom_rbound_hfield": bound * 0})
