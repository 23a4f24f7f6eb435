"""Configuration: YAML in, a validated and frozen :class:`Config` out (SI units throughout).

Every physical number of the model lives here with its default from the paper (Table I) or
the lab's modelling brief (docs/model.md gives each with its reason), so any of them can be
changed, or swept, by dotted key
(``robot.inertia.roll``, ``sim.timestep`` ...).  YAML is only ever input: it is validated at
this boundary and nothing downstream reads raw dictionaries.
"""

from __future__ import annotations

import difflib
import math
import re
from importlib import resources
from pathlib import Path
from typing import Any, Literal, get_origin

import numpy as np
import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator
from pydantic.json_schema import JsonDict

from wr_jax import experiments

Positive = Field(gt=0)
# Settings that choose how a run executes, not what it simulates: never a sweep axis.
NOT_SWEPT: JsonDict = {"sweepable": False}


class _Loader(yaml.SafeLoader):
    """PyYAML's safe loader reading ``1e-5`` as a number, as YAML 1.2 does (1.1 needs ``1.0e-5``: a
    sweep of inertias written ``1e-5`` would otherwise be strings)."""


_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(
        r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
                   |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
                   |\.[0-9_]+(?:[eE][-+]?[0-9]+)?
                   |[-+]?\.(?:inf|Inf|INF)
                   |\.(?:nan|NaN|NAN))$""",
        re.X,
    ),
    list("-+0123456789."),
)


def read_yaml(text: str):
    """What a config file or a command-line value says (YAML; ``1e-5`` is a number)."""
    return yaml.load(text, Loader=_Loader)


class _Frozen(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class Links(_Frozen):
    """Four-bar link lengths (m), paper Table I; l6 is unused by the geometry (see docs)."""

    l1: float = Field(0.0615, gt=0, description="ground link, crank axis to rocker pivot")
    l2: float = Field(0.0218, gt=0, description="crank")
    l3: float = Field(0.0748, gt=0, description="coupler, crank pin to rocker pin")
    l4: float = Field(0.0468, gt=0, description="rocker")
    l5: float = Field(0.0624, gt=0, description="coupler extension, crank pin to pad centre")
    l6: float = Field(0.05375, gt=0, description="Table I; used as the default leg_width")
    l7: float = Field(0.17325, gt=0, description="distance between front and rear crank axes")

    @model_validator(mode="after")
    def _grashof_crank_rocker(self):
        # The crank must turn fully: shortest + longest <= sum of the other two, crank shortest.
        s = sorted([self.l1, self.l2, self.l3, self.l4])
        if not (self.l2 == s[0] and s[0] + s[3] <= s[1] + s[2]):
            raise ValueError(
                f"links l1..l4 = {self.l1}, {self.l2}, {self.l3}, {self.l4} m are not a Grashof "
                "crank-rocker (l2 shortest and shortest + longest <= sum of the other two)"
            )
        return self


TABLE_ROLL_INERTIA = 3.99e-5


class Inertia(_Frozen):
    """Torso principal moments of inertia (kg m^2) about its COM, paper Table I."""

    roll: float = Field(
        3.99e-5, gt=0, description="whole robot's roll moment (kg m^2) about the torso's x axis"
    )
    pitch: float = Field(5.31e-4, gt=0, description="whole robot's pitch moment (kg m^2)")
    yaw: float = Field(5.32e-4, gt=0, description="whole robot's yaw moment (kg m^2)")
    roll_ballast: bool = Field(
        True,
        description="roll inertia above Table I's is lateral ballast, which adds the same amount "
        "to yaw "
        "(I_xx and I_zz both hold the sum of m y^2)",
    )

    @property
    def effective_yaw(self) -> float:
        extra = max(0.0, self.roll - TABLE_ROLL_INERTIA) if self.roll_ballast else 0.0
        return self.yaw + extra

    @model_validator(mode="after")
    def _triangle(self):
        a, b, c = self.roll, self.pitch, self.effective_yaw
        if a + b < c or b + c < a or a + c < b:
            raise ValueError(
                f"roll, pitch, yaw (effective) = {a:g}, {b:g}, {c:g} kg m^2 break the triangle "
                "inequality "
                "of a rigid body's principal moments; set roll_ballast: true or raise the others"
            )
        return self


class LinkMass(_Frozen):
    """Masses (kg) of the moving parts; the paper gives none; ~1-2 g each (docs/model.md)."""

    crank: float = Field(0.001, gt=0, description="one crank shaft with its two arms")
    coupler: float = Field(0.0015, gt=0, description="one coupler with its extension")
    rocker: float = Field(0.001, gt=0, description="one rocker")
    pad: float = Field(0.0005, gt=0, description="one footpad, at the pad centre")


class Tail(_Frozen):
    """A passive tail (issue 16): a massless rod from the torso's rear end, rigid or on a sprung
    hinge; a mass and a plate at its tip."""

    length: float = Field(
        0.0, ge=0, le=1.0, description="rod length behind the torso's rear end (m); 0: no tail"
    )
    mass: float = Field(
        0.0, ge=0, le=1.0, description="point mass at the tip (kg), added to robot.mass"
    )
    drop: float = Field(
        0.0, ge=-0.2, le=0.2, description="tip below the COM's height (m); negative: above"
    )
    radius: float = Field(
        0.004, gt=0, description="the tip mass's sphere radius (m; its own inertia)"
    )
    plate_radius: float = Field(
        0.0,
        ge=0,
        le=0.1,
        description="a horizontal drag plate at the tip (m; 0: none); "
        "the water acts on it like on a rigid pad whose stroke face looks down",
    )
    stiffness: float | None = Field(
        None,
        gt=0,
        le=100.0,
        description="a torsion spring at the tail's root about "
        "the pitch axis (N m/rad), preloaded to hold the rigid pose in still air; null: "
        "rigid tail",
    )
    damping: float = Field(
        0.0,
        ge=0,
        le=10.0,
        description="the root hinge's viscous damping (N m s/rad); a rigid "
        "tail (stiffness null) has no hinge to damp, so a sweep may mix both",
    )

    @model_validator(mode="after")
    def _plate_needs_a_tail(self):
        if self.plate_radius > 0 and self.length == 0:
            raise ValueError(
                f"plate_radius = {self.plate_radius} needs a tail: set robot.tail.length > 0 "
                "(or plate_radius 0)"
            )
        if self.stiffness is not None and (self.length == 0 or self.mass == 0):
            raise ValueError(
                f"stiffness = {self.stiffness}: a sprung tail needs a length and a tip mass (a "
                "hinged "
                f"massless rod has no dynamics); got length {self.length}, mass {self.mass}"
            )
        return self


class Rear(_Frozen):
    """The rear pair's own geometry (issue 16), to tune the pitch: null = the front pair's value."""

    h_com: float | None = Field(
        None, description="rear crank axis below the COM (m); null: robot.h_com"
    )
    pad_angle: float | None = Field(
        None,
        ge=-45.0,
        le=45.0,
        description="the rear pads' mounting angle (deg); null: robot.pad_angle",
    )


class Hull(_Frozen):
    """The torso's underside (issue 34): a box of the body's length and width that meets the water
    (docs/model.md, "The body and the water").  Free-body experiments only; the fixed base's
    torso is held, and its lift is the legs'."""

    depth: float = Field(
        0.015,
        gt=0,
        le=0.2,
        description="underside below the COM (m): the crank axes "
        "(robot.h_com, 11 mm) and the motors are inside the body; 4 mm more for the axles' bearing "
        "housings and the frame's floor below them (our assumption: the paper gives no underside)",
    )
    height: float = Field(
        0.025,
        gt=0,
        le=0.5,
        description="the box's height from its underside (m): its top is "
        "height - depth above the COM; bounds the immersed column",
    )
    drag_coefficient: float = Field(
        0.703,
        gt=0,
        description="C_D of the underside's slap and stroke, in the pads' "
        "form C_D rho A v_n |v_n| / 2 (Glasheen & McMahon 1996's disc coefficient)",
    )
    cells: tuple[int, int] = Field(
        (16, 4),
        description="cells along the length and across the width of the "
        "underside (midpoint quadrature of depth and velocity)",
        json_schema_extra=NOT_SWEPT,
    )

    @field_validator("cells")
    @classmethod
    def _cells(cls, v):
        if v[0] < 1 or v[1] < 1 or v[0] * v[1] > 4096:
            raise ValueError(
                f"cells {list(v)} must be two positive integers with a product of at most 4096"
            )
        return v


