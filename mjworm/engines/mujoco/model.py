"""The MJCF generator: the worm chain on a tiltable ramp, built with :class:`mujoco.MjSpec`.

Each worm is a ramp body (a child of the world, no joint) holding N segment bodies on slide
joints along the ramp's x axis, which points uphill. The slope is the ramp's pitch, so gravity
stays the world's ``(0, 0, -g)`` and its component along the ramp is ``-g sin(alpha)``; the
backend turns the ramp at run time (``model.body_quat`` / ``body_pos`` of the ramp body, read
by the kinematics every step) when the slope changes. Each slide joint has ``ref = -i l0`` and
its body sits at ``-i l0`` along the ramp, so ``qpos`` *is* the paper's ``x_i``: the head is
segment 0, ``x`` grows uphill and the model's reference pose is the paper's initial state.

Neighbouring segments are joined by a spatial tendon ``link_j`` (stiffness c, damping d,
springlength l0) driven by a motor ``motor_j`` with gear -1, so that a positive control is a
tension that shortens the link (DESIGN.md section 2). Contacts are off (the ideal spikes are
the only ground interaction), the integrator is Euler with its implicit joint damping off (the
ODE backend is explicit in the damping), and MuJoCo's automatic reset is off so that a
divergence is reported instead of silently restarting. With exact spikes (no constraints at
all) MuJoCo's constraint stage is disabled too.

Spikes: with ``[spikes] mode = "ratchet"`` every slide joint is limited, lower limit at the
start position (the backend ratchets it up to the running maximum of the position), with
solref ``0.002 1`` and solimp ``0.9999 0.9999 0.001``. With ``"exact"`` the joints are
unlimited and the backend applies the complementarity force itself (spikes or the Coulomb
law of :mod:`mjworm.core.ground`).

MuJoCo's own friction (``[ground] model = "coulomb"``, ``solver = "contact"``): every segment
gets a second slide joint ``lift_i`` along the ramp's normal (after ``slide_i``, so ``qpos``
alternates ``x_i``, ``z_i``), and its sphere touches the ramp's box, which now collides; gravity
presses it on the ramp with ``m g cos(alpha)``, and MuJoCo's contact solver makes the normal
force and the friction (coefficient ``mu_forward`` = ``mu_backward`` on both geoms, elliptic
cone, :data:`CONTACT_SOLREF`, :data:`CONTACT_SOLIMP`, noslip iterations; ``docs/friction.md``
gives the measured creep). Contacts are on, and the parent filter off (the segments are
children of the ramp body).

Names: ``ramp``, ``segment_i``, ``slide_i``, ``anchor_i`` (tendon sites), ``link_j``,
``motor_j`` (j = 1..N-1), cameras ``track`` (follows the worm's centre of mass from the side)
and ``chase`` (from behind and above), and the world camera ``overview``. In a batch of B > 1
worms each chain's names carry the prefix ``w{b}/`` and the chains stand side by side in y.

``mjworm models`` writes the scene files ``models/worm_n{N}.xml`` (N = 3, 4, 7, 10;
Table 4 defaults, ratchet spikes so that the viewer holds the worm on the ramp).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from mjworm.core.params import IntegrationParams, Scenario, SpikeParams, WormParams
from mjworm.errors import ParameterError

#: N of the scene files in models/.
SCENE_SIZES = (3, 4, 7, 10)

RATCHET_SOLREF = (0.002, 1.0)  # s, -: time constant and damping ratio of the ratchet limit
RATCHET_SOLIMP = (0.9999, 0.9999, 0.001, 0.5, 2.0)  # impedance of the ratchet limit
RATCHET_RANGE = 1.0e6  # m, distance from the lower to the (never reached) upper limit

CONTACT_SOLREF = (0.004, 1.0)  # s, -: time constant and damping ratio of the ramp contact
CONTACT_SOLIMP = (0.99, 0.999, 0.001, 0.5, 2.0)  # impedance of the ramp contact
CONTACT_IMPRATIO = 10.0  # friction-to-normal impedance ratio (elliptic cone)
CONTACT_NOSLIP_ITERATIONS = 20  # MuJoCo's post-solve that removes friction creep
CONTACT_RAMP_BEHIND = 100.0  # m, ramp behind the tail with contacts (a worm may slide back)


def uses_contact(scenario: Scenario) -> bool:
    """Whether the scenario's ground is MuJoCo's own contact friction."""
    ground = scenario.ground
    return ground.model == "coulomb" and ground.solver == "contact"


@dataclass(frozen=True, kw_only=True)
class SceneLayout:
    """Geometry of the scene that does not enter the mechanics."""

    ramp_length: float = 120.0  # m, ramp ahead of the head's start position
    ramp_behind: float = 3.0  # m, ramp behind the tail's start position
    ramp_width: float = 1.2  # m
    ramp_thickness: float = 0.1  # m
    chain_spacing: float = 2.0  # m, distance in y between the worms of a batch
    segment_radius: float = 0.15  # in units of l0, radius of the segment spheres


def ramp_quat(slope_rad: float) -> np.ndarray:
    """Unit quaternion (w, x, y, z) that pitches the ramp's x axis up by ``slope_rad``."""
    return np.array([math.cos(slope_rad / 2), 0.0, -math.sin(slope_rad / 2), 0.0])


