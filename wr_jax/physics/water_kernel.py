"""The pads' water wrench as one Pallas kernel: every pad of a batch a lane, each strip unrolled.

``water.foot_wrench`` is the reference: the same strip integral (``water._wrench``), written here
component by component, so that the kernel holds only elementwise arithmetic on (block,) vectors
of lanes — no (3,)-vectors, no gathers, no reduction across lanes — and reads and writes each
lane's numbers once (``FEATURES`` in, ``OUTPUTS`` out) instead of XLA's fusions passing the
pieces of the integral between them.  Written for GPUs (lanes = threads); on a CPU it runs in
Pallas' interpret mode, which is how tests/physics/test_water_kernel.py checks it against
``foot_wrench`` (1e-5) without a GPU.  Whether it is faster than XLA's own fusion of
``foot_wrench`` is a GPU measurement (``benchmarks/water_kernel.py``).
"""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import numpy as np
from jax.experimental import pallas as pl

from wr_jax.physics.water import _piece_integrals, wet_interval

# Rows of the kernel's input, one lane per pad: pos 3, rot 9 (row-major), lin_vel 3, ang_vel 3,
# then the per-pad parameters.  Padded to a power of two (GPU blocks are).
PARAMS = (
    "radius",
    "drag_coefficient",
    "density",
    "gravity",
    "pullout_radius_ratio",
    "hydrostatic_stroke",
    "compliant_band",
    "hydrostatic_on",
)
FEATURES, OUTPUTS = 32, 8  # 26 used (18 + 8), 6 used (force, torque)
BLOCK = 128  # lanes per program


def _cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def lane_wrench(x: list, n_strips: int) -> list:
    """The strip integral of ``water._wrench`` for vectors of lanes: ``x`` the 26 input rows, out
    the 6 rows (force, torque).  Pure elementwise jnp: the kernel's body, and testable on its
    own."""
    pos, rot, v, w = x[0:3], x[3:12], x[12:15], x[15:18]
    r, cd, rho, g, q, stroke, band_on, on = x[18:26]
    n = (rot[2], rot[5], rot[8])  # column 2 of the row-major rotation: the stroke-face normal
    h_norm = jnp.sqrt(n[1] * n[1] + n[0] * n[0])  # |n x z|, with n x z = (n_y, -n_x, 0)
    horizontal = h_norm < 1e-9
    safe = jnp.where(horizontal, 1.0, h_norm)
    e_h = (
        jnp.where(horizontal, rot[0], n[1] / safe),
        jnp.where(horizontal, rot[3], -n[0] / safe),
        jnp.where(horizontal, rot[6], 0.0),
    )
    e_v = _cross(n, e_h)
    slope = e_v[2]

    far = 2.0 * r
    lo, hi = wet_interval(pos[2], slope, r)

    vn0 = _dot(n, v)
    dvn = _dot(n, _cross(w, e_v))
    turning = jnp.abs(dvn) > 1e-12
    y0 = jnp.where(turning, -vn0 / jnp.where(turning, dvn, 1.0), far)
    q_r = q * r
    band = band_on > 0.5
    stroke_only = stroke > 0.5

    total_p, total_m = jnp.zeros_like(r), jnp.zeros_like(r)
    step = 2.0 * r / n_strips
    for s in range(n_strips):  # each strip, split where v_n changes sign (water._wrench)
        a = jnp.maximum(-r + s * step, lo)
        b = jnp.maximum(a, jnp.minimum(-r + (s + 1) * step if s + 1 < n_strips else r, hi))
        mid = jnp.clip(y0, a, b)
        for lo_s, hi_s in ((a, mid), (mid, b)):
            wet = hi_s > lo_s
            pushing = vn0 + 0.5 * (lo_s + hi_s) * dvn >= 0.0
            r_eff = jnp.where(pushing | band, r, q_r)
            lim = jnp.where(pushing | ~band, 2.0 * r, q_r)
            a_eff, b_eff = jnp.clip(lo_s, -lim, lim), jnp.clip(hi_s, -lim, lim)
            area, moment = _piece_integrals(a_eff, b_eff, r_eff)  # water's own pieces
            y_mid = 0.5 * (a_eff + b_eff)
            v_n = vn0 + y_mid * dvn
            depth = jnp.maximum(-(pos[2] + y_mid * slope), 0.0)
            static_on = jnp.where(stroke_only, pushing, True) * on
            pressure = cd * rho * (v_n * jnp.abs(v_n) + 2.0 * g * depth * static_on)
            pressure = jnp.where(wet, pressure, 0.0)
            total_p = total_p + pressure * area
            total_m = total_m + pressure * moment
    return [
        -n[0] * total_p,
        -n[1] * total_p,
        -n[2] * total_p,
        -e_h[0] * total_m,
        -e_h[1] * total_m,
        -e_h[2] * total_m,
    ]