class Robot(_Frozen):
    mass: float = Field(0.06163, gt=0, description="total mass (kg); the torso gets the rest")
    inertia: Inertia = Inertia()
    links: Links = Links()
    link_mass: LinkMass = LinkMass()
    length: float = Field(
        0.30, gt=0, description="body length (m): the torso's outline and its hull"
    )
    width: float = Field(
        0.0632, gt=0, description="body width (m): the torso's outline and its hull"
    )
    l_com: float = Field(0.129, description="COM ahead of the rear crank axis (m)")
    h_com: float = Field(
        0.011, description="crank axes below the COM (m); the rear's may differ (robot.rear)"
    )
    pad_angle: float = Field(
        0.0,
        ge=-45.0,
        le=45.0,
        description="the pad's mounting angle on the coupler (deg), "
        "about the hinge axis in the coupler angle's sense; 0: the paper's pad, normal as "
        "Fig. 3 draws it; the rear pads' may differ (robot.rear)",
    )
    rear: Rear = Rear()
    leg_width: float = Field(
        0.05375, gt=0, description="W_a: lateral distance between leg planes (m)"
    )
    crank_armature: float = Field(
        1e-7,
        ge=0,
        description="reflected rotor inertia on each crank (kg m^2); keeps M well conditioned",
    )
    tail: Tail = Tail()
    hull: Hull = Hull()

    @model_validator(mode="after")
    def _mass_budget(self):
        lm = self.link_mass
        legs = 2 * lm.crank + 4 * (lm.coupler + lm.rocker + lm.pad)
        if legs >= self.mass:
            raise ValueError(
                f"robot.mass = {self.mass} kg is not more than the leg parts' {legs:.5g} kg"
            )
        return self

    @property
    def crank_heights(self) -> tuple[float, float]:
        """(front, rear) crank axis below the COM (m)."""
        return self.h_com, self.h_com if self.rear.h_com is None else self.rear.h_com

    @property
    def pad_angles(self) -> tuple[float, float]:
        """(front, rear) pad mounting angle (deg)."""
        return (
            self.pad_angle,
            self.pad_angle if self.rear.pad_angle is None else self.rear.pad_angle,
        )

    @property
    def pairs_unlike(self) -> str:
        """Why the rear pair differs from the front ('' when alike): what ``model: reduced``
        refuses."""
        if (
            self.crank_heights[0] == self.crank_heights[1]
            and self.pad_angles[0] == self.pad_angles[1]
        ):
            return ""
        return (
            "model: reduced needs the rear pair like the front (robot.rear = "
            f"{self.rear.model_dump()}; "
            "allowed: null or the front's robot.h_com / robot.pad_angle; or model: full)"
        )

    @property
    def torso_mass(self) -> float:
        lm = self.link_mass
        return self.mass - 2 * lm.crank - 4 * (lm.coupler + lm.rocker + lm.pad)


GAITS = {"pace": 0.0, "trot": 180.0}


class Gait(_Frozen):
    """Crank phases (degrees).  Left and right cranks of one motor share a shaft."""

    crank_direction: Literal[1, -1] = Field(
        1, description="+1: crank pin moves forward at the top (lift and thrust); -1: reversed"
    )
    left_right_phase: float = Field(180.0, description="right crank arm ahead of the left (deg)")
    front_rear_phase: float = Field(
        0.0,
        description="rear shaft ahead of the front (deg), or 'pace' (0: same side together) / "
        "'trot' (180)",
    )
    initial_crank_angle: float = Field(0.0, description="front-left crank angle at t = 0 (deg)")

    @field_validator("front_rear_phase", mode="before")
    @classmethod
    def _named_gait(cls, v):
        if isinstance(v, str):
            if v not in GAITS:
                raise ValueError(
                    f"unknown gait {v!r} (allowed: {', '.join(GAITS)} or a phase in degrees)"
                )
            return GAITS[v]
        return v


