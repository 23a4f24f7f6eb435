"""Water wrench on one footpad (paper eq. 10-13, the self-consistent strip form, docs/model.md).

World z is up and the undisturbed free surface is z = 0.  The pad is a disc of radius r with
stroke-face normal n.  It is cut into ``n_strips`` strips of equal width parallel to the water
line (e_h = unit(n x z)); a strip at in-plane offset y along e_v = n x e_h has half-chord
w(y) = sqrt(r^2 - y^2).  Each wet part of a strip pushes on the pad with

    dF = -n C_D rho w(y) (v_n |v_n| + 2 g d(y)) dy,

v_n = n . v(y) the normal velocity (> 0 while the face moves into the water) and d(y) the
depth of the strip's centre line.  This reduces to Glasheen & McMahon's
F = C_D S rho (u^2 / 2 + g h) for a horizontal pad.

Two choices make the quadrature converge fast and vary smoothly as the pad crosses the surface
(both are ours; the paper sums midpoint strips):
  * each strip is clipped at the water line, so only its wet part counts (no jump in force as
    the surface passes a strip centre), and split where v_n changes sign (the compliant pad's
    radius switch and the kink of v_n |v_n| fall on a piece boundary);
  * the strip's area and first moment are integrated exactly (the half-chord's square-root
    edges), and only v_n and d are taken at the wet part's midpoint.  A pad at uniform depth
    and velocity is then exact for any strip count.

Two readings of the paper are parameters (docs/model.md gives the evidence for the defaults):

* **hydrostatic** (§IV-B: "hydrostatic pressure multiplied by the area of the bottom of the
  air cavity"): ``"stroke"`` applies 2 g d only where the face moves into the water
  (v_n >= 0), where a cavity is open above it; ``"always"`` on every wet strip, pull-out
  included.
* **compliant pad** (§IV-A): while a strip pulls out (v_n < 0) the flaps fold.  With the ratio
  q = ``pullout_radius_ratio`` (paper: r_R = r / 4), ``"band"`` keeps the central band
  |y| <= q r at the full chord sqrt(r^2 - y^2) (flaps folded about axes parallel to the water
  line; 31.5% of the disc for q = 1/4, the text's "69% smaller", and what eq. 10 integrates
  when only its offset becomes (k Delta - r_R)); ``"disc"`` shrinks the pad to a concentric
  disc of radius q r (6.25% of the area).  Both are the rigid pad for q = 1.
"""

from __future__ import annotations

import inspect
from functools import partial
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np


def _half_area(y, r, xp=jnp):
    """Integral of sqrt(r^2 - t^2) dt from 0 to y (y clipped to [-r, r]); only differences are used.

    atan2(y, sqrt(r^2 - y^2)) rather than arcsin(y / r): under jit XLA may turn y / r into
    y * (1 / r) = 0.99999994 at the rim, where arcsin's infinite slope costs 1e-4 of the area.
    """
    y = xp.clip(y, -r, r)
    s = (r - y) * (r + y)
    # sqrt's slope is infinite at the rim (s = 0), where c's coefficient in the result, y - r^2 y /
    # y^2, is zero: a zero slope there keeps forward-mode derivatives finite (inf x 0 would be NaN).
    inside = s > 0.0
    c = xp.where(inside, xp.sqrt(xp.where(inside, s, 1.0)), 0.0)
    return 0.5 * (y * c + r * r * xp.arctan2(y, c))


def _half_moment(y, r, xp=jnp):
    """Integral of t sqrt(r^2 - t^2) dt from -r to y (y clipped to [-r, r])."""
    y = xp.clip(y, -r, r)
    return -(xp.maximum((r - y) * (r + y), 0.0) ** 1.5) / 3.0


# Cephes' single-precision arctangent (Moshier): |t| <= tan(pi/8) after one reduction by pi/4,
# then this odd polynomial; within 3.1 ulp of atan2 over 2e6 random pairs (jnp.arctan2: 1.4 ulp).
_ATAN_COEFFICIENTS = (8.05374449538e-2, -1.38776856032e-1, 1.99777106478e-1, -3.33329491539e-1)


