"""foot_wrench against hand integrals of the strip model (docs/model.md, "Water wrench")."""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy import integrate
from scipy.spatial.transform import Rotation

from wr_jax.physics.water import foot_wrench

CD, RHO, G, R = 0.703, 1000.0, 9.81, 0.02
# float32 arithmetic on sums of ~1e2 terms: relative error ~1e-6; 1e-5 leaves margin.
F32_RTOL = 1e-5


def pad_axes(normal):
    """Rotation with rot[:, 2] = normal (any completion)."""
    n = np.asarray(normal, float) / np.linalg.norm(normal)
    a = np.array([0.0, 1.0, 0.0]) if abs(n[1]) < 0.9 else np.array([1.0, 0.0, 0.0])
    x = np.cross(a, n)
    x /= np.linalg.norm(x)
    return np.stack([x, np.cross(n, x), n], axis=1)


def reference(pos, rot, v, w, ratio=1.0, stroke=False, band=False):
    """Adaptive quadrature of the strip model's defining integral (independent of our rule).

    ``stroke``: the hydrostatic term only where v_n >= 0; ``band``: the folded pad is the band
    |y| <= ratio r at the full chord (else the disc of radius ratio r).
    """
    n = rot[:, 2]
    h = np.cross(n, [0.0, 0.0, 1.0])
    e_h = rot[:, 0] if np.linalg.norm(h) < 1e-9 else h / np.linalg.norm(h)
    e_v = np.cross(n, e_h)

    def integrand(y, moment):
        d = -(pos[2] + y * e_v[2])
        if d <= 0:
            return 0.0
        vn = n @ (v + np.cross(w, y * e_v))
        folded = vn < 0
        r = ratio * R if folded and not band else R
        if abs(y) >= r or (folded and band and abs(y) >= ratio * R):
            return 0.0
        static = 0.0 if (stroke and folded) else 2 * G * d
        p = CD * RHO * math.sqrt(r * r - y * y) * (vn * abs(vn) + static)
        return p * (y if moment else 1.0)

    pts = [0.0, ratio * R, -ratio * R]
    dvn = n @ np.cross(w, e_v)
    if abs(dvn) > 1e-12:
        pts.append(-(n @ v) / dvn)
    if abs(e_v[2]) > 1e-12:
        pts.append(-pos[2] / e_v[2])
    pts = [p for p in pts if -R < p < R]
    f = integrate.quad(integrand, -R, R, args=(False,), points=pts, limit=400, epsabs=1e-13)[0]
    m = integrate.quad(integrand, -R, R, args=(True,), points=pts, limit=400, epsabs=1e-13)[0]
    return -n * f, -e_h * m


def test_horizontal_pad_is_glasheen_mcmahon():
    # Face down, moving down at u, centre at depth d: F = C_D S rho (u^2/2 + g d), straight up.
    u, d = 1.3, 0.015
    f, t = foot_wrench(
        np.array([0.0, 0.0, -d]),
        pad_axes([0, 0, -1]),
        np.array([0.0, 0.0, -u]),
        np.zeros(3),
        n_strips=4,
    )
    expected = CD * math.pi * R**2 * RHO * (u**2 / 2 + G * d)
    np.testing.assert_allclose(np.asarray(f), [0, 0, expected], rtol=F32_RTOL, atol=1e-9)
    np.testing.assert_allclose(np.asarray(t), 0.0, atol=1e-9)


@pytest.mark.parametrize("z", [0.0, 0.001, 0.05])
def test_above_water_is_zero(z):
    for normal in ([0, 0, -1], [1, 0, 0], [0.3, 0.2, -0.9]):
        # Centre above the surface by more than r when tilted, or exactly at it when flat.
        height = z if normal == [0, 0, -1] else R + z
        f, t = foot_wrench(
            np.array([0.0, 0.0, height]), pad_axes(normal), np.array([0.0, 0.0, -2.0]), np.zeros(3)
        )
        assert np.all(np.asarray(f) == 0) and np.all(np.asarray(t) == 0)