def _ramp_rotation(slope_rad: float) -> np.ndarray:
    rotation = np.empty(9)
    mujoco.mju_quat2Mat(rotation, ramp_quat(slope_rad))
    return rotation.reshape(3, 3)


def prefix(batch: int, worm: int) -> str:
    """Name prefix of worm ``worm`` in a batch: ``""`` for a single worm, else ``"w{b}/"``."""
    return "" if batch == 1 else f"w{worm}/"


def assets(spec: mujoco.MjSpec) -> None:
    sky = spec.add_texture(name="sky", type=mujoco.mjtTexture.mjTEXTURE_SKYBOX,
                           builtin=mujoco.mjtBuiltin.mjBUILTIN_GRADIENT,
                           width=256, height=256)
    sky.rgb1 = [0.55, 0.7, 0.85]
    sky.rgb2 = [0.1, 0.12, 0.16]
    grid = spec.add_texture(name="grid", type=mujoco.mjtTexture.mjTEXTURE_2D,
                            builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER,
                            width=256, height=256)
    grid.rgb1 = [0.45, 0.38, 0.3]
    grid.rgb2 = [0.38, 0.32, 0.25]
    grid.mark = mujoco.mjtMark.mjMARK_EDGE
    grid.markrgb = [0.6, 0.55, 0.45]
    ramp = spec.add_material(name="ramp", texrepeat=[1.0, 1.0], texuniform=True,
                             reflectance=0.0)
    ramp.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = "grid"
    spec.add_material(name="segment", rgba=[0.85, 0.45, 0.5, 1.0], specular=0.3,
                      shininess=0.3)
    spec.add_material(name="head", rgba=[0.7, 0.2, 0.3, 1.0], specular=0.3, shininess=0.3)
    spec.add_material(name="link", rgba=[0.95, 0.75, 0.3, 1.0])
    floor = spec.add_material(name="floor", texrepeat=[0.1, 0.1], texuniform=True)
    floor.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = "grid"