@jax.custom_jvp
def atan2_f32(y, x):
    """``jnp.arctan2(y, x)`` for float32 as selects and a polynomial, which XLA:CPU vectorises over
    a loop's elements (its own atan2 is a call per element: 13% of a CPU step, issue 46).  Its
    derivative is atan2's own, (x dy - y dx) / (x^2 + y^2), not the polynomial's."""
    ax, ay = jnp.abs(x), jnp.abs(y)
    big, small = jnp.maximum(ax, ay), jnp.minimum(ax, ay)
    u = small / jnp.where(big > 0.0, big, 1.0)  # [0, 1]
    reduce = u > 0.41421356  # tan(pi/8)
    t = jnp.where(reduce, (u - 1.0) / (u + 1.0), u)
    z = t * t
    poly = jnp.zeros_like(z)
    for c in _ATAN_COEFFICIENTS:
        poly = poly * z + c
    angle = poly * z * t + t + jnp.where(reduce, np.float32(np.pi / 4), 0.0)
    angle = jnp.where(ay > ax, np.float32(np.pi / 2) - angle, angle)
    angle = jnp.where(x < 0.0, np.float32(np.pi) - angle, angle)
    return jnp.where(y < 0.0, -angle, angle)


@atan2_f32.defjvp
def _atan2_f32_jvp(primals, tangents):
    (y, x), (dy, dx) = primals, tangents
    d = y * y + x * x  # in the order of JAX's own rule for atan2
    return atan2_f32(y, x), dy * (x / d) + (dx * -y) / d


def _arctan2(y, x, xp):
    """atan2 in ``xp``: the vectorised float32 form under JAX, numpy's (or XLA's float64) else."""
    if xp is jnp and jnp.result_type(y, x) == jnp.float32:
        return atan2_f32(y, x)
    return xp.arctan2(y, x)


def _piece_integrals(a, b, r, xp=jnp):
    """(area, first moment) of the disc's chord over the piece [a, b] (ends clipped to [-r, r]):
    ``_half_area(b) - _half_area(a)`` and ``_half_moment(b) - _half_moment(a)``, their plain
    references (tests/physics/test_water.py), computed cheaply (issue 46: the strip loop's end
    points are most of a CPU step's water).

    One square root an end point (s^1.5 as s sqrt(s): no pow, whose exp and log were the dearest
    transcendental), and one arctangent a piece: the end points are the vectors (c, y) of length r
    (c = sqrt(r^2 - y^2)) at the angles theta = atan2(y, c), so theta_b - theta_a is the angle
    between them, atan2(c_a y_b - y_a c_b, c_a c_b + y_a y_b), free of cancellation on a thin
    piece.  It reads c as the references do, so its derivatives are theirs, at the rim too.
    """

    def end(y):
        y = xp.clip(y, -r, r)
        s = (r - y) * (r + y)
        # sqrt's slope is infinite at the rim (s = 0): a zero one there keeps forward-mode
        # derivatives finite (inf x 0 would be NaN), as in _half_area.
        inside = s > 0.0
        c = xp.where(inside, xp.sqrt(xp.where(inside, s, 1.0)), 0.0)
        return y, xp.where(inside, s, 0.0), c

    ya, sa, ca = end(a)
    yb, sb, cb = end(b)
    angle = _arctan2(ca * yb - ya * cb, ca * cb + ya * yb, xp)
    return 0.5 * (yb * cb - ya * ca + r * r * angle), -(sb * cb - sa * ca) / 3.0


