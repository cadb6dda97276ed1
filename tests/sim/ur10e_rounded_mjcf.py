"""A UR10e MJCF as users have one (mujoco_menagerie-like): its own joint names and body
layout (joint axes along the bodies' y axes, link offsets along the axes they are on),
body offsets rounded to the millimetre, no site where ours is (``attachment_site``, turned),
its own actuators (``position``, ``velocity`` or ``motor``), no gravity compensation."""

#: The UR-structure lengths (m) this model has: d1, a2, a3, d4, d5, d6.
ROUNDED = {"d1": 0.181, "a2": -0.613, "a3": -0.571, "d4": 0.174, "d5": 0.120, "d6": 0.117}

JOINTS = ("pan", "lift", "elbow", "wrist1", "wrist2", "wrist3")

_ACTUATORS = {
    "position": '<position name="{j}_a" joint="{j}" kp="{kp}" kv="{kv}"'
    ' ctrlrange="-6.2832 6.2832"/>',
    "velocity": '<velocity name="{j}_a" joint="{j}" kv="{kv}" ctrlrange="-3.2 3.2"/>',
    "motor": '<motor name="{j}_a" joint="{j}" ctrlrange="-{tau} {tau}"/>',
}
_TAU = (330, 330, 150, 54, 54, 54)
_GAINS = ((5000, 500), (5000, 500), (3000, 300), (2000, 200), (2000, 200), (2000, 200))


def mjcf(actuator: str = "position") -> str:
    acts = "\n    ".join(
        _ACTUATORS[actuator].format(j=j, kp=kp, kv=kv, tau=tau)
        for j, (kp, kv), tau in zip(JOINTS, _GAINS, _TAU)
    )
    return f"""
<mujoco model="ur10e_user">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.0005" integrator="implicitfast"/>
  <default>
    <joint axis="0 1 0" range="-6.2832 6.2832" armature="0.1" damping="2"/>
    <geom type="capsule" size="0.05" contype="0" conaffinity="0"/>
  </default>
  <worldbody>
    <body name="base" quat="0 0 0 -1">
      <geom type="cylinder" size="0.08 0.03" mass="4"/>
      <body name="shoulder_link" pos="0 0 0.181">
        <inertial pos="0 0 0" mass="7.4" diaginertia="0.03 0.03 0.02"/>
        <joint name="pan" axis="0 0 1" range="-6.2832 6.2832"/>
        <body name="upper_arm_link" pos="0 0.176 0" quat="1 0 1 0">
          <inertial pos="0 0 0.3" mass="12.9" diaginertia="0.4 0.4 0.03"/>
          <joint name="lift"/>
          <geom fromto="0 0 0 0 0 0.613"/>
          <body name="forearm_link" pos="0 -0.137 0.613">
            <inertial pos="0 0 0.28" mass="3.9" diaginertia="0.1 0.1 0.01"/>
            <joint name="elbow" range="-3.1416 3.1416"/>
            <geom fromto="0 0 0 0 0 0.571"/>
            <body name="wrist_1_link" pos="0 0 0.571" quat="1 0 1 0">
              <inertial pos="0 0.13 0" mass="1.96" diaginertia="0.005 0.005 0.004"/>
              <joint name="wrist1"/>
              <body name="wrist_2_link" pos="0 0.135 0">
                <inertial pos="0 0 0.12" mass="1.96" diaginertia="0.005 0.005 0.004"/>
                <joint name="wrist2" axis="0 0 1"/>
                <body name="wrist_3_link" pos="0 0 0.12">
                  <inertial pos="0 0.09 0" mass="0.2" diaginertia="0.0003 0.0003 0.0003"/>
                  <joint name="wrist3"/>
                  <site name="attachment_site" pos="0 0.117 0" quat="-1 1 0 0"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    {acts}
  </actuator>
</mujoco>
"""
