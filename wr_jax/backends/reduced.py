"""Reduced-order model (``model: reduced``): closed-form legs at an ideal crank speed.

A cross-check of the 3-D MJX model's *dynamics*, independent of MJX, the controller and the
loop closures, but not of the water model: it calls the same ``foot_wrench``, which is checked
on its own against hand integrals and quadrature (tests/physics/test_water.py).  Each leg's pad
follows the closed-form four-bar (``kinematics``) with the crank turning at exactly 2 pi f;
its velocity and the pad's angular velocity come from the derivative of the closed form
(``jax.jvp``), and cycle means are quadratures over ``n_samples`` crank angles.  No controller,
no leg inertia, no loop compliance: where the MJX model differs, those are the causes
(docs/validation.md).

Fixed base: every leg sweeps the same closed path, only phases differ, so one leg's force over
a cycle, shifted by each leg's phase (rounded to a whole sample: exact for pace and trot), gives
the four legs' total, its mean and its extrema.  Vertical: a 1-D ODE of the
body on the same instantaneous lift (pads' velocity plus the body's), integrated by
semi-implicit Euler at the config's time step and judged by the same steady-state detector.
"""

from __future__ import annotations

from functools import partial

import jax
import jax.numpy as jnp
import numpy as np

from wr_jax.config import Config, ConfigError
from wr_jax.experiments import common
from wr_jax.experiments import vertical as settle
from wr_jax.physics.kinematics import LinkLengths, leg_pose, pad_axes_torso, to_torso
from wr_jax.physics.model import leg_phases, links_of
from wr_jax.physics.water import foot_wrench, hull_wrench


def _pad_state(phi, links: LinkLengths, x_o: float, h_com: float, mount: float = 0.0):
    """Pad centre (3,), axes (3, 3), d(centre)/d(phi) (3,) and d(theta3)/d(phi) in the torso
    frame."""

    def geom(p):
        pose = leg_pose(p, links)
        return to_torso(pose.foot, x_o, h_com), pose.coupler_angle

    (centre, theta3), (dcentre, dtheta3) = jax.jvp(geom, (phi,), (jnp.ones_like(phi),))
    return centre, pad_axes_torso(theta3, mount), dcentre, dtheta3


def leg_force(phi, omega, height, body_velocity, ratio, cfg_tuple, n_strips):
    """Water force (3,) on one pad at crank angle phi, crank speed omega (rad/s), COM height (m)."""
    links, x_o, h_com, *_, mount = cfg_tuple
    kinematics = _pad_state(phi, links, x_o, h_com, mount)
    return _wrench_at(*kinematics, omega, height, body_velocity, ratio, cfg_tuple, n_strips)


def _cfg_tuple(cfg: Config):
    r, w = cfg.robot, cfg.water
    if r.pairs_unlike:  # one leg's series stands for all four: the pairs must be alike
        raise ConfigError(r.pairs_unlike)
    return (
        links_of(cfg),
        r.links.l7 - r.l_com,
        r.h_com,
        w.radius,
        w.drag_coefficient,
        w.density,
        w.gravity,
        float(w.hydrostatic == "stroke"),
        float(w.compliant_shape == "band"),
        float(np.radians(r.pad_angle)),
    )


def _wrench_at(
    centre, rot, dcentre, dtheta3, omega, height, body_velocity, ratio, cfg_tuple, n_strips
):
    """Water force (3,) on a pad with precomputed kinematics (per unit crank speed)."""
    _, _, _, radius, cd, rho, g, stroke, band, _ = cfg_tuple
    up = jnp.array([0.0, 0.0, 1.0])
    f, _ = foot_wrench(
        centre + up * height,
        rot,
        dcentre * omega + up * body_velocity,
        jnp.array([0.0, 1.0, 0.0]) * dtheta3 * omega,
        radius=radius,
        drag_coefficient=cd,
        density=rho,
        gravity=g,
        pullout_radius_ratio=ratio,
        n_strips=n_strips,
        hydrostatic_stroke=stroke,
        compliant_band=band,
    )
    return f


@partial(jax.jit, static_argnames=("n_samples", "n_strips", "cfg_key", "shifts", "batch"))
def _fixed(frequency, height, ratio, direction, cfg_key, shifts, n_samples, n_strips, batch):
    cfg_tuple = cfg_key
    links, x_o, h_com = cfg_tuple[:3]
    phi = direction * jnp.arange(n_samples) * (2 * jnp.pi / n_samples)
    # The leg's path is the same for every point: its kinematics are computed once.
    kin = jax.vmap(lambda a: _pad_state(a, links, x_o, h_com, cfg_tuple[9]))(phi)

    def one(x):
        f, h, q = x
        omega = direction * 2 * jnp.pi * f
        series = jax.vmap(lambda *k: _wrench_at(*k, omega, h, 0.0, q, cfg_tuple, n_strips))(*kin)
        # The other legs are the same series shifted by their phases.
        total = sum(jnp.roll(series, -s, axis=0) for s in shifts)  # (n_samples, 3), four legs
        return total[:, 2].mean(), total[:, 0].mean(), total[:, 2].max(), total[:, 2].min()

    return jax.lax.map(one, (frequency, height, ratio), batch_size=batch)