def _add_chain(spec: mujoco.MjSpec, worm: WormParams, spikes: SpikeParams, slope_rad: float,
               layout: SceneLayout, name: str, y: float, friction: float | None = None
               ) -> None:
    l0 = worm.rest_length
    radius = layout.segment_radius * l0
    ramp = spec.worldbody.add_body(name=f"{name}ramp", pos=[0.0, y, 0.0],
                                   quat=ramp_quat(slope_rad).tolist())
    behind = layout.ramp_behind if friction is None else max(layout.ramp_behind,
                                                             CONTACT_RAMP_BEHIND)
    start = -(worm.n - 1) * l0 - behind
    stop = layout.ramp_length
    surface = ramp.add_geom(name=f"{name}ramp_surface", type=mujoco.mjtGeom.mjGEOM_BOX,
                            size=[(stop - start) / 2, layout.ramp_width / 2,
                                  layout.ramp_thickness / 2],
                            pos=[(stop + start) / 2, 0.0, -layout.ramp_thickness / 2],
                            material="ramp", contype=0, conaffinity=0, density=0.0)
    if friction is not None:
        _contact_geom(surface, friction, contype=0, conaffinity=2)
    # The side view is level in the world (it shows the slope); its pose is given in the
    # ramp frame, hence turned back by the slope.
    level = _ramp_rotation(slope_rad).T
    ramp.add_camera(name=f"{name}track", mode=mujoco.mjtCamLight.mjCAMLIGHT_TRACKCOM,
                    pos=(level @ [0.0, -4.0 * worm.n * l0 / 3, 1.0 * l0]).tolist(),
                    xyaxes=np.concatenate([level @ [1.0, 0, 0], level @ [0, 0.25, 1.0]]).tolist())
    ramp.add_camera(name=f"{name}chase", mode=mujoco.mjtCamLight.mjCAMLIGHT_TRACKCOM,
                    pos=[-1.2 * worm.n * l0, -0.6 * worm.n * l0, 0.8 * worm.n * l0],
                    xyaxes=[0.45, -0.9, 0, 0.45, 0.2, 0.87])
    inertia = 0.4 * worm.mass * radius**2
    for i in range(worm.n):
        segment = ramp.add_body(name=f"{name}segment_{i}", pos=[-i * l0, 0.0, radius])
        segment.explicitinertial = True
        segment.ipos = [0.0, 0.0, 0.0]  # without it to_xml() leaves the inertial out
        segment.mass = worm.mass
        segment.inertia = [inertia, inertia, inertia]
        slide = segment.add_joint(name=f"{name}slide_{i}", type=mujoco.mjtJoint.mjJNT_SLIDE,
                                  axis=[1.0, 0.0, 0.0], ref=-i * l0)
        if spikes.mode == "ratchet":
            slide.limited = mujoco.mjtLimited.mjLIMITED_TRUE
            slide.range = [-i * l0, -i * l0 + RATCHET_RANGE]
            slide.solref_limit = list(RATCHET_SOLREF)
            slide.solimp_limit = list(RATCHET_SOLIMP)
        else:
            slide.limited = mujoco.mjtLimited.mjLIMITED_FALSE
        body = segment.add_geom(name=f"{name}body_{i}", type=mujoco.mjtGeom.mjGEOM_SPHERE,
                                size=[radius, 0, 0], material="head" if i == 0 else "segment",
                                contype=0, conaffinity=0, density=0.0)
        if friction is not None:
            segment.add_joint(name=f"{name}lift_{i}", type=mujoco.mjtJoint.mjJNT_SLIDE,
                              axis=[0.0, 0.0, 1.0])
            _contact_geom(body, friction, contype=2, conaffinity=0)
        segment.add_site(name=f"{name}anchor_{i}", size=[0.2 * radius, 0, 0])
    for j in range(1, worm.n):
        link = spec.add_tendon(name=f"{name}link_{j}", stiffness=[worm.stiffness, 0, 0],
                               damping=[worm.damping, 0, 0], springlength=[l0, l0],
                               width=0.25 * radius, material="link")
        link.wrap_site(f"{name}anchor_{j - 1}")
        link.wrap_site(f"{name}anchor_{j}")
        motor = spec.add_actuator(name=f"{name}motor_{j}", target=f"{name}link_{j}",
                                  trntype=mujoco.mjtTrn.mjTRN_TENDON)
        motor.set_to_motor()
        motor.gear = [-1.0, 0, 0, 0, 0, 0]
        motor.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE
        motor.forcelimited = mujoco.mjtLimited.mjLIMITED_FALSE


def _contact_geom(geom: mujoco.MjsGeom, friction: float, contype: int, conaffinity: int
                  ) -> None:
    """Make a geom touch the other side (segment: contype 2, ramp: conaffinity 2)."""
    geom.contype = contype
    geom.conaffinity = conaffinity
    geom.condim = 3
    geom.friction = [friction, 0.0, 0.0]
    geom.solref = list(CONTACT_SOLREF)
    geom.solimp = list(CONTACT_SOLIMP)


#: The largest length or inertia a model is built with: MuJoCo treats 1e10 as infinite
#: (mjMAXVAL), and sizes derived from larger ones overflow.
MAX_MODEL_SIZE = 1e9


def _check_sizes(worm: WormParams, layout: SceneLayout) -> None:
    """A ParameterError for a worm too large (or too heavy) for a MuJoCo model."""
    length = worm.n * worm.rest_length
    if not length <= MAX_MODEL_SIZE:
        raise ParameterError("worm.rest_length", worm.rest_length,
                             f"makes a chain {length:.3g} m long, more than a MuJoCo model "
                             f"holds ({MAX_MODEL_SIZE:g} m)")
    radius = layout.segment_radius * worm.rest_length
    inertia = 0.4 * worm.mass * radius * radius
    if not inertia <= MAX_MODEL_SIZE:
        raise ParameterError("worm.mass", worm.mass,
                             f"gives a segment inertia of {inertia:.3g} kg m^2 at "
                             f"worm.rest_length = {worm.rest_length:g} m, more than a MuJoCo "
                             f"model holds ({MAX_MODEL_SIZE:g})")


def new_spec(scenario: Scenario, batch: int, name: str) -> mujoco.MjSpec:
    """An MjSpec with what every mjworm model shares: its name (``_b{B}`` for a batch),
    angles in radians, explicit limits only, the Euler integrator at the scenario's step."""
    if not isinstance(batch, int) or batch < 1:
        raise ValueError(f"batch = {batch!r}: must be an integer >= 1")
    spec = mujoco.MjSpec()
    spec.modelname = name + (f"_b{batch}" if batch > 1 else "")
    spec.compiler.degree = False
    spec.compiler.autolimits = False
    spec.option.timestep = scenario.integration.dt
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_EULER
    return spec