def test_half_submerged_vertical_pad():
    # Normal along +x, centre on the surface, moving at v along +x: the lower half-disc is wet.
    # F_x = -C_D rho [v^2 pi r^2 / 4 + 2 g r^3 / 3]; the hydrostatic part acts below the centre.
    v = 0.8
    f, t = foot_wrench(
        np.zeros(3), pad_axes([1, 0, 0]), np.array([v, 0, 0]), np.zeros(3), n_strips=256
    )
    fx = -CD * RHO * (v**2 * math.pi * R**2 / 4 + 2 * G * R**3 / 3)
    np.testing.assert_allclose(float(f[0]), fx, rtol=1e-4)
    np.testing.assert_allclose(np.asarray(f)[1:], 0.0, atol=1e-9)
    # Torque about the centre: integral of y w (v^2 + 2 g d) over the wet half, d = -y (e_v = -z).
    my = CD * RHO * (v**2 * R**3 / 3 + 2 * G * math.pi * R**4 / 16)
    f_ref, t_ref = reference(np.zeros(3), pad_axes([1, 0, 0]), np.array([v, 0, 0]), np.zeros(3))
    np.testing.assert_allclose(np.linalg.norm(t_ref), my, rtol=1e-6)  # the reference itself
    np.testing.assert_allclose(np.asarray(t), t_ref, rtol=1e-3, atol=1e-9)


def test_compliant_pad_pulling_out():
    # Face down, moving *up* (v_n < 0): the folded pad has radius ratio * r.
    u, d, ratio = 0.9, 0.02, 0.25
    f, _ = foot_wrench(
        np.array([0.0, 0.0, -d]),
        pad_axes([0, 0, -1]),
        np.array([0.0, 0.0, u]),
        np.zeros(3),
        pullout_radius_ratio=ratio,
    )
    area = math.pi * (ratio * R) ** 2
    expected = CD * RHO * area / 2 * (-(u**2) + 2 * G * d)  # along -n = +z
    np.testing.assert_allclose(float(f[2]), expected, rtol=F32_RTOL)
    rigid, _ = foot_wrench(
        np.array([0.0, 0.0, -d]), pad_axes([0, 0, -1]), np.array([0.0, 0.0, u]), np.zeros(3)
    )
    np.testing.assert_allclose(float(rigid[2]), expected / ratio**2, rtol=F32_RTOL)


def _random_cases(seed=0, n=12):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        rot = Rotation.random(random_state=rng).as_matrix()
        pos = np.array([0.0, 0.0, rng.uniform(-1.5 * R, 1.0 * R)])
        yield pos, rot, rng.normal(0, 1.0, 3), rng.normal(0, 30.0, 3), rng.choice([1.0, 0.25])


def test_tilted_spinning_pads_match_quadrature(x64):
    for pos, rot, v, w, ratio in _random_cases():
        f, t = foot_wrench(pos, rot, v, w, pullout_radius_ratio=ratio, n_strips=512)
        f_ref, t_ref = reference(pos, rot, v, w, ratio)
        scale = max(np.linalg.norm(f_ref), 1e-3)
        # Midpoint values in each strip: error ~ (2r/N)^2 curvature; 512 strips -> < 1e-4.
        np.testing.assert_allclose(np.asarray(f), f_ref, atol=1e-4 * scale)
        np.testing.assert_allclose(np.asarray(t), t_ref, atol=1e-4 * scale * R)


def test_strip_convergence_is_second_order(x64):
    pos, rot, v, w = (
        np.array([0, 0, -0.004]),
        pad_axes([0.5, 0.1, -0.8]),
        np.array([0.3, 0, -1.2]),
        np.array([0, 20.0, 0]),
    )
    f_ref, _ = reference(pos, rot, v, w)
    errs = [
        np.linalg.norm(np.asarray(foot_wrench(pos, rot, v, w, n_strips=n)[0]) - f_ref)
        for n in (8, 16, 32, 64)
    ]
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all(orders > 1.5), (errs, orders)