def _kernel(x_ref, o_ref, *, n_strips: int):
    rows = lane_wrench([x_ref[i, :] for i in range(18 + len(PARAMS))], n_strips)
    for i, row in enumerate(rows):
        o_ref[i, :] = row
    for i in range(len(rows), OUTPUTS):
        o_ref[i, :] = jnp.zeros_like(rows[0])


def _lanes(x, n_strips: int, interpret: bool):
    """(6, n) force and torque rows of the (26, n) input rows: the kernel over the lanes, padded to
    blocks."""
    n = x.shape[1]
    lanes = -(-max(n, 1) // BLOCK) * BLOCK
    # Padding lanes: a dry pad well above the water (radius 1, no force), so nothing divides by 0.
    padded = (
        jnp.zeros((FEATURES, lanes), x.dtype)
        .at[2]
        .set(10.0)
        .at[18]
        .set(1.0)
        .at[: x.shape[0], :n]
        .set(x)
    )
    out = pl.pallas_call(
        functools.partial(_kernel, n_strips=n_strips),
        out_shape=jax.ShapeDtypeStruct((OUTPUTS, lanes), x.dtype),
        grid=(lanes // BLOCK,),
        in_specs=[pl.BlockSpec((FEATURES, BLOCK), lambda i: (0, i))],
        out_specs=pl.BlockSpec((OUTPUTS, BLOCK), lambda i: (0, i)),
        interpret=interpret,
    )(padded)
    return out[:6, :n]


@functools.cache
def _rows(n_strips: int, interpret: bool):
    """``_lanes`` whose vmap folds the batch into the lanes: the engine's step is vmapped over
    worlds of 4 pads each, and one kernel over all of them fills the blocks (vmap's own rule for a
    Pallas call would give every world a program of its own, 4 lanes of 128 used)."""

    @jax.custom_batching.custom_vmap
    def rows(x):
        return _lanes(x, n_strips, interpret)

    @rows.def_vmap
    def _folded(axis_size, in_batched, x):
        if not in_batched[0]:
            return rows(x), False
        b, f, n = x.shape
        out = rows(jnp.moveaxis(x, 0, 1).reshape(f, b * n))  # lanes: world-major, then pad
        return jnp.moveaxis(out.reshape(6, b, n), 1, 0), True

    return rows


def foot_wrench_pallas(
    pos, rot, lin_vel, ang_vel, *, n_strips: int = 16, interpret: bool | None = None, **params
):
    """``water.foot_wrench`` of a batch of pads (``pos`` (..., 3), ``rot`` (..., 3, 3), ...; the
    ``PARAMS`` as keywords, scalars or arrays of the leading shape) by the Pallas kernel.

    ``interpret``: Pallas' interpret mode (default: on a CPU, where no kernel is compiled).
    """
    if interpret is None:
        interpret = jax.default_backend() == "cpu"
    missing = [k for k in PARAMS if k not in params]
    if missing or set(params) - set(PARAMS):
        raise TypeError(f"foot_wrench_pallas: parameters {PARAMS} expected, got {sorted(params)}")
    pos = jnp.asarray(pos)
    lead = pos.shape[:-1]
    dtype = jnp.result_type(pos, rot, lin_vel, ang_vel, float)
    n = int(np.prod(lead, dtype=int))
    rows = [
        jnp.broadcast_to(jnp.asarray(a, dtype), lead + tail).reshape(n, -1)
        for a, tail in ((pos, (3,)), (rot, (3, 3)), (lin_vel, (3,)), (ang_vel, (3,)))
    ]
    rows += [jnp.broadcast_to(jnp.asarray(params[k], dtype), lead).reshape(n, 1) for k in PARAMS]
    x = jnp.concatenate(rows, axis=1).T  # (26, n): lanes last
    out = _rows(n_strips, bool(interpret))(x).T
    return out[:, :3].reshape(lead + (3,)), out[:, 3:].reshape(lead + (3,))