# The drag part of the shared path is computed at this frequency and scaled by (f / F_REF)^2.
F_REF = 10.0


@partial(jax.jit, static_argnames=("n_samples", "n_strips", "cfg_key", "shifts"))
def _fixed_shared(scale, pair, height, ratio, direction, cfg_key, shifts, n_samples, n_strips):
    """The fixed base over a grid: one pair of series per (height, ratio), every frequency from
    them.

    At an ideal crank speed every velocity is the crank speed times a function of the angle, so a
    pad's pressure is f^2 (drag) + 2 g d (hydrostatic), and where it acts (the wet pieces, the
    sign of v_n that folds the compliant pad or opens the cavity) does not depend on f.  The
    four legs' series at F_REF with and without gravity give both parts exactly.
    """
    links, x_o, h_com = cfg_key[:3]
    dry = cfg_key[:6] + (0.0,) + cfg_key[7:]  # gravity 0: the drag part alone
    phi = direction * jnp.arange(n_samples) * (2 * jnp.pi / n_samples)
    kin = jax.vmap(lambda a: _pad_state(a, links, x_o, h_com, cfg_key[9]))(phi)
    omega = direction * 2 * jnp.pi * F_REF

    def four_legs(h, q, key):
        series = jax.vmap(lambda *k: _wrench_at(*k, omega, h, 0.0, q, key, n_strips))(*kin)
        return sum(jnp.roll(series, -s, axis=0) for s in shifts)  # (n_samples, 3)

    drag = jax.vmap(lambda h, q: four_legs(h, q, dry))(height, ratio)
    hydro = jax.vmap(lambda h, q: four_legs(h, q, cfg_key))(height, ratio) - drag
    d_mean, h_mean = drag.mean(axis=1), hydro.mean(axis=1)  # (pairs, 3)
    lift = scale * d_mean[pair, 2] + h_mean[pair, 2]
    thrust = scale * d_mean[pair, 0] + h_mean[pair, 0]
    series = scale[:, None] * drag[pair, :, 2] + hydro[pair, :, 2]  # (points, n_samples)
    return lift, thrust, series.max(axis=1), series.min(axis=1)


def fixed_base(
    cfg: Config, frequency, height, footpad, n_samples: int = 128, shared: bool | None = None
) -> dict[str, np.ndarray]:
    """Cycle-mean lift and thrust (N) and lift extrema of the four legs, vectorised over points.

    ``shared`` (default: when the points hold at most half as many distinct (height, footpad)
    pairs, as a grid over frequency does) computes each pair's series once for every frequency
    (``_fixed_shared``); otherwise every point computes its own (``_fixed``).  Both give the same
    numbers up to float32 rounding (tests/paper/test_report.py).
    """
    frequency, height, footpad = np.broadcast_arrays(
        np.asarray(frequency, float), np.asarray(height, float), np.asarray(footpad)
    )
    ratio = cfg.water.pullout_ratio(footpad)
    # Leg phases as whole sample shifts (exact for pace and trot with an even n_samples).
    shifts = tuple(
        int(s)
        for s in np.round(leg_phases(cfg.gait) / (2 * np.pi) * n_samples).astype(int) % n_samples
    )
    pairs, pair = np.unique(
        np.stack([height.ravel(), ratio.ravel()], axis=-1), axis=0, return_inverse=True
    )
    if shared is None:
        shared = 2 * len(pairs) <= frequency.size
    if shared:
        scale = (frequency.ravel() / F_REF) ** 2
        lift, thrust, lmax, lmin = _fixed_shared(
            jnp.asarray(scale, jnp.float32),
            jnp.asarray(pair.reshape(-1)),
            jnp.asarray(pairs[:, 0], jnp.float32),
            jnp.asarray(pairs[:, 1], jnp.float32),
            float(cfg.gait.crank_direction),
            _cfg_tuple(cfg),
            shifts,
            n_samples,
            cfg.water.n_strips,
        )
    else:
        lift, thrust, lmax, lmin = _fixed(
            jnp.asarray(frequency.ravel(), jnp.float32),
            jnp.asarray(height.ravel()),
            jnp.asarray(ratio.ravel()),
            float(cfg.gait.crank_direction),
            _cfg_tuple(cfg),
            shifts,
            n_samples,
            cfg.water.n_strips,
            min(1024, frequency.size),
        )
    shape = frequency.shape
    return {
        k: np.asarray(v).reshape(shape)
        for k, v in (("lift", lift), ("thrust", thrust), ("lift_max", lmax), ("lift_min", lmin))
    }


def _hull(cfg: Config):
    """The hull's settings (hashable: a static argument): a level box in heave."""
    r, h = cfg.robot, cfg.robot.hull
    return (r.length, r.width, h.depth, h.height, h.drag_coefficient, tuple(h.cells))