def test_vmap_equals_loop_and_numpy_inputs():
    cases = list(_random_cases(seed=1, n=8))
    pos, rot, v, w = (np.stack([c[i] for c in cases]).astype(np.float32) for i in range(4))
    fv, tv = jax.vmap(lambda *a: foot_wrench(*a))(pos, rot, v, w)
    for i in range(len(cases)):
        fl, tl = foot_wrench(pos[i], rot[i], v[i], w[i])
        np.testing.assert_allclose(np.asarray(fv[i]), np.asarray(fl), rtol=1e-6, atol=1e-9)
        np.testing.assert_allclose(np.asarray(tv[i]), np.asarray(tl), rtol=1e-6, atol=1e-11)


def test_edge_cases_are_finite():
    for normal in ([0, 0, -1], [0, 0, 1], [1, 0, 0], [0, 1, 0]):
        for z in (0.0, -R, R, -1e-9):
            f, t = foot_wrench(np.array([0, 0, z]), pad_axes(normal), np.zeros(3), np.zeros(3))
            assert np.isfinite(np.asarray(f)).all() and np.isfinite(np.asarray(t)).all()


def test_numpy_evaluation_is_the_same_integral():
    from wr_jax.physics.water import foot_wrench_numpy

    for pos, rot, v, w, ratio in _random_cases(seed=2, n=8):
        f, t = foot_wrench(pos, rot, v, w, pullout_radius_ratio=ratio)
        fn, tn = foot_wrench_numpy(pos, rot, v, w, pullout_radius_ratio=ratio)
        scale = max(np.linalg.norm(fn), 1e-6)
        np.testing.assert_allclose(np.asarray(f), fn, atol=1e-5 * scale)  # float32 vs float64
        np.testing.assert_allclose(np.asarray(t), tn, atol=1e-5 * scale * R)


def test_folded_band_and_stroke_hydrostatics_on_a_horizontal_pad():
    # Face down at depth d, pulling out at u (v_n = -u): hand integrals of each reading.
    u, d, q = 0.9, 0.02, 0.25
    args = (np.array([0.0, 0.0, -d]), pad_axes([0, 0, -1]), np.array([0.0, 0.0, u]), np.zeros(3))
    band_area = 2 * R**2 * (q * math.sqrt(1 - q * q) + math.asin(q))  # |y| <= q r of the full chord
    assert abs(band_area / (math.pi * R**2) - 0.31496) < 1e-4  # the text's "69% smaller"
    for stroke in (0.0, 1.0):
        static = 0.0 if stroke else 2 * G * d  # no cavity over a face pulling out: no 2 g d
        for band, area in ((0.0, math.pi * (q * R) ** 2), (1.0, band_area)):
            f, t = foot_wrench(
                *args, pullout_radius_ratio=q, hydrostatic_stroke=stroke, compliant_band=band
            )
            np.testing.assert_allclose(
                float(f[2]), CD * RHO * area / 2 * (-(u**2) + static), rtol=F32_RTOL
            )
            np.testing.assert_allclose(np.asarray(t), 0.0, atol=1e-9)
    # Pushing (v_n > 0) neither reading changes anything.
    down = (args[0], args[1], -args[2], args[3])
    base = np.asarray(foot_wrench(*down)[0])
    for stroke, band in ((1.0, 0.0), (0.0, 1.0), (1.0, 1.0)):
        np.testing.assert_array_equal(
            np.asarray(
                foot_wrench(
                    *down, hydrostatic_stroke=stroke, compliant_band=band, pullout_radius_ratio=q
                )[0]
            ),
            base,
        )


