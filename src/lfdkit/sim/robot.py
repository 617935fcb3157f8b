"""The simulated robot: a 7-DoF Panda-like arm, a parallel-jaw gripper and a wrist F/T sensor.

The arm follows the Panda's kinematics (modified DH: ``d1 = 0.333``, ``d3 = 0.316``,
``a4 = 0.0825``, ``a5 = -0.0825``, ``d5 = 0.384``, ``a7 = 0.088``, flange ``0.107`` m) and joint
limits; link geometry is capsules (no meshes), masses are close to the real arm's. Gravity
compensation is MuJoCo's per-body ``gravcomp`` on every robot body, so it is exact at every physics
step whatever the controller does.

The wrist force/torque sensor sits in ``wrist_ft``, a *child* body of ``hand``: a MuJoCo
force/torque sensor measures the interaction between its site's body and that body's parent, so
it reads the weight of the gripper (and of whatever it holds) and every contact force on the
fingers. Its reading, rotated into the world frame, is the wrench the arm exerts on the gripper:
``(0, 0, +m g)`` in free air, and ``+F`` along a direction the gripper pushes into an obstacle.

Tasks build their scene with :func:`scene_spec` (table, lights, robot) and add their objects with
``MjSpec``; :func:`robot_names` gives the names of every element an arm owns, so a second arm is
one more call of the same builder (``prefix``) when the bimanual tasks arrive.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

__all__ = ["HOME", "JOINT_LIMITS", "RobotNames", "robot_names", "scene_spec"]

JOINT_LIMITS = np.array([
    [-2.8973, 2.8973], [-1.7628, 1.7628], [-2.8973, 2.8973], [-3.0718, -0.0698],
    [-2.8973, 2.8973], [-0.0175, 3.7525], [-2.8973, 2.8973]])
"""Joint limits of the arm, ``(7, 2)`` rad (those of the Franka Panda)."""

TORQUE_LIMITS = np.array([87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0])
"""Joint torque limits, N m."""

HOME = np.array([0.0, -0.3, 0.0, -2.2, 0.0, 1.9, 0.785398])
"""Home posture: the gripper pointing down above the table, about 0.45 m in front of the base."""

FINGER_RANGE = 0.04
"""Travel of each finger, m: the gripper opens to 0.08 m."""

_ARM = """
<body name="{p}link0" pos="{base}">
  <geom type="cylinder" fromto="0 0 0 0 0 0.2" size="0.07" mass="3" rgba=".9 .9 .9 1"
        contype="0" conaffinity="0"/>
  <body name="{p}link1" pos="0 0 0.333" gravcomp="1">
    <joint name="{p}joint1" range="-2.8973 2.8973"/>
    <geom fromto="0 0 -0.15 0 0 0" mass="4.97" class="{p}link"/>
    <body name="{p}link2" quat="1 -1 0 0" gravcomp="1">
      <joint name="{p}joint2" range="-1.7628 1.7628"/>
      <geom fromto="0 0 0 0 -0.2 0" mass="0.65" class="{p}link"/>
      <body name="{p}link3" pos="0 -0.316 0" quat="1 1 0 0" gravcomp="1">
        <joint name="{p}joint3" range="-2.8973 2.8973"/>
        <geom fromto="0 0 -0.1 0.0825 0 0" mass="3.23" class="{p}link"/>
        <body name="{p}link4" pos="0.0825 0 0" quat="1 1 0 0" gravcomp="1">
          <joint name="{p}joint4" range="-3.0718 -0.0698"/>
          <geom fromto="0 0 0 -0.0825 0.12 0" mass="3.59" class="{p}link"/>
          <body name="{p}link5" pos="-0.0825 0.384 0" quat="1 -1 0 0" gravcomp="1">
            <joint name="{p}joint5" range="-2.8973 2.8973"/>
            <geom fromto="0 0 -0.26 0 0 -0.04" size="0.045" mass="1.23" class="{p}link"/>
            <body name="{p}link6" quat="1 1 0 0" gravcomp="1">
              <joint name="{p}joint6" range="-0.0175 3.7525"/>
              <geom fromto="0 0 0 0.088 0 0" size="0.045" mass="1.67" class="{p}link"/>
              <body name="{p}link7" pos="0.088 0 0" quat="1 1 0 0" gravcomp="1">
                <joint name="{p}joint7" range="-2.8973 2.8973"/>
                <geom fromto="0 0 -0.02 0 0 0.09" size="0.04" mass="0.74" class="{p}link"/>
                <body name="{p}hand" pos="0 0 0.107" quat="0.92388 0 0 -0.382683" gravcomp="1">
                  <geom type="cylinder" size="0.035 0.005" pos="0 0 0.005" mass="0.1"
                        contype="0" conaffinity="0" rgba=".3 .3 .3 1"/>
                  <body name="{p}wrist_ft" pos="0 0 0.01" gravcomp="1">
                    <site name="{p}ft_site" size="0.01" rgba="1 0 0 0"/>
                    <geom name="{p}palm" type="box" size="0.025 0.095 0.025" pos="0 0 0.025"
                          mass="0.5" rgba=".95 .95 .95 1"/>
                    <site name="{p}ee" pos="0 0 0.105" size="0.006" rgba="0 1 0 0"/>
                    <body name="{p}finger_left" pos="0 0 0.05" gravcomp="1">
                      <joint name="{p}finger_left" type="slide" axis="0 1 0"
                             range="0 0.04" class="{p}finger"/>
                      <geom name="{p}pad_left" type="box" size="0.012 0.007 0.027"
                            pos="0 0.007 0.055" class="{p}pad"/>
                    </body>
                    <body name="{p}finger_right" pos="0 0 0.05" gravcomp="1">
                      <joint name="{p}finger_right" type="slide" axis="0 -1 0"
                             range="0 0.04" class="{p}finger"/>
                      <geom name="{p}pad_right" type="box" size="0.012 0.007 0.027"
                            pos="0 -0.007 0.055" class="{p}pad"/>
                    </body>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </body>