def wet_interval(z, slope, r, xp=jnp):
    """(lo, hi): the pad's wet interval of y, where z + y * slope < 0 (elementwise).  Bounds beyond
    +-r mean "no limit" (2 r); a dry flat pad gets lo > hi."""
    far = 2.0 * r
    flat = xp.abs(slope) < 1e-9
    y_cut = -z / xp.where(flat, 1.0, slope)
    wet_all = z < 0.0
    lo = xp.where(flat, xp.where(wet_all, -far, far), xp.where(slope < 0, y_cut, -far))
    hi = xp.where(flat, xp.where(wet_all, far, -far), xp.where(slope > 0, y_cut, far))
    return lo, hi


@partial(jax.jit, static_argnames=("n_strips",))
def foot_wrench(
    pos,
    rot,
    lin_vel,
    ang_vel,
    *,
    radius=0.02,
    drag_coefficient=0.703,
    density=1000.0,
    gravity=9.81,
    pullout_radius_ratio=1.0,
    n_strips: int = 16,
    hydrostatic_stroke=0.0,
    compliant_band=0.0,
    hydrostatic_on=1.0,
):
    """Force and torque of the water on one footpad, in the world frame.

    Args:
      pos: (3,) pad centre (m); the free surface is z = 0, water below.
      rot: (3, 3) pad axes as columns; ``rot[:, 2]`` is the stroke-face normal n.
      lin_vel: (3,) velocity of the pad centre (m/s).
      ang_vel: (3,) angular velocity of the pad (rad/s).
      radius: pad radius r (m).
      drag_coefficient: C_D* (dimensionless).
      density: water density rho (kg/m^3).
      gravity: g (m/s^2), for the hydrostatic term 2 g d.
      pullout_radius_ratio: q, the folded pad's size / r while a strip pulls out (v_n < 0);
        1.0 is the rigid pad, 0.25 the paper's compliant pad.
      n_strips: number of strips across the pad (static).
      hydrostatic_stroke: 1 applies the hydrostatic term only while the face moves into the
        water ("stroke" reading), 0 on every wet strip ("always"); may be traced.
      compliant_band: 1 folds the pad to the central band |y| <= q r ("band" reading), 0 to
        the concentric disc of radius q r ("disc"); may be traced.
      hydrostatic_on: 0 drops the hydrostatic term: the air cavity above the face has sealed, so
        water presses on both faces and their pressures cancel (``cavity_step``); may be traced.

    Returns:
      ``(force, torque)``: (3,) force on the pad (N) and (3,) torque about ``pos`` (N m).
      Leading dimensions broadcast (``pos`` (5, 3) with one ``rot`` (3, 3) gives (5, 3) each,
      and the scalar parameters may be arrays of those leading dimensions); numpy or jax
      inputs; the result has the inputs' floating dtype (float64 in, float64 out when x64 is
      on).  Inputs of the wrong shape raise ValueError.
    """
    return _broadcast(
        jnp,
        pos,
        rot,
        lin_vel,
        ang_vel,
        radius,
        drag_coefficient,
        density,
        gravity,
        pullout_radius_ratio,
        n_strips,
        hydrostatic_stroke,
        compliant_band,
        hydrostatic_on,
    )


def foot_wrench_numpy(pos, rot, lin_vel, ang_vel, **params):
    """``foot_wrench`` evaluated with numpy (float64), the same code, keywords and defaults: for
    per-step Python loops."""
    bound = inspect.signature(foot_wrench).bind(pos, rot, lin_vel, ang_vel, **params)
    bound.apply_defaults()  # in foot_wrench's order, which is _broadcast's
    return _broadcast(np, *bound.arguments.values())


_TRAILING = {"pos": (3,), "rot": (3, 3), "lin_vel": (3,), "ang_vel": (3,)}