@pytest.mark.parametrize("stroke, band", [(True, False), (False, True), (True, True)])
def test_readings_on_tilted_spinning_pads_match_quadrature(stroke, band, x64):
    for pos, rot, v, w, ratio in _random_cases(seed=7, n=12):
        f, t = foot_wrench(
            pos,
            rot,
            v,
            w,
            pullout_radius_ratio=ratio,
            n_strips=512,
            hydrostatic_stroke=float(stroke),
            compliant_band=float(band),
        )
        f_ref, t_ref = reference(pos, rot, v, w, ratio, stroke=stroke, band=band)
        scale = max(np.linalg.norm(f_ref), 1e-3)
        # As for the default reading: midpoint values in each piece, 512 strips -> < 1e-4.
        np.testing.assert_allclose(np.asarray(f), f_ref, atol=1e-4 * scale)
        np.testing.assert_allclose(np.asarray(t), t_ref, atol=1e-4 * scale * R)


def test_leading_dimensions_broadcast_and_shapes_are_checked(x64):
    from wr_jax.physics.water import foot_wrench_numpy

    rng = np.random.default_rng(3)
    pos = np.column_stack([np.zeros((5, 2)), rng.uniform(-0.03, 0.01, 5)])
    rot = pad_axes([0.2, 0.1, -1.0])
    vel = rng.normal(0, 1.0, (5, 3))
    radius = np.array([0.02, 0.015, 0.02, 0.01, 0.02])
    f, t = foot_wrench(pos, rot, vel, np.zeros(3), radius=radius, pullout_radius_ratio=0.25)
    assert (
        f.shape == t.shape == (5, 3) and f.dtype == np.float64
    )  # float64 in, float64 out (x64 on)
    for i in range(5):
        fi, ti = foot_wrench(
            pos[i], rot, vel[i], np.zeros(3), radius=radius[i], pullout_radius_ratio=0.25
        )
        np.testing.assert_allclose(np.asarray(f[i]), np.asarray(fi), rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(np.asarray(t[i]), np.asarray(ti), rtol=1e-12, atol=1e-15)
    fn, _ = foot_wrench_numpy(pos, rot, vel, np.zeros(3), radius=radius, pullout_radius_ratio=0.25)
    np.testing.assert_allclose(fn, np.asarray(f), rtol=1e-12, atol=1e-15)
    for bad, name in (((np.zeros(2), rot), "pos"), ((np.zeros(3), np.eye(2)), "rot")):
        with pytest.raises(ValueError, match=f"{name} must have shape"):
            foot_wrench(*bad, np.zeros(3), np.zeros(3))


def test_the_piece_integrals_equal_their_references(x64):
    # water._piece_integrals (one square root an end, one arctangent a piece: issue 46's cheaper
    # form) against the differences of the two closed forms it replaces, for pieces inside, across
    # and beyond the rim, the whole chord included, with finite forward-mode slopes (the
    # derivative engine differentiates through them).
    from wr_jax.physics import water

    rng = np.random.default_rng(0)
    ends = np.sort(rng.uniform(-0.03, 0.03, (4000, 2)), axis=1)
    ends = np.concatenate([ends, [[-0.02, 0.02], [-0.03, 0.03], [0.02, 0.02], [0.01, 0.01]]])
    a, b, r = jnp.asarray(ends[:, 0]), jnp.asarray(ends[:, 1]), jnp.float64(0.02)
    area, moment = water._piece_integrals(a, b, r)
    ref_area = water._half_area(b, r) - water._half_area(a, r)
    ref_moment = water._half_moment(b, r) - water._half_moment(a, r)
    np.testing.assert_allclose(area, ref_area, rtol=1e-12, atol=1e-18)
    np.testing.assert_allclose(moment, ref_moment, rtol=1e-12, atol=1e-19)

    # The slopes in both ends and in r (the folded pad's q r is traced): the references', at the
    # rim too, where both read the chord's zero slope (a half-angle form that did not broke the
    # sensitivity map's d lift / d pullout_ratio, found by benchmarks.datasets compare).
    def both(e):
        piece = water._piece_integrals(e[0], e[1], e[2])
        ref = (
            water._half_area(e[1], e[2]) - water._half_area(e[0], e[2]),
            water._half_moment(e[1], e[2]) - water._half_moment(e[0], e[2]),
        )
        return jnp.stack(piece), jnp.stack(ref)

    args = jnp.concatenate([jnp.asarray(ends), jnp.full((len(ends), 1), 0.02)], axis=1)
    slopes, ref_slopes = jax.vmap(jax.jacfwd(both))(args)
    assert np.isfinite(np.asarray(slopes)).all()
    np.testing.assert_allclose(slopes, ref_slopes, rtol=1e-9, atol=1e-15)


def test_the_float32_arctangent_is_atan2_to_rounding():
    # water.atan2_f32 (a polynomial XLA:CPU vectorises, issue 46) against float64 atan2 over the
    # plane, the axes and the origin included: within 4 ulp of the angle (it measures 3.1; XLA's
    # own float32 atan2 1.4), and its derivative is atan2's own (x dy - y dx) / (x^2 + y^2).
    from wr_jax.physics import water

    rng = np.random.default_rng(1)
    y, x = rng.standard_normal((2, 200_000)).astype(np.float32)
    y[:50], x[50:100] = 0.0, 0.0
    y[100:150] *= 1e-6  # thin pieces: tiny angles near 0 and near pi
    got = np.asarray(jax.jit(water.atan2_f32)(y, x), np.float64)
    ref = np.arctan2(y.astype(np.float64), x.astype(np.float64))
    ulp = np.spacing(np.abs(ref).astype(np.float32)).astype(np.float64)
    nonzero = ref != 0.0
    assert np.all(got[~nonzero] == 0.0)
    assert np.max(np.abs(got - ref)[nonzero] / ulp[nonzero]) <= 4.0
    for edge in [(1.0, 0.0), (-1.0, 0.0), (0.0, -1.0), (1.0, 1.0), (-1.0, -1.0)]:
        e = np.float32(edge)
        assert float(water.atan2_f32(*e)) == pytest.approx(math.atan2(*edge), rel=3e-7)

    def slope(f):
        return np.asarray(jax.vmap(lambda a, b: jax.jvp(f, (a, b), (1.0, -0.5))[1])(y, x))

    y64, x64_ = y.astype(np.float64), x.astype(np.float64)
    d = x64_**2 + y64**2
    exact = (x64_ * 1.0 - y64 * -0.5) / d
    scale = (np.abs(x64_) + 0.5 * np.abs(y64)) / d  # the terms', where they cancel
    ok = d > 0
    ours, xla = slope(water.atan2_f32), slope(jnp.arctan2)
    assert np.max(np.abs(ours - exact)[ok] / scale[ok]) <= 4e-7
    assert np.max(np.abs(ours - xla)[ok] / scale[ok]) <= 4e-7  # XLA's own atan2's, to rounding


def test_float32_pieces_are_their_float64_references_to_rounding():
    # The strip pieces in float32 take the vectorised arctangent; their area and moment stay within
    # float32 rounding of the float64 closed forms (relative to the whole disc's).
    from wr_jax.physics import water

    rng = np.random.default_rng(2)
    ends = np.sort(rng.uniform(-0.03, 0.03, (4000, 2)), axis=1)
    r = 0.02
    area, moment = water._piece_integrals(
        jnp.asarray(ends[:, 0], jnp.float32), jnp.asarray(ends[:, 1], jnp.float32), jnp.float32(r)
    )
    ref_area = water._half_area(ends[:, 1], r, np) - water._half_area(ends[:, 0], r, np)
    ref_moment = water._half_moment(ends[:, 1], r, np) - water._half_moment(ends[:, 0], r, np)
    np.testing.assert_allclose(area, ref_area, rtol=0, atol=4e-7 * math.pi * r * r / 2)
    np.testing.assert_allclose(moment, ref_moment, rtol=0, atol=4e-7 * (2 / 3) * r**3)