class Water(_Frozen):
    """Water wrench parameters (paper eq. 10-13) and the named footpads."""

    radius: float = Field(0.02, gt=0, description="pad radius r (m)")
    drag_coefficient: float = Field(0.703, gt=0, description="C_D*")
    density: float = Field(1000.0, gt=0, description="rho (kg/m^3)")
    gravity: float = Field(9.81, gt=0, description="g (m/s^2), also the model's gravity")
    n_strips: int = Field(16, ge=1, le=4096, description="strips across the pad")
    # Defaults by evidence (docs/model.md, "Readings of the paper"): with "stroke" the rigid lift
    # has an interior optimum at every frequency and a lower, unstable equilibrium (Fig. 4, §V-B);
    # "band" is the text's 69% smaller folded pad and gives the paper's +20% at 70 mm.
    hydrostatic: Literal["always", "stroke"] = Field(
        "stroke",
        description="where the hydrostatic term 2 g d acts: on every wet strip, or only while the "
        "face "
        "moves into the water (an air cavity open above it, paper §IV-B)",
    )
    compliant_shape: Literal["disc", "band"] = Field(
        "band",
        description="the folded compliant pad while pulling out: a concentric disc of radius q r, "
        "or the "
        "central band |y| <= q r at full chord (q = the footpad's pull-out ratio)",
    )
    cavity: Literal["open", "lifetime"] = Field(
        "open",
        description="the air cavity over a pad: open (the paper's model: it never closes while the "
        "pad "
        "is in the water) or lifetime (it seals water.seal_coefficient sqrt(r/g) after the pad "
        "entered: a pad "
        "still in the water then has water above its face and loses the hydrostatic term, and a "
        "pad re-entering "
        "its own cavity before it seals meets air; wr_jax.physics.water.cavity_step)",
    )
    seal_coefficient: float = Field(
        2.285,
        gt=0,
        le=100,
        description="the cavity's seal time over sqrt(r/g) (Glasheen & McMahon 1996, disc "
        "entry at low Froude number)",
    )
    footpads: dict[str, float] = Field(
        default_factory=lambda: {"rigid": 1.0, "compliant": 0.25},
        description="name -> pull-out radius ratio in (0, 1]",
    )

    def pullout_ratio(self, footpads) -> np.ndarray:
        """Pull-out radius ratio of each footpad name in ``footpads`` (any shape)."""
        names, inverse = np.unique(np.asarray(footpads, dtype=str), return_inverse=True)
        return np.array([self.footpads[str(n)] for n in names], float)[inverse].reshape(
            np.shape(footpads)
        )

    @field_validator("footpads")
    @classmethod
    def _ratios(cls, v: dict[str, float]):
        if not v:
            raise ValueError("at least one footpad is needed")
        for name, ratio in v.items():
            if not (0.0 < ratio <= 1.0) or not math.isfinite(ratio):
                raise ValueError(
                    f"footpad {name!r}: pull-out radius ratio {ratio} is not in (0, 1]"
                )
        return v


class Control(_Frozen):
    natural_frequency: float = Field(
        150.0, gt=0, description="omega_n (rad/s) of the critically damped crank error dynamics"
    )
    feedforward: bool = Field(True, description="add the inverse-dynamics feedforward torque")


class Sim(_Frozen):
    timestep: float = Field(5e-4, gt=0, le=0.01, description="s")
    # No RK4: its inner stages would run without the water wrench and loop correction of each stage.
    integrator: Literal["euler", "implicitfast"] = Field("euler", description="MuJoCo integrator")
    solver: Literal["newton", "cg"] = Field("newton", description="MuJoCo constraint solver")
    # Newton converges in one iteration without contacts; 1/2 measured 1.3x faster than 2/4 with
    # lift equal to 5e-7 (benchmarks/README.md).
    iterations: int = Field(1, ge=1, le=1000, description="solver iterations per step")
    ls_iterations: int = Field(
        2, ge=1, le=1000, description="line-search iterations per solver iteration"
    )
    solref: tuple[float, float] = Field(
        (0.002, 1.0), description="loop closures: timeconst (s), dampratio"
    )
    solimp: tuple[float, float, float] = Field(
        (0.99, 0.999, 0.001), description="loop closures: impedance dmin, dmax, width (m)"
    )
    exact_loops: bool = Field(
        True, description="add the -Jdot qdot term MJX's connect rows lack (see rollout)"
    )
    precision: Literal["float32", "float64"] = Field("float32", json_schema_extra=NOT_SWEPT)
    # On NVIDIA GPUs XLA's default float32 matrix product is TF32 (10-bit mantissa): at a 2 ms step
    # (configs/million.yaml) 999 997 of 10^6 runs went non-finite on an H100, all finite at highest,
    # which cost 1.7% of the speed there (benchmarks/README.md).  A CPU computes float32 in full
    # either way.
    matmul_precision: Literal["highest", "default"] = Field(
        "highest",
        description="float32 matrix products: highest (full float32) or default (the device's: "
        "TF32 "
        "on NVIDIA GPUs); no effect on a CPU",
        json_schema_extra=NOT_SWEPT,
    )
    # Each iteration of the batch program's loop asks the device whether any point is still going
    # (on a GPU a device-to-host copy and a sync per iteration); unrolled, it asks every k steps.
    unroll: int = Field(
        1,
        ge=1,
        le=64,
        description="time steps per iteration of the batch program's loop (the "
        "same steps, each point stopping at its own; fewer loop tests on a GPU)",
        json_schema_extra=NOT_SWEPT,
    )
    water_kernel: Literal["xla", "pallas"] = Field(
        "xla",
        description="the pads' water wrench: xla (XLA's fusion of water.foot_wrench) or pallas "
        "(one Pallas "
        "kernel over every pad of the batch, wr_jax.physics.water_kernel; on a CPU in interpret "
        "mode: for checks)",
        json_schema_extra=NOT_SWEPT,
    )
    warmup_cycles: float = Field(1.0, ge=0, description="crank cycles discarded before averaging")
    average_cycles: int = Field(3, ge=1, description="whole crank cycles averaged over")
    chunk_size: int | Literal["auto"] = Field(
        "auto",
        description="simulations per saved chunk, rounded up to whole calls (a block a device)",
        json_schema_extra=NOT_SWEPT,
    )
    # A point's numbers must not depend on which others share its batch: the compiled program has
    # one width on every run (a chunk is run as blocks of it), so every point runs the same
    # machine code (wr_jax.engine.chunking.call_width).
    block: int | Literal["auto"] = Field(
        "auto",
        description="simulations per device in one call of the compiled program, the same for "
        "every chunk (a remainder padded), so a point's numbers do not depend on its chunk; auto: "
        "64 on a CPU, 32768 on a GPU, 8192 on a TPU, less where sim.memory_budget_mb cannot hold "
        "a call (wr_jax.engine.chunking.call_width)",
        json_schema_extra=NOT_SWEPT,
    )
    compile_cache: str = Field(
        "auto",
        description="where compiled (JAX's persistent cache) and exported programs are "
        "kept: auto (WR_JAX_CACHE_DIR, else ~/.cache/wr_jax/jax), off, or a directory "
        "(wr_jax.engine.compile_cache)",
        json_schema_extra=NOT_SWEPT,
    )
    optimize_for: Literal["auto", "run", "compile"] = Field(
        "auto",
        description="what XLA optimises a batch program for: run (fully: the fastest simulation), "
        "compile (optimisation level 0: up to ~35% shorter compile, ~2.4x slower simulation on a "
        "CPU), or auto "
        "(compile for a group of at most 20 000 env-steps on a CPU when sim.chunk_size is auto, "
        "else run; "
        "wr_jax.engine.groups.optimization)",
        json_schema_extra=NOT_SWEPT,
    )
    memory_budget_mb: float | Literal["auto"] = Field(
        "auto",
        description="device memory one call's simulations may use (MB); auto: half the "
        "accelerator's memory, or a quarter of the host's RAM on a CPU "
        "(wr_jax.engine.chunking.memory_budget)",
        json_schema_extra=NOT_SWEPT,
    )
    host_memory_mb: float | Literal["auto"] = Field(
        "auto",
        description="host memory a sweep's points may hold (MB): the design's index, the engine's "
        "per-point "
        "bookkeeping and the gathered results; a larger sweep is refused before anything per point "
        "is made; auto: "
        "half the host's available memory (wr_jax.config.grid.host_budget)",
        json_schema_extra=NOT_SWEPT,
    )
    chunk_seconds: float | Literal["off"] = Field(
        30.0,
        description="with chunk_size auto, a chunk is cut to about this many seconds of simulation "
        "(at the "
        "rate last measured on this machine), so an interrupted run loses at most that; off: the "
        "platform's size "
        "alone (wr_jax.engine.chunking.chunk_len)",
        json_schema_extra=NOT_SWEPT,
    )

    @field_validator("compile_cache", mode="before")
    @classmethod
    def _cache_off(cls, v):
        # YAML reads a bare `off` (`--set sim.compile_cache=off`, `compile_cache: off`) as false.
        return "off" if v is False else v

    @field_validator("solref")
    @classmethod
    def _solref(cls, v):
        if v[0] <= 0 or v[1] <= 0:
            raise ValueError(
                f"solref {list(v)} must be two positive numbers (timeconst s, dampratio)"
            )
        return v

    @field_validator("solimp")
    @classmethod
    def _solimp(cls, v):
        if not (0 < v[0] < 1 and 0 < v[1] < 1 and v[2] > 0):
            raise ValueError(f"solimp {list(v)} needs 0 < dmin, dmax < 1 and width > 0")
        return v

    @field_validator("chunk_size", "block")
    @classmethod
    def _chunk(cls, v, info):
        if v != "auto" and v < 1:
            raise ValueError(f"{info.field_name} {v} must be a positive integer or 'auto'")
        return v

    @field_validator("chunk_seconds", mode="before")
    @classmethod
    def _seconds_off(cls, v):
        return "off" if v is False else v  # YAML reads a bare `off` as false

    @field_validator("host_memory_mb", "chunk_seconds")
    @classmethod
    def _positive_or_word(cls, v, info):
        if not isinstance(v, str) and not (math.isfinite(v) and v > 0):
            word = "auto" if info.field_name == "host_memory_mb" else "off"
            raise ValueError(f"{info.field_name} {v} must be a positive number or {word!r}")
        return v

    @field_validator("memory_budget_mb")
    @classmethod
    def _budget(cls, v):
        if v != "auto" and not (math.isfinite(v) and v > 0):
            raise ValueError(f"memory_budget_mb {v} must be a positive number of MB or 'auto'")
        return v


