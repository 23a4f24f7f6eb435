"""Gait figures from one recorded run: the paper's Fig. 3 for any design, and force vs crank phase.

``foot_path_figure``: each leg's pad-centre path over the last whole crank cycle, relative to
the undisturbed water line (torso frame x, height above the surface), the pad drawn edge-on at
``n_phases`` evenly spaced instants and the water force on it as an arrow, coloured by the pad's
state.  ``force_phase_figure``: lift (F_z) and thrust (F_x) on each pad against that leg's crank
angle over the averaged cycles (after the warm-up).
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import mujoco  # noqa: E402
import numpy as np  # noqa: E402

from wr_jax.engine.traces import Track
from wr_jax.output.scene import PAD_RGBA, STATE_NAMES, pad_states
from wr_jax.physics.model import LEGS


def leg_crank_angle(track: Track) -> np.ndarray:
    """(n, 4) crank angle of each leg (deg, 0-360): the shaft's angle plus the leg's reference
    angle."""
    lay = track.layout
    return np.degrees(track.out.shaft[:, lay.leg_motor] + lay.leg_phi_ref) % 360.0


def _last_cycle(track: Track) -> np.ndarray:
    period = 1.0 / track.cfg.run.frequency
    end = track.time[track.n_finite - 1]
    return np.flatnonzero(
        (track.time > end - period) & (np.arange(len(track.time)) < track.n_finite)
    )


def foot_path_figure(
    track: Track, path: str | Path, n_phases: int = 8, newton_length: float = 0.01
) -> Path:
    """Pad paths, edge-on pads and force arrows (``newton_length`` m per N) over the last cycle."""
    idx = _last_cycle(track)
    picks = idx[np.linspace(0, len(idx) - 1, n_phases, endpoint=False).astype(int)]
    mj, lay, out = track.model, track.layout, track.out
    d = mujoco.MjData(mj)
    radius = float(track.cfg.water.radius)
    fig, axes = plt.subplots(2, 2, figsize=(9, 6.5), sharex=False, sharey=True)
    for k, ax in enumerate(axes.ravel()):
        pos = out.pad_pos[:, k]
        ax.plot(pos[idx, 0] * 1e3, pos[idx, 2] * 1e3, color="0.4", lw=1.0)
        ax.axhline(0.0, color="tab:blue", lw=1.2)
        for i in picks:
            d.qpos[:] = track.qpos[i]
            mujoco.mj_kinematics(mj, d)
            rot = d.site_xmat[lay.pad_site[k]].reshape(3, 3)
            state = pad_states(out.pad_force[i, k][None], rot[:, 2][None], out.pad_vel[i, k][None])[
                0
            ]
            colour = PAD_RGBA[state][:3]
            edge = np.array([pos[i] - radius * rot[:, 1], pos[i] + radius * rot[:, 1]]) * 1e3
            ax.plot(edge[:, 0], edge[:, 2], color=colour, lw=3.0, solid_capstyle="butt")
            f = out.pad_force[i, k]
            if np.linalg.norm(f) > 0:
                ax.annotate(
                    "",
                    xy=(
                        (pos[i, 0] + newton_length * f[0]) * 1e3,
                        (pos[i, 2] + newton_length * f[2]) * 1e3,
                    ),
                    xytext=(pos[i, 0] * 1e3, pos[i, 2] * 1e3),
                    arrowprops=dict(arrowstyle="->", color="k", lw=1.0),
                )
        ax.set_title(LEGS[k].replace("_", " "))
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(alpha=0.3)
    for ax in axes[1]:
        ax.set_xlabel("x, torso frame (mm, forward +)")
    for ax in axes[:, 0]:
        ax.set_ylabel("height above the water line (mm)")
    handles = [
        plt.Line2D([], [], color=PAD_RGBA[s][:3], lw=3, label=STATE_NAMES[s]) for s in STATE_NAMES
    ]
    handles.append(
        plt.Line2D([], [], color="k", lw=1, label=f"water force ({newton_length * 1e3:g} mm per N)")
    )
    fig.legend(handles=handles, loc="lower center", ncol=4, frameon=False)
    fig.suptitle(f"foot path over the last crank cycle: {_title(track)}")
    fig.tight_layout(rect=(0, 0.05, 1, 0.96))
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return Path(path)


def force_phase_figure(track: Track, path: str | Path) -> Path:
    """Lift and thrust on each pad against its crank angle over the averaged cycles."""
    cfg = track.cfg
    start = cfg.sim.warmup_cycles / cfg.run.frequency if cfg.experiment == "fixed" else 0.0
    keep = (track.time >= start) & (np.arange(len(track.time)) < track.n_finite)
    phase = leg_crank_angle(track)[keep]
    force = track.out.pad_force[keep]
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(7.5, 6), sharex=True)
    for k in range(4):
        p = phase[:, k].copy()
        wrap = np.flatnonzero(np.diff(p) < 0) + 1  # a new cycle: break the line there
        for ax, comp in ((top, 2), (bottom, 0)):
            y = np.insert(force[:, k, comp], wrap, np.nan)
            ax.plot(np.insert(p, wrap, np.nan), y, lw=1.0, label=LEGS[k].replace("_", " "))
    top.set_ylabel("lift F_z on the pad (N)")
    bottom.set_ylabel("thrust F_x on the pad (N)")
    bottom.set_xlabel("crank angle of the leg (deg)")
    bottom.set_xlim(0, 360)
    for ax in (top, bottom):
        ax.axhline(0.0, color="0.5", lw=0.8)
        ax.grid(alpha=0.3)
    top.legend(fontsize=8, ncol=2)
    top.set_title(f"water force vs crank angle: {_title(track)}")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return Path(path)


def _title(track: Track) -> str:
    c = track.cfg
    return (
        f"{c.run.frequency:g} Hz, "
        f"{'start ' if c.experiment != 'fixed' else ''}{c.run.height * 1e3:.0f} mm, "
        f"{c.run.footpad} pad, front-rear phase {c.gait.front_rear_phase:g} deg"
    )