def _broadcast(xp, pos, rot, lin_vel, ang_vel, *params):
    """Check the inputs' shapes and map the one-pad integral over their broadcast leading dims."""
    arrays = dict(
        zip(_TRAILING, (xp.asarray(x) for x in (pos, rot, lin_vel, ang_vel)), strict=True)
    )
    for name, tail in _TRAILING.items():
        shape = arrays[name].shape
        if shape[len(shape) - len(tail) :] != tail or len(shape) < len(tail):
            dims = ", ".join(["..."] + [str(t) for t in tail])
            raise ValueError(f"foot_wrench: {name} must have shape ({dims}), got {shape}")
    *scalars, n_strips, stroke, band, hydro_on = params
    scalars = [xp.asarray(v) for v in (*scalars, stroke, band, hydro_on)]
    lead = np.broadcast_shapes(
        *(arrays[k].shape[: arrays[k].ndim - len(t)] for k, t in _TRAILING.items()),
        *(v.shape for v in scalars),
    )
    if not lead:
        return _wrench(xp, *arrays.values(), *scalars[:5], n_strips, *scalars[5:])
    flat = [xp.broadcast_to(arrays[k], lead + t).reshape((-1, *t)) for k, t in _TRAILING.items()]
    flat += [xp.broadcast_to(v, lead).reshape(-1) for v in scalars]

    def one(p, r, v, w, rad, cd, rho, g, q, st, bd, on):
        return _wrench(xp, p, r, v, w, rad, cd, rho, g, q, n_strips, st, bd, on)

    if xp is jnp:
        force, torque = jax.vmap(one)(*flat)
    else:
        out = [one(*row) for row in zip(*flat, strict=True)]
        force, torque = np.stack([f for f, _ in out]), np.stack([t for _, t in out])
    return force.reshape(lead + (3,)), torque.reshape(lead + (3,))


def _wrench(
    xp,
    pos,
    rot,
    lin_vel,
    ang_vel,
    radius,
    drag_coefficient,
    density,
    gravity,
    pullout_radius_ratio,
    n_strips,
    hydrostatic_stroke=0.0,
    compliant_band=0.0,
    hydrostatic_on=1.0,
):
    """The strip integral, written once for any numpy-like array namespace ``xp``."""
    pos, rot, lin_vel, ang_vel = (xp.asarray(x) for x in (pos, rot, lin_vel, ang_vel))
    dtype = xp.result_type(pos, rot, lin_vel, ang_vel, float)
    pos, rot, lin_vel, ang_vel = (x.astype(dtype) for x in (pos, rot, lin_vel, ang_vel))
    r = xp.asarray(radius, dtype)
    n = rot[:, 2]

    # Water-line direction e_h; for a horizontal pad any in-plane axis will do (depth is uniform).
    h = xp.cross(n, xp.asarray([0.0, 0.0, 1.0], dtype))
    h_norm = xp.linalg.norm(h)
    horizontal = h_norm < 1e-9
    e_h = xp.where(horizontal, rot[:, 0], h / xp.where(horizontal, 1.0, h_norm))
    e_v = xp.cross(n, e_h)
    slope = e_v[2]  # depth(y) = -(pos_z + y * slope)

    far = 2.0 * r
    lo, hi = wet_interval(pos[2], slope, r, xp)

    edges = xp.linspace(-r, r, n_strips + 1)
    a = xp.maximum(edges[:-1], lo)
    b = xp.minimum(edges[1:], hi)
    b = xp.maximum(a, b)

    # v_n is linear in y: v_n(y) = vn0 + y * dvn.  Splitting each strip where v_n changes sign
    # keeps the compliant pad's radius switch (and |v_n|'s kink) on a piece boundary.
    vn0 = xp.dot(n, lin_vel)
    dvn = xp.dot(n, xp.cross(ang_vel, e_v))
    turning = xp.abs(dvn) > 1e-12
    y0 = xp.where(turning, -vn0 / xp.where(turning, dvn, 1.0), far)
    mid = xp.clip(y0, a, b)
    a = xp.concatenate([a, mid])
    b = xp.concatenate([mid, b])
    wet = b > a
    y_mid = 0.5 * (a + b)

    v_n = vn0 + y_mid * dvn
    pushing = v_n >= 0.0
    q_r = pullout_radius_ratio * r
    # Folded disc: the chord of a disc of radius q r.  Folded band: the full chord, |y| <= q r.
    band = xp.asarray(compliant_band) > 0.5  # an array: ~ on a Python bool is an integer
    r_eff = xp.where(pushing | band, r, q_r)
    lim = xp.where(pushing | ~band, 2.0 * r, q_r)  # band: the piece clipped to [-q r, q r]
    a_eff, b_eff = xp.clip(a, -lim, lim), xp.clip(b, -lim, lim)
    area, moment = _piece_integrals(a_eff, b_eff, r_eff, xp)  # of w dy and of y w dy
    # v_n keeps its sign on a piece, so the band's clipped piece is judged at its own midpoint.
    y_mid = 0.5 * (a_eff + b_eff)
    v_n = vn0 + y_mid * dvn
    depth = xp.maximum(-(pos[2] + y_mid * slope), 0.0)
    # Hydrostatic term: everywhere wet, or ("stroke") only where an air cavity is open above the
    # face.
    static_on = xp.where(xp.asarray(hydrostatic_stroke) > 0.5, pushing, True) * hydrostatic_on
    pressure = drag_coefficient * density * (v_n * xp.abs(v_n) + 2.0 * gravity * depth * static_on)
    pressure = xp.where(wet, pressure, 0.0)

    force = -n * xp.sum(pressure * area)
    # Torque of -n p dA at y e_v about the centre: (y e_v) x (-n) = -y e_h.
    torque = -e_h * xp.sum(pressure * moment)
    return force, torque