class Limits(_Frozen):
    """Bounds past which a run is flagged invalid (its values become NaN)."""

    max_loop_gap: float = Field(2e-3, gt=0, description="largest loop-closure gap allowed (m)")
    max_tracking_error: float = Field(
        0.1, gt=0, description="largest RMS relative crank-speed error"
    )


class Run(_Frozen):
    """The single operating point used for every axis that is not swept."""

    frequency: float = Field(7.0, gt=0, le=100, description="crank frequency (Hz)")
    height: float = Field(
        0.05,
        gt=0,
        le=1.0,
        description="COM height above the free surface (m); the initial one if the body moves",
    )
    velocity: float = Field(
        0.0, ge=-10, le=10, description="initial vertical COM velocity (m/s), free body only"
    )
    roll: float = Field(
        0.0, ge=-90, le=90, description="initial roll angle (deg), roll experiment only"
    )
    pitch: float = Field(
        0.0,
        ge=-60,
        le=60,
        description="pitch angle, nose up (deg): initial for pitch and free, the weld's for fixed",
    )
    speed: float = Field(
        0.0, ge=-10, le=10, description="initial forward speed (m/s), free experiment only"
    )
    footpad: str = Field("rigid", description="a name of water.footpads")


class Roll(_Frozen):
    """Roll analysis (paper §VI): the eq. 14-15 pendulum and the 3-D roll simulation."""

    theta_max: float = Field(30.0, gt=0, lt=90, description="pendulum release angle (deg)")
    l0: float = Field(0.04672, gt=0, description="largest foot penetration depth (m)")
    f_max_source: Literal["total", "side", "leg"] = Field(
        "total",
        description="f_max from the total lift of four legs, from one side's two legs or from one "
        "leg",
    )
    pivot_height: float = Field(
        0.05, gt=0, le=1.0, description="fixed-base height at which f_max is taken (m)"
    )
    inertia_range: tuple[float, float] = Field(
        (1e-5, 1e-2), description="inertia axis of the Fig. 9 curves"
    )
    max_time: float = Field(3.0, gt=0, le=60, description="simulated time of a 3-D roll run (s)")
    transient: float = Field(1.0, ge=0, description="time discarded before roll statistics (s)")
    capsize_angle: float = Field(
        60.0, gt=0, le=180, description="|roll| past which the robot has capsized (deg)"
    )
    trajectories: list[dict[str, Any]] = Field(
        default_factory=list, description="points (any swept keys) whose roll vs time is saved"
    )

    @field_validator("inertia_range")
    @classmethod
    def _range(cls, v):
        if not (0 < v[0] < v[1]):
            raise ValueError(
                f"inertia_range {list(v)} must be two increasing positive inertias (kg m^2)"
            )
        return v


