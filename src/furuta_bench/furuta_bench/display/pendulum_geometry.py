"""The pendulum as a display sees it: its URDF and the transforms of its links for (φ, θ).

Dimensions and masses are Table C.2's (appendix C.2), as furuta_plant_sim's FurutaParams: arm length
l_a = 0.254 m, pendulum length l_p = 0.421 m, rod centre of gravity l_2 = l_p/2, rod mass
m_2 = 0.02 kg, tip mass m_p = 0.015 kg; the arm's own mass m_a = 0.165 kg and centre of gravity
0.044 m from the motor axis (``m_a_est``, ``l_a_inert_est``) are not plant parameters and live
here. The column under the motor is only drawn (its height is not in the thesis).

Frames (ROS conventions, metres, radians):

* ``base_link``: the motor's base, z up along the motor axis;
* ``arm_link``: turns about the motor axis by φ (``arm_joint``, axis z), x along the arm;
* ``pendulum_link``: at the arm's end, turns about the arm's axis by θ (``pendulum_joint``, axis
  x), z along the pendulum, so θ = 0 is the upright pendulum and θ = π the hanging one, as the
  state of eq. 2.28 counts them.

:func:`urdf_xml` writes the URDF that ``robot_state_publisher`` reads on a stock Jazzy;
:func:`link_transforms` is what it would compute from /joint_states, and is what ``furuta view``
sends to the Foxglove app, where ``robot_state_publisher`` does not run.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any
from xml.sax.saxutils import quoteattr

from furuta_friction.fields import require_positive_numbers, value_error

#: the URDF's joints in /joint_states order: the arm (φ) and the pendulum (θ)
JOINT_NAMES = ('arm_joint', 'pendulum_joint')
ROOT_FRAME = 'base_link'
GREY, BLUE, ORANGE = (0.5, 0.5, 0.55, 1.0), (0.2, 0.4, 0.8, 1.0), (0.9, 0.5, 0.1, 1.0)


@dataclasses.dataclass(frozen=True)
class PendulumGeometry:
    """Lengths [m], masses [kg] and inertias [kg m²] of the drawn pendulum (Table C.2).

    ``arm_inertia_kgm2`` is the arm plus motor about the motor axis (FurutaParams.J);
    ``rod_inertia_kgm2`` the rod about its centre of gravity (FurutaParams.J_P).
    """

    arm_length_m: float = 0.254
    pendulum_length_m: float = 0.421
    rod_cog_m: float = 0.2105
    rod_mass_kg: float = 0.02
    tip_mass_kg: float = 0.015
    arm_mass_kg: float = 0.165
    arm_cog_m: float = 0.044
    arm_inertia_kgm2: float = 0.0014
    rod_inertia_kgm2: float = 0.02 * 0.421 ** 2 / 12.0
    column_height_m: float = 0.20
    arm_radius_m: float = 0.008
    rod_radius_m: float = 0.005
    tip_radius_m: float = 0.015

    def __post_init__(self) -> None:
        """Refuse a length, mass or inertia that is not a positive number, naming it."""
        require_positive_numbers(self, value_error)

    @classmethod
    def from_params(cls, params: Any) -> PendulumGeometry:
        """The geometry of a plant's parameters (furuta_plant_sim's FurutaParams: R, L, L2, m2, m, J, J_P).

        Taken by attribute, not imported: the display nodes should not load the plant's compiled
        kernels to draw it. The defaults of both are Table C.2's (a test holds them equal).
        """
        return cls(arm_length_m=params.R, pendulum_length_m=params.L, rod_cog_m=params.L2,
                   rod_mass_kg=params.m2, tip_mass_kg=params.m, arm_inertia_kgm2=params.J,
                   rod_inertia_kgm2=float(params.J_P))

    @property
    def pendulum_mass_kg(self) -> float:
        """Rod and tip mass together."""
        return self.rod_mass_kg + self.tip_mass_kg

    @property
    def pendulum_cog_m(self) -> float:
        """Distance of the rod-and-tip centre of gravity from the pendulum joint."""
        return (self.rod_mass_kg * self.rod_cog_m
                + self.tip_mass_kg * self.pendulum_length_m) / self.pendulum_mass_kg

    @property
    def pendulum_inertia_kgm2(self) -> float:
        """Rod and tip about their joint axis through the common centre of gravity (parallel axes)."""
        c = self.pendulum_cog_m
        return (self.rod_inertia_kgm2 + self.rod_mass_kg * (self.rod_cog_m - c) ** 2
                + self.tip_mass_kg * (self.pendulum_length_m - c) ** 2)


@dataclasses.dataclass(frozen=True)
class LinkTransform:
    """Pose of ``child`` in ``parent``: translation [m] and unit quaternion (x, y, z, w)."""

    parent: str
    child: str
    translation_m: tuple[float, float, float]
    rotation_xyzw: tuple[float, float, float, float]


def link_transforms(geometry: PendulumGeometry, phi_rad: float, theta_rad: float
                    ) -> tuple[LinkTransform, LinkTransform]:
    """The two joint transforms for arm angle φ and pendulum angle θ (state of eq. 2.28).

    ``base_link → arm_link``: up the column, then a turn of φ about z;
    ``arm_link → pendulum_link``: out along the arm by l_a, then a turn of θ about x.
    """
    half_phi, half_theta = 0.5 * phi_rad, 0.5 * theta_rad
    return (LinkTransform(ROOT_FRAME, 'arm_link', (0.0, 0.0, geometry.column_height_m),
                          (0.0, 0.0, math.sin(half_phi), math.cos(half_phi))),
            LinkTransform('arm_link', 'pendulum_link', (geometry.arm_length_m, 0.0, 0.0),
                          (math.sin(half_theta), 0.0, 0.0, math.cos(half_theta))))


@dataclasses.dataclass(frozen=True)
class Body:
    """One drawn solid: a ``cylinder`` (axis along its local z) or a ``sphere``, in ``frame``.

    ``center_m`` and ``rotation_xyzw`` place it in its link's frame; ``size_m`` is the bounding
    box (diameter, diameter, length). The URDF's visuals are these (a test holds them equal).
    """

    name: str
    frame: str
    shape: str
    center_m: tuple[float, float, float]
    rotation_xyzw: tuple[float, float, float, float]
    size_m: tuple[float, float, float]
    rgba: tuple[float, float, float, float]


def display_bodies(geometry: PendulumGeometry) -> tuple[Body, ...]:
    """Column, arm, rod and tip of the pendulum, for a viewer that draws primitives (Foxglove)."""
    g, turn_to_x = geometry, (0.0, math.sin(math.pi / 4), 0.0, math.cos(math.pi / 4))
    column_d, arm_d, rod_d, tip_d = 0.08, 2 * g.arm_radius_m, 2 * g.rod_radius_m, 2 * g.tip_radius_m
    return (
        Body('column', ROOT_FRAME, 'cylinder', (0.0, 0.0, g.column_height_m / 2), (0.0, 0.0, 0.0, 1.0),
             (column_d, column_d, g.column_height_m), GREY),
        Body('arm', 'arm_link', 'cylinder', (g.arm_length_m / 2, 0.0, 0.0), turn_to_x,
             (arm_d, arm_d, g.arm_length_m), BLUE),
        Body('rod', 'pendulum_link', 'cylinder', (0.0, 0.0, g.pendulum_length_m / 2),
             (0.0, 0.0, 0.0, 1.0), (rod_d, rod_d, g.pendulum_length_m), ORANGE),
        Body('tip', 'pendulum_link', 'sphere', (0.0, 0.0, g.pendulum_length_m), (0.0, 0.0, 0.0, 1.0),
             (tip_d, tip_d, tip_d), ORANGE))


def _rpy(q: tuple[float, float, float, float]) -> tuple[float, float, float]:
    """Roll, pitch, yaw [rad] of a unit quaternion (x, y, z, w): the URDF's fixed-axis x-y-z angles."""
    x, y, z, w = q
    roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x))))
    yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return roll, pitch, yaw