class HullWrench(NamedTuple):
    """The water on the hull's underside, in the world frame."""

    force: jax.Array  # (3,) N
    torque: jax.Array  # (3,) N m, about the hull's centre (the torso frame's origin, the COM)
    volume: jax.Array  # immersed volume (m^3)
    clearance: (
        jax.Array
    )  # height of the underside's lowest corner above the surface (m; < 0: in the water)


def hull_wrench(
    centre,
    rot,
    lin_vel,
    ang_vel,
    *,
    length,
    width,
    depth,
    height,
    drag_coefficient,
    density,
    gravity,
    cells=(16, 4),
    xp=jnp,
) -> HullWrench:
    """Buoyancy and drag of the water on a box hull (docs/model.md, "The body and the water").

    The hull is a box of ``length`` x ``width`` (along the torso's x and y axes, centred on
    ``centre``) whose underside lies ``depth`` below ``centre`` along the torso's -z axis
    (``rot``'s columns are the torso's axes).  The underside is cut into ``cells`` (nx, ny)
    cells of area A; at its centre p a cell has the immersed column c = clip(-p_z, 0, height)
    (m) and the velocity v = lin_vel + ang_vel x (p - centre).  Each wet cell (c > 0) takes

      * Archimedes' buoyancy rho g c A |n_z| upward (c A |n_z|: the water column above its
        horizontal projection, so the sum is the immersed volume, exact for a level hull); and
      * the slap and stroke drag -n C_D rho A v_n |v_n| / 2 along the underside's outward normal
        n = -rot[:, 2], v_n = n . v (> 0 moving into the water, < 0 pulling out: the water
        resists both ways), in the pads' form (``foot_wrench``'s dynamic term: Glasheen &
        McMahon's F = C_D S rho (u^2 / 2 + g h)).

    The hull is not a cavity-making pad: water closes round it, so its hydrostatic term is
    Archimedes' on every wet cell.  Midpoint cells converge in ``cells`` for a tilted hull
    (tests/physics/test_hull.py).  ``xp``: ``jnp`` (traced) or ``np``.
    """
    centre, rot, lin_vel, ang_vel = (xp.asarray(x) for x in (centre, rot, lin_vel, ang_vel))
    dtype = xp.result_type(centre, rot, float)
    nx, ny = cells
    x = (xp.arange(nx, dtype=dtype) + 0.5) / nx - 0.5
    y = (xp.arange(ny, dtype=dtype) + 0.5) / ny - 0.5
    gx, gy = xp.meshgrid(x * length, y * width, indexing="ij")
    local = xp.stack(
        [gx.ravel(), gy.ravel(), xp.full(nx * ny, -depth, dtype)], axis=-1
    )  # (c, 3) torso frame
    arm = local @ rot.T  # (c, 3) world offsets from the centre
    p = centre + arm
    v = lin_vel + xp.cross(ang_vel, arm)
    n = -rot[:, 2]
    area = length * width / (nx * ny)
    column = xp.clip(-p[:, 2], 0.0, height)
    wet = column > 0.0
    v_n = v @ n
    drag = (
        -0.5 * drag_coefficient * density * area * xp.where(wet, v_n * xp.abs(v_n), 0.0)
    )  # along n
    lift = density * gravity * area * xp.abs(n[2]) * column  # upward
    f = drag[:, None] * n + lift[:, None] * xp.asarray([0.0, 0.0, 1.0], dtype)
    corners = xp.asarray([[sx * 0.5, sy * 0.5, 0.0] for sx in (-1, 1) for sy in (-1, 1)], dtype)
    corners = corners * xp.asarray([length, width, 0.0], dtype) + xp.asarray(
        [0.0, 0.0, -depth], dtype
    )
    lowest = xp.min((centre + corners @ rot.T)[:, 2])
    return HullWrench(
        f.sum(0), xp.cross(arm, f).sum(0), (area * xp.abs(n[2]) * column).sum(), lowest
    )