class Pitch(_Frozen):
    """Pitch and free running (issue 16): torso free in heave and pitch (and surge, experiment
    free)."""

    max_time: float = Field(3.0, gt=0, le=60, description="simulated time of a run (s)")
    transient: float = Field(1.0, ge=0, description="time discarded before pitch statistics (s)")
    limit_angle: float = Field(
        45.0, gt=0, lt=90, description="|pitch| past which the robot has pitched over (deg)"
    )
    trajectories: list[dict[str, Any]] = Field(
        default_factory=list, description="points (any swept keys) whose pitch vs time is saved"
    )


class Vertical(_Frozen):
    """Boundary condition II: the steady-state detector and the run's end (paper §V-B)."""

    max_time: float = Field(4.0, gt=0, le=60, description="longest simulated time (s)")
    settle_tolerance: float = Field(
        0.5e-3,
        gt=0,
        description="largest change of the cycle-mean height between cycles when settled (m)",
    )
    settle_cycles: int = Field(
        3, ge=1, description="successive cycle-to-cycle changes that must be within tolerance"
    )
    trajectories: list[dict[str, Any]] = Field(
        default_factory=list,
        description="run points (frequency, height, velocity, footpad) whose height vs time is "
        "saved",
    )


class Range(_Frozen):
    start: float
    stop: float
    num: int | None = Field(None, ge=1, description="points of a full grid; unused when sampling")


class Sampling(_Frozen):
    """How the points are drawn from the sweep axes.

    ``grid``: every combination (the default).  ``random``, ``sobol``, ``lhs``: ``samples``
    points; a range axis is drawn uniformly on [start, stop], a list axis picks one of its values
    with equal weight; Sobol (scrambled) and Latin-hypercube points come from scipy.stats.qmc.
    """

    method: Literal["grid", "random", "sobol", "lhs"] = Field(
        "grid",
        description="every combination, or sampled points (scipy.stats.qmc for sobol and lhs)",
    )
    samples: int | None = Field(None, ge=1, description="number of points (random, sobol, lhs)")
    seed: int = Field(0, ge=0, description="seed of the random, Sobol scrambling or LHS draw")

    @model_validator(mode="after")
    def _samples(self):
        if self.method == "grid" and self.samples is not None:
            raise ValueError(
                f"samples = {self.samples} is only used by method random, sobol or lhs "
                "(method is grid: every combination of the axes)"
            )
        if self.method != "grid" and self.samples is None:
            raise ValueError(f"samples is required for method {self.method!r} (e.g. samples: 1024)")
        if self.method == "sobol" and self.samples & (self.samples - 1):
            raise ValueError(
                f"samples = {self.samples}: Sobol points are balanced only in powers of two "
                f"(e.g. {1 << self.samples.bit_length()})"
            )
        return self


# The design parameters (derivatives, optimisation): config key -> (short name, units).
# ``pullout_ratio`` is the running footpad's pull-out radius ratio
# (``water.footpads[run.footpad]``).
DESIGN_PARAMETERS = {
    "run.frequency": ("frequency", "Hz"),
    "run.height": ("height", "m"),
    "water.radius": ("radius", "m"),
    "pullout_ratio": ("pullout_ratio", "1"),
    "robot.links.l2": ("l2", "m"),
    "robot.links.l5": ("l5", "m"),
    "gait.front_rear_phase": ("front_rear_phase", "deg"),
    "robot.h_com": ("h_com", "m"),
    "robot.pad_angle": ("pad_angle", "deg"),
    "robot.l_com": ("l_com", "m"),
    "robot.mass": ("mass", "kg"),
    "water.drag_coefficient": ("drag_coefficient", "1"),
    "water.density": ("density", "kg/m^3"),
    # the free body's hull underside (a free-body experiment's; the fixed base has no hull)
    "robot.hull.drag_coefficient": ("hull_drag", "1"),
}
DESIGN_SHORT = {short: key for key, (short, _) in DESIGN_PARAMETERS.items()}


def design_key(name: str, where: str = "") -> str:
    """The config key of a design parameter named by key or short name; ConfigError if there is
    none."""
    key = DESIGN_SHORT.get(name, name)
    if key not in DESIGN_PARAMETERS:
        allowed = ", ".join(f"{k} ({s})" for k, (s, _) in DESIGN_PARAMETERS.items())
        raise ConfigError(
            f"{where + ': ' if where else ''}{name!r} is not a design parameter (allowed: "
            f"{allowed})"
        )
    return key


class Optimize(_Frozen):
    """Gradient-based design (``wr-jax optimize``): a statistic at the run point, within bounds."""

    objective: Literal["lift", "thrust", "power", "lift_per_watt", "frequency"] = Field(
        "lift_per_watt",
        description="the fixed-base statistic to optimise (power: both motors, W), or the running "
        "frequency itself (then a design parameter in bounds: with min_lift, the lowest frequency "
        "that carries it)",
    )
    goal: Literal["maximize", "minimize"] = Field(
        "maximize", description="maximise or minimise the objective"
    )
    bounds: dict[str, tuple[float, float]] = Field(
        default_factory=dict,
        description="design parameter (key or short name) -> [low, high], in its units",
    )
    min_lift: Literal["weight"] | float | None = Field(
        "weight",
        description="constraint lift >= this (N), or 'weight' (the robot's weight), or null (none)",
    )
    starts: int = Field(
        4,
        ge=1,
        le=64,
        description="starting designs: the config's own, then uniform draws within the bounds",
    )
    seed: int = Field(0, ge=0, description="seed of the starting designs' draw")
    max_iterations: int = Field(25, ge=1, le=1000, description="SLSQP iterations per start")
    batch_starts: bool = Field(
        False,
        description="advance the starts together, each round's designs in one "
        "compiled derivative call (worth it where lanes are cheap: a GPU); false: one start "
        "after another; the same designs visited either way, to float32 rounding "
        "(a converged start may be evaluated again more often)",
    )

    @field_validator("bounds")
    @classmethod
    def _bounds(cls, v):
        out = {}
        for name, (lo, hi) in v.items():
            key = design_key(name)
            if not lo < hi:
                raise ValueError(f"{name} = [{lo}, {hi}]: low must be below high")
            out[key] = (lo, hi)
        return out

    @model_validator(mode="after")
    def _frequency_is_free(self):
        if self.objective == "frequency" and "run.frequency" not in self.bounds:
            raise ValueError(
                "objective: frequency needs frequency in bounds (got "
                f"{', '.join(self.bounds) or 'none'}; "
                "e.g. bounds: {frequency: [5, 12], height: [0.03, 0.08]})"
            )
        return self


UNCERTAIN_STATISTICS = ("lift", "thrust", "lift_max", "lift_min", "pitch_moment")


