<mujoco model="ur10e">
  <compiler angle="radian" autolimits="true" />
  <option timestep="0.0005" integrator="implicitfast" />
  <default>
    <default class="ur10e">
      <geom contype="2" conaffinity="5" group="2" />
      <joint type="hinge" axis="0 0 1" actuatorgravcomp="true" />
      <site group="4" size="0.005" />
    </default>
  </default>
  <asset>
    <material name="ur_link" rgba="0.78 0.80 0.82 1" specular="0.5" />
    <material name="ur_joint" rgba="0.36 0.52 0.66 1" specular="0.5" />
    <material name="ur_flange" rgba="0.15 0.15 0.16 1" />
  </asset>
  <worldbody>
    <light pos="0 0 3" dir="0 0 -1" directional="true" />
    <body name="base" childclass="ur10e">
      <geom name="base" type="cylinder" fromto="0 0 0 0 0 0.10045" size="0.095" material="ur_joint" />
      <site name="base" />
      <body name="shoulder_link" pos="0 0 0" gravcomp="1">
        <inertial pos="0.021 -0.027 0.1807" mass="7.369" diaginertia="0.0251636381719 0.0251636381719 0.0207253125" />
        <joint name="shoulder_pan_joint" range="-6.283185307179586 6.283185307179586" actuatorfrcrange="-330 330" armature="0.33" damping="6.6" />
        <geom name="shoulder_link_j1" type="cylinder" fromto="0 0 0.10045 0 0 0.1807" size="0.075" material="ur_joint" />
        <geom name="shoulder_link_j2" type="cylinder" fromto="0 0.075 0.1807 0 -0.23 0.1807" size="0.075" material="ur_joint" />
        <body name="upper_arm_link" pos="0 0 0.1807" quat="0.7071067811865476 0.7071067811865475 0 0" gravcomp="1">
          <inertial pos="-0.2327 0 0.158" mass="13.051" diaginertia="0.019028358 0.417794365316 0.417794365316" />
          <joint name="shoulder_lift_joint" range="-6.283185307179586 6.283185307179586" actuatorfrcrange="-330 330" armature="0.33" damping="6.6" />
          <geom name="upper_arm_link_tube" type="cylinder" fromto="0 0 0.176 -0.6127 0 0.176" size="0.054" material="ur_link" />
          <geom name="upper_arm_link_j3" type="cylinder" fromto="-0.6127 0 -0.004 -0.6127 0 0.23" size="0.0625" material="ur_joint" />
          <body name="forearm_link" pos="-0.6127 0 0" gravcomp="1">
            <inertial pos="-0.33155 0 0.068" mass="3.989" diaginertia="0.0036878305 0.110434269131 0.110434269131" />
            <joint name="elbow_joint" range="-3.141592653589793 3.141592653589793" actuatorfrcrange="-150 150" armature="0.15" damping="3" />
            <geom name="forearm_link_tube" type="cylinder" fromto="0 0 0.039 -0.57155 0 0.039" size="0.043" material="ur_link" />
            <geom name="forearm_link_j4" type="cylinder" fromto="-0.57155 0 -0.004 -0.57155 0 0.17415" size="0.0475" material="ur_joint" />
            <body name="wrist_1_link" pos="-0.57155 0 0" gravcomp="1">
              <inertial pos="0 -0.018 0.18115" mass="2.1" diaginertia="0.0060855851875 0.0023690625 0.0060855851875" />
              <joint name="wrist_1_joint" range="-6.283185307179586 6.283185307179586" actuatorfrcrange="-54 54" armature="0.054" damping="1.08" />
              <geom name="wrist_1_link_j5" type="cylinder" fromto="0 0.0475 0.17415 0 -0.11985 0.17415" size="0.0475" material="ur_joint" />
              <body name="wrist_2_link" pos="0 0 0.17415" quat="0.7071067811865476 0.7071067811865475 0 0" gravcomp="1">
                <inertial pos="0 0.018 0.11285" mass="1.98" diaginertia="0.0055573901625 0.0022336875 0.0055573901625" />
                <joint name="wrist_2_joint" range="-6.283185307179586 6.283185307179586" actuatorfrcrange="-54 54" armature="0.054" damping="1.08" />
                <geom name="wrist_2_link_j6" type="cylinder" fromto="0 -0.0475 0.11985 0 0.10855 0.11985" size="0.0475" material="ur_joint" />
                <body name="wrist_3_link" pos="0 0 0.11985" quat="0.7071067811865476 -0.7071067811865475 0 0" gravcomp="1">
                  <inertial pos="0 0 0.09055" mass="0.615" diaginertia="0.0008094296875 0.0008094296875 0.000693796875" />
                  <joint name="wrist_3_joint" range="-6.283185307179586 6.283185307179586" actuatorfrcrange="-54 54" armature="0.054" damping="1.08" />
                  <geom name="wrist_3_link_flange" type="cylinder" fromto="0 0 0.10855 0 0 0.11655" size="0.0315" material="ur_flange" />
                  <site name="flange" pos="0 0 0.11655" />
                  <site name="tcp" pos="0 0 0.11655" quat="1 0 0 0" />
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <general name="shoulder_pan_joint_ref" joint="shoulder_pan_joint" dyntype="integrator" gaintype="fixed" biastype="affine" gainprm="819079.205215" biasprm="0 -819079.205215 0" actrange="-6.283185307179586 6.283185307179586" actearly="true" ctrlrange="-2.0943951023931953 2.0943951023931953" />
    <velocity name="shoulder_pan_joint_vel" joint="shoulder_pan_joint" kv="6552.63364172" ctrlrange="-2.0943951023931953 2.0943951023931953" />
    <general name="shoulder_lift_joint_ref" joint="shoulder_lift_joint" dyntype="integrator" gaintype="fixed" biastype="affine" gainprm="784515.399802" biasprm="0 -784515.399802 0" actrange="-6.283185307179586 6.283185307179586" actearly="true" ctrlrange="-2.0943951023931953 2.0943951023931953" />
    <velocity name="shoulder_lift_joint_vel" joint="shoulder_lift_joint" kv="6276.12319841" ctrlrange="-2.0943951023931953 2.0943951023931953" />
    <general name="elbow_joint_ref" joint="elbow_joint" dyntype="integrator" gaintype="fixed" biastype="affine" gainprm="166774.253702" biasprm="0 -166774.253702 0" actrange="-3.141592653589793 3.141592653589793" actearly="true" ctrlrange="-3.141592653589793 3.141592653589793" />
    <velocity name="elbow_joint_vel" joint="elbow_joint" kv="1334.19402961" ctrlrange="-3.141592653589793 3.141592653589793" />
    <general name="wrist_1_joint_ref" joint="wrist_1_joint" dyntype="integrator" gaintype="fixed" biastype="affine" gainprm="6679.14452891" biasprm="0 -6679.14452891 0" actrange="-6.283185307179586 6.283185307179586" actearly="true" ctrlrange="-3.141592653589793 3.141592653589793" />
    <velocity name="wrist_1_joint_vel" joint="wrist_1_joint" kv="53.4331562313" ctrlrange="-3.141592653589793 3.141592653589793" />
    <general name="wrist_2_joint_ref" joint="wrist_2_joint" dyntype="integrator" gaintype="fixed" biastype="affine" gainprm="4128.18193047" biasprm="0 -4128.18193047 0" actrange="-6.283185307179586 6.283185307179586" actearly="true" ctrlrange="-3.141592653589793 3.141592653589793" />
    <velocity name="wrist_2_joint_vel" joint="wrist_2_joint" kv="33.0254554438" ctrlrange="-3.141592653589793 3.141592653589793" />
    <general name="wrist_3_joint_ref" joint="wrist_3_joint" dyntype="integrator" gaintype="fixed" biastype="affine" gainprm="3418.36230469" biasprm="0 -3418.36230469 0" actrange="-6.283185307179586 6.283185307179586" actearly="true" ctrlrange="-3.141592653589793 3.141592653589793" />
    <velocity name="wrist_3_joint_vel" joint="wrist_3_joint" kv="27.3468984375" ctrlrange="-3.141592653589793 3.141592653589793" />
  </actuator>
</mujoco>