</body>
"""

_DEFAULTS = """
<default class="{p}link">
  <geom type="capsule" size="0.05" contype="0" conaffinity="0" rgba=".9 .9 .9 1"/>
  <joint type="hinge" axis="0 0 1" damping="1" armature="0.1"/>
</default>
<default class="{p}finger">
  <joint damping="10" armature="0.01"/>
</default>
<default class="{p}pad">
  <geom mass="0.05" friction="1.5 0.02 0.002" solref="0.004 1" solimp="0.95 0.99 0.001"
        condim="4" rgba=".2 .2 .2 1"/>
</default>
"""

_ACTUATORS = """
<motor name="{p}motor1" joint="{p}joint1" ctrlrange="-87 87"/>
<motor name="{p}motor2" joint="{p}joint2" ctrlrange="-87 87"/>
<motor name="{p}motor3" joint="{p}joint3" ctrlrange="-87 87"/>
<motor name="{p}motor4" joint="{p}joint4" ctrlrange="-87 87"/>
<motor name="{p}motor5" joint="{p}joint5" ctrlrange="-12 12"/>
<motor name="{p}motor6" joint="{p}joint6" ctrlrange="-12 12"/>
<motor name="{p}motor7" joint="{p}joint7" ctrlrange="-12 12"/>
<position name="{p}grip_left" joint="{p}finger_left" kp="2000" ctrlrange="0 0.04"
          forcerange="-20 20"/>
<position name="{p}grip_right" joint="{p}finger_right" kp="2000" ctrlrange="0 0.04"
          forcerange="-20 20"/>
"""

_SENSORS = """
<force name="{p}ft_force" site="{p}ft_site"/>
<torque name="{p}ft_torque" site="{p}ft_site"/>
"""

_SCENE = """
<mujoco model="lfdkit">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="{timestep}" integrator="implicitfast" cone="elliptic" impratio="2"/>
  <visual><global offwidth="1280" offheight="960"/><quality shadowsize="1024"/></visual>
  <default>
    <geom solref="0.004 1"/>
    {defaults}
  </default>
  <asset>
    <texture name="grid" type="2d" builtin="checker" width="256" height="256"
             rgb1=".75 .75 .72" rgb2=".7 .7 .67"/>
    <material name="table" texture="grid" texrepeat="8 8"/>
  </asset>
  <worldbody>
    <light pos="0.5 -0.6 2" dir="-0.2 0.3 -1" directional="true" castshadow="true"/>
    <light pos="0 0 3" dir="0 0 -1" diffuse=".4 .4 .4"/>
    <geom name="table" type="plane" size="1 1 0.02" pos="0.3 0 0" material="table"
          friction="0.6 0.005 0.0001"/>
    <camera name="front" pos="1.6 0 0.8" xyaxes="0 1 0 -0.4 0 0.9"/>
    <camera name="side" pos="0.5 -1.3 0.7" xyaxes="1 0 0 0 0.45 0.9"/>
    {arms}
  </worldbody>
  <actuator>{actuators}</actuator>
  <sensor>{sensors}</sensor>
</mujoco>
"""


@dataclass(frozen=True)
class RobotNames:
    """Names of one arm's elements in a compiled model (``prefix`` + a fixed name)."""

    prefix: str

    @property
    def joints(self) -> list[str]:
        return [f"{self.prefix}joint{i}" for i in range(1, 8)]

    @property
    def motors(self) -> list[str]:
        return [f"{self.prefix}motor{i}" for i in range(1, 8)]

    @property
    def fingers(self) -> list[str]:
        return [f"{self.prefix}finger_left", f"{self.prefix}finger_right"]

    @property
    def grip_actuators(self) -> list[str]:
        return [f"{self.prefix}grip_left", f"{self.prefix}grip_right"]

    @property
    def pads(self) -> list[str]:
        return [f"{self.prefix}pad_left", f"{self.prefix}pad_right"]

    def __getattr__(self, key: str) -> str:
        if key in ("ee", "ft_site", "ft_force", "ft_torque", "hand", "wrist_ft", "palm"):
            return f"{self.prefix}{key}"
        raise AttributeError(key)


def robot_names(arm: str = "right") -> RobotNames:
    """Element names of the arm called ``arm`` (prefix ``"<arm>_"``)."""
    return RobotNames(f"{arm}_")


def scene_spec(arms: dict[str, tuple[float, float, float]] | None = None,
               timestep: float = 0.002) -> mujoco.MjSpec:
    """The base scene: table (top at z = 0), lights, cameras and one arm per entry of ``arms``.

    Parameters
    ----------
    arms : arm name -> base position (m); default one arm ``"right"`` at the origin.
    timestep : physics step, s.
    """
    arms = arms or {"right": (0.0, 0.0, 0.0)}
    ps = {name: robot_names(name).prefix for name in arms}
    xml = _SCENE.format(
        timestep=timestep,
        defaults="".join(_DEFAULTS.format(p=p) for p in ps.values()),
        arms="".join(_ARM.format(p=ps[a], base=" ".join(map(str, pos)))
                     for a, pos in arms.items()),
        actuators="".join(_ACTUATORS.format(p=p) for p in ps.values()),
        sensors="".join(_SENSORS.format(p=p) for p in ps.values()),
    )
    return mujoco.MjSpec.from_string(xml)