class Uncertainty(_Frozen):
    """Global sensitivity of the map to what the paper only estimates (``wr-jax uncertainty``).

    Every point of the sweep's grid runs the same Saltelli sample of ``parameters`` (SALib);
    the dataset holds each point's Sobol indices and the central ``band`` of the statistic.
    """

    parameters: dict[str, Any] = Field(
        default_factory=dict,
        description="setting (dotted key or alias) -> {start, stop} (drawn uniformly), {mean, sd} "
        "(drawn from a normal distribution: a fit's estimate, wr-jax fit) or a list of readings "
        "(equally likely)",
    )
    correlation: list[list[float]] | None = Field(
        None,
        description="correlation matrix of the normal parameters, in their order (a Gaussian "
        "copula; null: independent).  With it, the Sobol indices are those of the independent "
        "factors of its Cholesky factor, in the parameters' order (docs/design.md)",
    )
    samples: int = Field(
        64,
        ge=8,
        le=65536,
        description="Saltelli base samples N (a power of two): N (D + 2) "
        "runs per map point for D parameters",
    )
    seed: int = Field(0, ge=0, description="seed of the Sobol scrambling and of the bootstrap")
    statistic: Literal[UNCERTAIN_STATISTICS] = Field(  # type: ignore[valid-type]
        "lift", description="the fixed-base statistic whose uncertainty is analysed"
    )
    band: float = Field(
        0.9, gt=0, lt=1, description="central probability of the drawn band (0.9: 5-95%)"
    )

    @field_validator("samples")
    @classmethod
    def _power_of_two(cls, v):
        if v & (v - 1):
            raise ValueError(
                f"samples = {v}: Saltelli's Sobol points are balanced only in powers of two "
                f"(e.g. {1 << v.bit_length()})"
            )
        return v


class Fit(_Frozen):
    """Calibration of the model's constants to measurements (``wr-jax fit``, docs/fit.md)."""

    data: str | None = Field(
        None,
        description="CSV of measurements, one row a measured point: a column per swept setting "
        "(alias or dotted key), a column per measured statistic, optional <statistic>_sd; a "
        "relative path is read from the config file's folder",
    )
    parameters: dict[str, tuple[float, float]] = Field(
        default_factory=dict,
        description="the constants to fit: design parameter (key or short name, or "
        "water.footpads.<pad>) -> [low, high] bounds, in its units",
    )
    starts: int = Field(
        1, ge=1, le=64, description="starts: the config's values, then uniform draws in bounds"
    )
    seed: int = Field(0, ge=0, description="seed of the further starts' draw")
    max_evaluations: int = Field(
        100, ge=1, le=10000, description="model evaluations (values + Jacobian) per start"
    )
    level: float = Field(0.95, gt=0, lt=1, description="confidence level of the intervals")
    max_relative_error: float = Field(
        1.0,
        gt=0,
        description="a direction of the parameters (a singular vector of the weighted, scaled "
        "Jacobian) whose standard error exceeds this fraction of the parameters' values is not "
        "determined by the data: its parameters are flagged, without an error bar",
    )

    @field_validator("parameters")
    @classmethod
    def _bounds(cls, v):
        for name, (lo, hi) in v.items():
            if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
                raise ValueError(f"{name} = [{lo}, {hi}]: finite, low below high")
        return v


# dask-jobqueue's cluster of each batch system, and the command that submits its jobs.
JOBQUEUE = {
    "slurm": ("SLURMCluster", "sbatch"),
    "pbs": ("PBSCluster", "qsub"),
    "lsf": ("LSFCluster", "bsub"),
    "sge": ("SGECluster", "qsub"),
    "htcondor": ("HTCondorCluster", "condor_submit"),
    "oar": ("OARCluster", "oarsub"),
    "moab": ("MoabCluster", "msub"),
}


class Cluster(_Frozen):
    """Where a sweep's chunks run (docs/scale.md, "On a cluster"): this process (none), a Dask
    scheduler already running, a local Dask cluster, or one that dask-jobqueue submits."""

    kind: Literal["none", "local", "slurm", "pbs", "lsf", "sge", "htcondor", "oar", "moab"] = Field(
        "none",
        description="none: this process alone (or the scheduler at cluster.scheduler); "
        "local: cluster.workers worker processes on this machine; slurm, pbs, ...: "
        "cluster.workers jobs through dask-jobqueue",
    )
    scheduler: str | None = Field(
        None, description="the address of a running Dask scheduler (tcp://HOST:8786; kind none)"
    )
    workers: int = Field(2, ge=1, le=100000, description="worker processes (local) or jobs")
    cores: int | None = Field(None, ge=1, description="a job's cores (batch systems)")
    memory: str | None = Field(None, description="a job's memory, e.g. '16GB' (batch systems)")
    walltime: str | None = Field(None, description="a job's wall time, e.g. '02:00:00'")
    queue: str | None = Field(None, description="the queue (partition) jobs go to")
    account: str | None = Field(None, description="the account jobs are charged to")
    job_extra: list[str] = Field(
        default_factory=list,
        description="more lines of the job script's header, e.g. ['--gres=gpu:1']",
    )
    retries: int = Field(
        2,
        ge=0,
        le=100,
        description="times a chunk is run again after its task raised or its worker died "
        "(then the run fails naming the chunk)",
    )
    connect_timeout: float = Field(
        20.0, gt=0, description="seconds to wait for the scheduler (and a first worker)"
    )

    @model_validator(mode="after")
    def _what(self):
        if self.scheduler is not None and self.kind != "none":
            raise ValueError(
                f"scheduler = {self.scheduler!r} with kind {self.kind!r}: give a running "
                "scheduler's address or a cluster to start, not both"
            )
        if self.scheduler is not None and not re.match(r"^[a-z]+://[^:/]+:\d+$", self.scheduler):
            raise ValueError(
                f"scheduler = {self.scheduler!r}: expected an address such as tcp://HOST:8786"
            )
        batch = self.kind in JOBQUEUE
        if batch and (self.cores is None or self.memory is None):
            raise ValueError(
                f"kind {self.kind!r}: a job needs cores and memory (e.g. cores: 8, memory: 32GB)"
            )
        return self


# Backends of earlier versions, and what replaced them (issue 32).
RENAMED_BACKENDS = {
    "mjx": "the soft-loop MJX engine is now 'mjx-soft'; the default, 'exact', is MJX's dynamics "
    "with the loops "
    "closed in closed form",
    "minimal": "its closed-form loops are now the default engine, 'exact' (MJX's dynamics of the "
    "joint tree "
    "projected onto them)",
}