class Cavity(NamedTuple):
    """Each pad's air cavity (``water.cavity: lifetime``): the memory one step hands the next.

    A pad **opens** a cavity when its centre goes under the surface.  The cavity seals
    ``seal_time`` later (:func:`seal_time`); a pad that re-enters the water within ``radius`` of
    where its cavity opened before that, re-enters its own open cavity.
    """

    opened: jax.Array  # (k,) when the pad's last cavity opened (s); -inf before the first
    where: jax.Array  # (k, 2) the pad centre's horizontal position then (m)
    wet: jax.Array  # (k,) the centre was under the surface at the last step
    inside: jax.Array  # (k,) the pad is in the water inside its own earlier cavity


def cavity_init(k: int, dtype) -> Cavity:
    return Cavity(
        jnp.full(k, -jnp.inf, dtype),
        jnp.zeros((k, 2), dtype),
        jnp.zeros(k, bool),
        jnp.zeros(k, bool),
    )


def seal_time(radius, gravity, coefficient):
    """How long a disc's air cavity stays open: ``coefficient`` sqrt(r / g) (docs/model.md, "The air
    cavity's lifetime": Glasheen & McMahon 1996's low-Froude-number disc entry, independent of the
    entry speed; 2.285 sqrt(r/g) = 0.103 s for the 2 cm pad)."""
    return coefficient * jnp.sqrt(radius / gravity)


def cavity_step(cav: Cavity, pos, t, seal, radius) -> tuple[Cavity, jax.Array, jax.Array]:
    """The cavities after the step at ``t`` of pads at ``pos`` (k, 3), relative to the surface.

    Returns (the new memory, ``sealed``: (k,) a wet pad whose cavity has sealed, so water lies above
    its face; ``in_air``: (k,) a wet pad inside its own cavity that has not yet sealed: it meets
    air).
    """
    wet = pos[:, 2] < 0.0
    enter = wet & ~cav.wet
    near = jnp.linalg.norm(pos[:, :2] - cav.where, axis=-1) < radius
    again = enter & (t - cav.opened < seal) & near
    new = enter & ~again
    opened = jnp.where(new, t, cav.opened)
    where = jnp.where(new[:, None], pos[:, :2], cav.where)
    inside = jnp.where(enter, again, cav.inside) & wet
    sealed = wet & (t - opened >= seal)
    return Cavity(opened, where, wet, inside), sealed, inside & ~sealed