@partial(jax.jit, static_argnames=("n_steps", "n_strips", "cfg_key", "detector", "hull"))
def _vertical(
    frequency,
    height0,
    velocity0,
    ratio,
    phases,
    direction,
    mass,
    dt,
    detector,
    cfg_key,
    n_steps,
    n_strips,
    hull,
):
    cfg_tuple = cfg_key
    rho, g = cfg_tuple[5], cfg_tuple[6]
    tol, n_stable, reach = detector
    length, width, depth, box, cd, cells = hull

    def one(f, h0, v0, q):
        omega = direction * 2 * jnp.pi * f

        def body(carry, k):
            h, v, acc = carry
            t = k * dt
            angles = phases + omega * t
            fz = jax.vmap(lambda a: leg_force(a, omega, h, v, q, cfg_tuple, n_strips))(angles)[
                :, 2
            ].sum()
            w = hull_wrench(
                jnp.stack([0.0, 0.0, h]),
                jnp.eye(3),
                jnp.stack([0.0, 0.0, v]),
                jnp.zeros(3),
                length=length,
                width=width,
                depth=depth,
                height=box,
                drag_coefficient=cd,
                density=rho,
                gravity=g,
                cells=cells,
            )
            acc = settle.observe(
                acc,
                h,
                t,
                f,
                tol,
                n_stable,
                reach,
                common.afloat(w.volume, rho, mass),
                w.clearance < 0.0,
            )
            v = v + dt * ((fz + w.force[2]) / mass - g)
            return (h + dt * v, v, acc), None

        (_, _, acc), _ = jax.lax.scan(
            body, (h0, v0, settle.init(jnp.float32)), jnp.arange(n_steps, dtype=jnp.float32)
        )
        return settle.classify(acc), jnp.where(acc.settled, acc.last_mean, jnp.nan)

    return jax.vmap(one)(frequency, height0, velocity0, ratio)


def vertical(cfg: Config, frequency, height, footpad, velocity=0.0) -> dict[str, np.ndarray]:
    """1-D body on a vertical slide: outcome and steady height (m) per point (no early stop)."""
    from wr_jax.physics.model import reach

    frequency, height, velocity, footpad = np.broadcast_arrays(
        *(np.asarray(x, float) for x in (frequency, height, velocity)), np.asarray(footpad)
    )
    ratio = cfg.water.pullout_ratio(footpad)
    v = cfg.vertical
    n_steps = int(np.ceil(v.max_time / cfg.sim.timestep))
    outcome, steady = _vertical(
        jnp.asarray(frequency.ravel(), jnp.float32),
        jnp.asarray(height.ravel(), jnp.float32),
        jnp.asarray(velocity.ravel(), jnp.float32),
        jnp.asarray(ratio.ravel(), jnp.float32),
        jnp.asarray(leg_phases(cfg.gait), jnp.float32),
        float(cfg.gait.crank_direction),
        float(cfg.robot.mass + cfg.robot.tail.mass),
        float(cfg.sim.timestep),
        (v.settle_tolerance, v.settle_cycles, reach(cfg)),
        _cfg_tuple(cfg),
        n_steps,
        cfg.water.n_strips,
        _hull(cfg),
    )
    return {
        "outcome": np.asarray(outcome).reshape(frequency.shape),
        "steady_height": np.asarray(steady).reshape(frequency.shape),
    }


def run_grid(cfg: Config, design) -> dict[str, np.ndarray]:
    """Flat per-point results (design order) of ``model: reduced`` over the run axes of the
    sweep."""
    from wr_jax.config.grid import as_design

    design = as_design(design)
    ax, idx = design.axes, design.index
    allowed = {"run.frequency", "run.height", "run.footpad", "run.velocity"}
    other = [a.name for a in ax if a.key not in allowed]
    if other:
        raise ConfigError(
            f"model: reduced sweeps only frequency, height, footpad, velocity (got {other})"
        )
    if cfg.experiment not in ("fixed", "vertical"):
        raise ConfigError(
            f"model: reduced has no experiment {cfg.experiment!r} (allowed: fixed, vertical)"
        )
    cols = {a.key: np.asarray(a.values, dtype=object)[idx[:, i]] for i, a in enumerate(ax)}

    def col(key, default):
        return cols[key] if key in cols else np.full(len(idx), default, dtype=object)

    f = col("run.frequency", cfg.run.frequency).astype(float)
    h = col("run.height", cfg.run.height).astype(float)
    pad = col("run.footpad", cfg.run.footpad).astype(str)
    if cfg.experiment == "fixed":
        out = fixed_base(cfg, f, h, pad)
        out["valid"] = np.isfinite(out["lift"])
    else:
        out = vertical(cfg, f, h, pad, col("run.velocity", cfg.run.velocity).astype(float))
        out["valid"] = out["outcome"] != settle.DIVERGED
    return out