class Config(_Frozen):
    name: str = Field(
        "run",
        description="the study's name (default output sweeps/<name>/; a YAML file's stem)",
        json_schema_extra=NOT_SWEPT,
    )
    experiment: str = Field(
        "fixed",
        description="fixed: torso held (Fig. 4); vertical: on a vertical slide (Fig. 7); roll: "
        "heave and "
        "roll (Figs. 9-10); pitch: heave and pitch; free: surge, heave and pitch (issue 16); or "
        "one "
        "added with wr_jax.experiments.register",
        json_schema_extra={**NOT_SWEPT, "enum": list(experiments.BUILTIN)},
    )
    model: Literal["full", "reduced"] = Field(
        "full",
        description="full: the 3-D robot under MJX or C MuJoCo; reduced: closed-form legs at ideal "
        "crank speed (wr_jax.backends.reduced), fixed or vertical experiments",
        json_schema_extra=NOT_SWEPT,
    )
    backend: Literal["exact", "mjx-soft", "warp", "native"] = Field(
        "exact",
        description="exact: MJX's dynamics of the joint tree projected onto the closed-form leg "
        "loops, jit + vmap (wr_jax.backends.exact, docs/exact.md); mjx-soft: MJX's whole step, the "
        "loops held by soft equality constraints (any MJCF; a cross-check); warp: MuJoCo Warp's "
        "step "
        "of the soft-loop MJCF inside the same JAX program (wr_jax.backends.mjwarp; float32, needs "
        "pip install 'wr_jax[warp]'); native: C MuJoCo on all cores (mujoco.batch), soft loops",
        json_schema_extra=NOT_SWEPT,
    )
    robot: Robot = Robot()
    gait: Gait = Gait()
    water: Water = Water()
    control: Control = Control()
    sim: Sim = Sim()
    limits: Limits = Limits()
    run: Run = Run()
    vertical: Vertical = Vertical()
    roll: Roll = Roll()
    pitch: Pitch = Pitch()
    # axis -> list of values or {start, stop, num}; parsed and checked value by value in grid.axes
    sweep: dict[str, Any] = Field(
        default_factory=dict, description="axis -> list of values or {start, stop, num}"
    )
    sampling: Sampling = Field(Sampling(), json_schema_extra=NOT_SWEPT)
    derivatives: list[str] = Field(
        default_factory=list,
        description="design parameters (keys or short names) whose derivatives the sweep "
        "adds as d_<statistic>_d_<parameter> (forward-mode AD; the fixed and vertical experiments "
        "of the full model)",
        json_schema_extra=NOT_SWEPT,
    )
    optimize: Optimize = Field(Optimize(), json_schema_extra=NOT_SWEPT)
    uncertainty: Uncertainty = Field(Uncertainty(), json_schema_extra=NOT_SWEPT)
    fit: Fit = Field(Fit(), json_schema_extra=NOT_SWEPT)
    cluster: Cluster = Field(Cluster(), json_schema_extra=NOT_SWEPT)

    @field_validator("backend", mode="before")
    @classmethod
    def _renamed_backend(cls, v):
        if isinstance(v, str) and v in RENAMED_BACKENDS:
            raise ValueError(f"no longer exists: {RENAMED_BACKENDS[v]}")
        return v

    @field_validator("derivatives")
    @classmethod
    def _design_parameters(cls, v):
        keys = [design_key(name) for name in v]
        if len(set(keys)) < len(keys):
            raise ValueError(f"derivatives: {v} names a parameter twice")
        return keys

    @field_validator("experiment")
    @classmethod
    def _known_experiment(cls, v: str) -> str:
        allowed = experiments.names()
        if v not in allowed:
            raise ValueError(f"{v!r} is not an experiment; allowed are {', '.join(allowed)}")
        return v

    @model_validator(mode="after")
    def _derivatives_possible(self):
        if not self.derivatives:
            return self
        # only here are the experiments' modules (and JAX) imported: the ones with derivatives
        offered = [n for n in experiments.names() if experiments.get(n).derivatives]
        if (
            self.experiment not in offered
            or self.model != "full"
            or self.backend in ("native", "warp")
            or self.sim.water_kernel != "xla"
        ):
            raise ValueError(
                f"derivatives need experiment {' or '.join(offered)}, model full and a "
                "differentiable "
                f"backend (exact or mjx-soft) with sim.water_kernel xla "
                f"(this config: {self.experiment}, {self.model}, {self.backend}, "
                f"{self.sim.water_kernel})"
            )
        if self.experiment == "vertical" and "run.frequency" in self.derivatives:
            # docs/design.md: over a free body's long run the pads' entry and exit times drift with
            # the frequency, which the time-stepped derivative does not follow (AD and differences
            # disagree).
            raise ValueError(
                "derivatives: run.frequency of the vertical experiment's steady height is not "
                "offered "
                "(the pad events' drift over the run; docs/design.md): sweep frequency instead"
            )
        return self

    @model_validator(mode="after")
    def _reduced_pairs_alike(self):
        if self.model == "reduced" and self.robot.pairs_unlike:
            raise ValueError(self.robot.pairs_unlike)
        return self

    @model_validator(mode="after")
    def _warp_float32(self):
        if self.backend == "warp" and self.sim.precision != "float32":
            raise ValueError(
                f"backend warp computes in float32 (Warp's kernels): sim.precision = "
                f"{self.sim.precision!r} needs backend exact or mjx-soft"
            )
        return self

    @model_validator(mode="after")
    def _footpad_known(self):
        if self.run.footpad not in self.water.footpads:
            raise ValueError(
                f"run.footpad = {self.run.footpad!r} is not one of water.footpads "
                f"{sorted(self.water.footpads)}"
            )
        return self


class ConfigError(ValueError):
    """A config that cannot be run; the message names the key, the value and what is allowed."""


# Short names for the sweep axes every user wants; anything else is a full dotted key.
AXIS_ALIASES = {
    "frequency": "run.frequency",
    "height": "run.height",
    "velocity": "run.velocity",
    "roll": "run.roll",
    "gait": "gait.front_rear_phase",
    "inertia": "robot.inertia.roll",
    "footpad": "run.footpad",
    "pitch": "run.pitch",
    "speed": "run.speed",
    "com": "robot.l_com",
}