def set_visual(spec: mujoco.MjSpec, *, zfar: float, znear: float | None = None) -> None:
    """The offscreen size (1280 x 720), no shadows, the headlight, the far (and near) clip."""
    vis = spec.visual
    vis.global_.offwidth = 1280
    vis.global_.offheight = 720
    vis.quality.shadowsize = 0
    vis.headlight.ambient = [0.35, 0.35, 0.35]
    vis.headlight.diffuse = [0.5, 0.5, 0.5]
    if znear is not None:
        vis.map.znear = znear
    vis.map.zfar = zfar


def build_spec(scenario: Scenario, batch: int = 1,
               layout: SceneLayout | None = None) -> mujoco.MjSpec:
    """The MjSpec of ``batch`` independent worm chains of the scenario, side by side."""
    layout = layout or SceneLayout()
    worm = scenario.worm
    _check_sizes(worm, layout)
    spec = new_spec(scenario, batch, f"mjworm_n{worm.n}")
    opt = spec.option
    opt.gravity = [0.0, 0.0, -scenario.ramp.gravity]
    opt.disableflags = (mujoco.mjtDisableBit.mjDSBL_CONTACT
                        | mujoco.mjtDisableBit.mjDSBL_EULERDAMP
                        | mujoco.mjtDisableBit.mjDSBL_AUTORESET)
    contact = uses_contact(scenario)
    if contact:
        opt.disableflags = (mujoco.mjtDisableBit.mjDSBL_FILTERPARENT
                            | mujoco.mjtDisableBit.mjDSBL_EULERDAMP
                            | mujoco.mjtDisableBit.mjDSBL_AUTORESET)
        opt.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
        opt.impratio = CONTACT_IMPRATIO
        opt.noslip_iterations = CONTACT_NOSLIP_ITERATIONS
    elif scenario.spikes.mode == "exact":
        # the exact ground law goes in through qfrc_applied: unlimited joints and no contacts
        # leave MuJoCo no constraint to make or solve, so its constraint stage is skipped
        opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONSTRAINT
    set_visual(spec, zfar=200.0)
    assets(spec)
    world = spec.worldbody
    width = (batch - 1) * layout.chain_spacing
    world.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE,
                   size=[layout.ramp_length + 20.0, width / 2 + 20.0, 0.5],
                   pos=[layout.ramp_length / 2, width / 2, -2.0 * worm.n * worm.rest_length],
                   material="floor", contype=0, conaffinity=0)
    world.add_light(name="sun", type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL,
                    pos=[0.0, 0.0, 50.0], dir=[0.3, 0.3, -1.0], castshadow=False,
                    diffuse=[0.6, 0.6, 0.6], specular=[0.1, 0.1, 0.1])
    world.add_camera(name="overview", pos=[-1.5 * worm.n, -2.5 * worm.n - width / 2, 1.5 * worm.n],
                     xyaxes=[0.86, -0.5, 0, 0.25, 0.43, 0.87])
    slope = math.radians(scenario.ramp.slope_deg)
    for b in range(batch):
        _add_chain(spec, worm, scenario.spikes, slope, layout, prefix(batch, b),
                   b * layout.chain_spacing,
                   friction=scenario.ground.mu_forward if contact else None)
    return spec


def build_model(scenario: Scenario, batch: int = 1,
                layout: SceneLayout | None = None) -> mujoco.MjModel:
    """The compiled MjModel of :func:`build_spec`."""
    return build_spec(scenario, batch, layout).compile()


def scene_scenario(n: int) -> Scenario:
    """The scenario of the scene file for N: Table 4 defaults, ratchet spikes (explicit, 2e-4 s).

    The ratchet makes MuJoCo's own viewer hold the worm on its ramp; it is MuJoCo's own
    constraint, so the scene steps with the explicit scheme.
    """
    return Scenario(name=f"worm_n{n}", worm=WormParams(n=n), spikes=SpikeParams(mode="ratchet"),
                    integration=IntegrationParams(scheme="explicit", dt=2e-4))


def scene_xml(n: int) -> str:
    """The MJCF text of ``models/worm_n{n}.xml``."""
    spec = build_spec(scene_scenario(n))
    spec.compile()
    return spec.to_xml()


def scene_path(directory: str | Path, n: int) -> Path:
    """Path of the scene file for N in ``directory``."""
    return Path(directory) / f"worm_n{n}.xml"


def write_scenes(directory: str | Path, sizes: tuple[int, ...] = SCENE_SIZES) -> list[Path]:
    """Write the scene files for every N in ``sizes``; returns their paths."""
    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for n in sizes:
        path = scene_path(out, n)
        path.write_text(scene_xml(n), encoding="utf-8")
        paths.append(path)
    return paths