def _numbers(values: tuple[float, ...]) -> str:
    return ' '.join(f'{v:.9g}' for v in values)


def _visual(body: Body) -> str:
    if body.shape == 'cylinder':
        shape = f'<cylinder radius="{body.size_m[0] / 2:.9g}" length="{body.size_m[2]:.9g}"/>'
    else:
        shape = f'<sphere radius="{body.size_m[0] / 2:.9g}"/>'
    return (f'    <visual name="{body.name}">\n'
            f'      <origin xyz="{_numbers(body.center_m)}" rpy="{_numbers(_rpy(body.rotation_xyzw))}"/>\n'
            f'      <geometry>{shape}</geometry>\n'
            f'      <material name="{body.name}"><color rgba="{_numbers(body.rgba)}"/></material>\n'
            '    </visual>\n')


def _inertial(mass: float, origin: tuple[float, float, float], ixx: float, iyy: float,
              izz: float) -> str:
    return (f'    <inertial>\n      <origin xyz="{_numbers(origin)}" rpy="0 0 0"/>\n'
            f'      <mass value="{mass:.9g}"/>\n'
            f'      <inertia ixx="{ixx:.9g}" ixy="0" ixz="0" iyy="{iyy:.9g}" iyz="0" izz="{izz:.9g}"/>\n'
            '    </inertial>\n')


def urdf_xml(geometry: PendulumGeometry, robot_name: str = 'furuta_pendulum') -> str:
    """The URDF of the pendulum: three links, two continuous joints (see the module's frames).

    The visuals are :func:`display_bodies`. Inertial values are Table C.2's as far as it goes:
    the arm's mass at its centre of gravity with the rest of J about the motor axis (the arm is
    thin: no inertia across it), the rod and tip as one body at their common centre of gravity.
    """
    g = geometry
    bodies = display_bodies(g)
    arm_izz = max(g.arm_inertia_kgm2 - g.arm_mass_kg * g.arm_cog_m ** 2, 1e-9)
    swing = g.pendulum_inertia_kgm2
    inertials = {'arm_link': _inertial(g.arm_mass_kg, (g.arm_cog_m, 0.0, 0.0), 1e-9, 1e-9, arm_izz),
                 'pendulum_link': _inertial(g.pendulum_mass_kg, (0.0, 0.0, g.pendulum_cog_m), swing,
                                            swing, 1e-9)}
    links = ''.join(f'  <link name="{frame}">\n'
                    + ''.join(_visual(b) for b in bodies if b.frame == frame)
                    + inertials.get(frame, '') + '  </link>\n'
                    for frame in (ROOT_FRAME, 'arm_link', 'pendulum_link'))
    joints = ''.join(
        f'  <joint name="{name}" type="continuous">\n'
        f'    <parent link="{t.parent}"/>\n    <child link="{t.child}"/>\n'
        f'    <origin xyz="{_numbers(t.translation_m)}" rpy="0 0 0"/>\n    <axis xyz="{axis}"/>\n'
        '  </joint>\n'
        for name, t, axis in zip(JOINT_NAMES, link_transforms(g, 0.0, 0.0), ('0 0 1', '1 0 0'),
                                 strict=True))
    return ('<?xml version="1.0"?>\n'
            '<!-- Furuta pendulum for display (furuta_bench.display.pendulum_geometry, Table C.2);\n'
            '     written by tools/write_urdf.py, do not edit by hand -->\n'
            f'<robot name={quoteattr(robot_name)}>\n{links}{joints}</robot>\n')