def _format_error(err: ValidationError, data: dict) -> str:
    lines = []
    for e in err.errors():
        loc = ".".join(str(p) for p in e["loc"])
        if e["type"] == "extra_forbidden":
            parent = e["loc"][:-1]
            options = list(_fields_at(parent))
            hint = difflib.get_close_matches(str(e["loc"][-1]), options, n=1)
            did = f"; did you mean {'.'.join([*map(str, parent), hint[0]])!r}?" if hint else ""
            lines.append(f"{loc}: unknown key{did} (allowed: {', '.join(options)})")
        else:
            msg = e["msg"].removeprefix("Value error, ")  # pydantic's prefix on our own messages
            got = e.get("input")
            # The offending value, unless it is a whole section (the message already names its
            # values).
            shown = "" if isinstance(got, dict) else f" (got {got!r})"
            if isinstance(got, float) and got != got:  # a bound says nothing of NaN's problem
                msg, shown = "is not a number (.nan); give a finite value", ""
            lines.append(f"{loc or '<config>'}: {msg}{shown}")
    return "; ".join(lines)


def _fields_at(path) -> list[str]:
    model: Any = Config
    for p in path:
        info = model.model_fields.get(str(p))
        if (
            info is None
            or not isinstance(info.annotation, type)
            or not issubclass(info.annotation, BaseModel)
        ):
            return []
        model = info.annotation
    return list(model.model_fields)


def from_dict(data: dict, name: str | None = None) -> Config:
    """Validate a plain mapping into a :class:`Config`; raise :class:`ConfigError` if it is bad."""
    if not isinstance(data, dict):
        raise ConfigError(f"<config>: a mapping is required (got {type(data).__name__})")
    data = dict(data)
    if name is not None:
        data.setdefault("name", name)
    try:
        cfg = Config.model_validate(data)
    except ValidationError as err:
        raise ConfigError(_format_error(err, data)) from None
    for axis in cfg.sweep:
        resolve_axis(axis)
    return cfg


# The shipped configs: package data (``wr_jax/configs``, in a checkout a link to the top-level
# ``configs/``), so an installed wheel has them as a checkout does.
SHIPPED = Path(str(resources.files("wr_jax") / "configs"))


def shipped(name: str | Path) -> Path:
    """The config a name means: a *file* here of that name (or ``NAME.yaml``), else the shipped
    config of that name (``lift`` or ``configs/lift.yaml`` from any directory -> the package's
    configs/lift.yaml), else ``name`` as it is.  A directory never hides a shipped config (an
    output folder ``lift/`` beside the user is common)."""
    path = Path(name)
    for local in (path, path.with_name(f"{path.name}.yaml")):
        if local.is_file():
            return local
    return next(_shipped_files(path), path)


def _shipped_files(path: Path):
    """The shipped configs a bare name (``lift``, ``configs/lift.yaml``) may mean, in order."""
    if path.parent in (Path("."), Path("configs")):
        for candidate in (SHIPPED / path.name, SHIPPED / f"{path.name}.yaml"):
            if candidate.is_file():
                yield candidate


def shadowed(name: str | Path) -> Path | None:
    """The shipped config that ``name`` would have meant, where a local file of that name is used
    instead (None: no such choice was made)."""
    path, used = Path(name), shipped(name).resolve()
    return next((c for c in _shipped_files(path) if c.resolve() != used), None)


def load(path_or_mapping: str | Path | dict | Config) -> Config:
    """Load a config from a YAML path, a mapping or an existing :class:`Config`.

    A path that does not exist but names a shipped config (``lift``, ``configs/lift.yaml`` run
    from elsewhere as ``lift.yaml``) loads that one.
    """
    if isinstance(path_or_mapping, Config):
        return path_or_mapping
    if isinstance(path_or_mapping, dict):
        return from_dict(path_or_mapping)
    path = shipped(path_or_mapping)
    if path.is_dir():
        raise ConfigError(
            f"config file {str(path)!r} is a directory; give a YAML file (e.g. configs/lift.yaml)"
        )
    if not path.is_file():
        raise ConfigError(f"config file {str(path)!r} does not exist")
    try:
        data = read_yaml(path.read_text(encoding="utf-8"))
    except (UnicodeDecodeError, OSError) as err:
        raise ConfigError(
            f"{path}: cannot be read as a UTF-8 text file ({type(err).__name__})"
        ) from None
    except yaml.YAMLError as err:
        mark = getattr(err, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        problem = getattr(err, "problem", None) or type(err).__name__
        raise ConfigError(f"{path}: not valid YAML{where} ({problem})") from None
    return from_dict(data if data is not None else {}, name=path.stem)


def resolve_axis(axis: str, where: str = "sweep.") -> str:
    """Dotted key of a sweep axis; raise if it does not name a scalar setting.

    ``where`` prefixes the key in messages ("sweep." for a sweep axis, "--set " on the CLI).
    """
    key = AXIS_ALIASES.get(axis, axis)
    parts = key.split(".")
    if parts[0] == "sweep":
        raise ConfigError(
            f"{where}{axis}: 'sweep' holds the axes, not a setting; on the command line "
            "replace an axis with --sweep AXIS=V1,V2 or --set sweep.AXIS=VALUES"
        )
    model: Any = Config
    for i, p in enumerate(parts):
        fields = model.model_fields
        if p not in fields:
            options = [f for f in fields if f != "sweep"] + (list(AXIS_ALIASES) if i == 0 else [])
            hint = difflib.get_close_matches(p, options, n=1)
            did = f"; did you mean {'.'.join(parts[:i] + [hint[0]])!r}?" if hint else ""
            raise ConfigError(f"{where}{axis}: no such setting {key!r}{did}")
        ann = fields[p].annotation
        if get_origin(ann) is dict and i == len(parts) - 2:  # one entry of a name -> number table
            return key  # (water.footpads.compliant: that footpad's pull-out ratio)
        if i < len(parts) - 1:
            if not (isinstance(ann, type) and issubclass(ann, BaseModel)):
                raise ConfigError(f"{where}{axis}: {'.'.join(parts[: i + 1])!r} is not a section")
            model = ann
        elif isinstance(ann, type) and issubclass(ann, BaseModel):
            raise ConfigError(f"{where}{axis}: {key!r} is a section, not a single setting")
    return key


def is_sweepable(key: str) -> bool:
    """False for the settings (or sections) marked NOT_SWEPT along the dotted ``key``'s path."""
    model: Any = Config
    for p in key.split("."):
        if not (isinstance(model, type) and issubclass(model, BaseModel)):
            break  # an entry of a table (water.footpads.<name>)
        info = model.model_fields[p]
        extra = info.json_schema_extra
        if isinstance(extra, dict) and extra.get("sweepable") is False:
            return False
        model = info.annotation
    return True
