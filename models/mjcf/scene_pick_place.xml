<mujoco model="ur10e_pick_place">
  <compiler angle="radian" autolimits="true" />
  <option timestep="0.0005" integrator="implicitfast">
    <flag multiccd="enable" />
  </option>
  <visual>
    <global offwidth="1920" offheight="1080" />
    <quality shadowsize="2048" />
    <headlight ambient="0.3 0.3 0.3" diffuse="0.4 0.4 0.4" specular="0 0 0" />
  </visual>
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
    <texture name="sky" type="skybox" builtin="gradient" rgb1="0.55 0.68 0.8" rgb2="0.1 0.12 0.15" width="256" height="256" />
    <texture name="floor" type="2d" builtin="checker" rgb1="0.32 0.34 0.36" rgb2="0.26 0.28 0.3" width="512" height="512" />
    <material name="floor" texture="floor" texrepeat="8 8" reflectance="0.1" />
    <material name="table" rgba="0.62 0.5 0.38 1" />
    <material name="steel" rgba="0.45 0.47 0.5 1" specular="0.6" />
  </asset>
  <worldbody>
    <light name="key" pos="2.26830810657 -2.26830810657 4.53661621313" dir="-1 1 -2" directional="true" castshadow="true" diffuse="0.6 0.6 0.6" />
    <light name="fill" pos="-1.51220540438 1.51220540438 3.78051351094" dir="0.5 -0.5 -1" directional="true" castshadow="false" diffuse="0.3 0.3 0.3" />
    <geom name="floor" type="plane" size="0 0 0.05" material="floor" contype="1" conaffinity="6" />
    <geom name="table" type="box" pos="0 0 0.73" size="1.33537459372 1.33537459372 0.02" material="table" contype="1" conaffinity="6" />
    <geom name="table_leg_0" type="box" pos="1.25537459372 1.25537459372 0.355" size="0.04 0.04 0.355" material="steel" contype="1" conaffinity="6" />
    <geom name="table_leg_1" type="box" pos="1.25537459372 -1.25537459372 0.355" size="0.04 0.04 0.355" material="steel" contype="1" conaffinity="6" />
    <geom name="table_leg_2" type="box" pos="-1.25537459372 1.25537459372 0.355" size="0.04 0.04 0.355" material="steel" contype="1" conaffinity="6" />
    <geom name="table_leg_3" type="box" pos="-1.25537459372 -1.25537459372 0.355" size="0.04 0.04 0.355" material="steel" contype="1" conaffinity="6" />
    <geom name="pedestal" type="cylinder" fromto="0 0 0.75 0 0 0.85" size="0.14" material="steel" contype="1" conaffinity="6" />
    <camera name="cell" pos="1.29293562074 -2.15489270124 2.41342594482" xyaxes="0.857492925713 0.514495755428 0 -0.255339956118 0.42556659353 0.868155850801" fovy="45" />
    <body name="base" childclass="ur10e" pos="0 0 0.85">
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
                  <site name="tcp" pos="0 0 0.21155000000000002" quat="1 0 0 0" />
                  <body name="vacuum_gripper" pos="0 0 0.11655" gravcomp="1">
                    <geom name="vacuum_adapter" type="cylinder" fromto="0 0 0 0 0 0.04" size="0.032" mass="0.245" rgba="0.2 0.2 0.22 1" contype="2" conaffinity="5" />
                    <geom name="vacuum_stem" type="cylinder" fromto="0 0 0.04 0 0 0.075" size="0.008" mass="0.07" rgba="0.6 0.6 0.62 1" contype="2" conaffinity="5" />
                    <geom name="vacuum_cup" type="cylinder" fromto="0 0 0.075 0 0 0.095" size="0.02" mass="0.035" rgba="0.1 0.1 0.1 1" contype="2" conaffinity="5" />
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
    <body name="box_small" pos="0.55 0.35 0.775" quat="1 0 0 0">
      <freejoint name="box_small" />
      <geom name="box_small" type="box" size="0.025 0.025 0.025" mass="0.2" rgba="0.9 0.3 0.2 1" contype="4" conaffinity="7" />
    </body>
    <body name="box_medium" pos="0.7 0 0.78" quat="0.988771077936 0 0 0.149438132474">
      <freejoint name="box_medium" />
      <geom name="box_medium" type="box" size="0.04 0.04 0.03" mass="0.6" rgba="0.95 0.7 0.2 1" contype="4" conaffinity="7" />
    </body>
    <body name="box_large" pos="0.55 -0.35 0.8" quat="0.995004165278 0 0 -0.0998334166468">
      <freejoint name="box_large" />
      <geom name="box_large" type="box" size="0.06 0.04 0.05" mass="1.5" rgba="0.3 0.5 0.9 1" contype="4" conaffinity="7" />
    </body>
    <site name="target_a" type="box" pos="-0.55 0.35 0.75" quat="1 0 0 0" size="0.045 0.045 0.002" rgba="0.2 0.8 0.3 0.8" group="0" />
    <site name="target_b" type="box" pos="-0.7 0 0.75" quat="1 0 0 0" size="0.06 0.06 0.002" rgba="0.2 0.8 0.3 0.8" group="0" />
    <site name="target_c" type="box" pos="-0.55 -0.35 0.75" quat="1 0 0 0" size="0.08 0.06 0.002" rgba="0.2 0.8 0.3 0.8" group="0" />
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
  <equality>
    <weld name="grasp_box_small" body1="vacuum_gripper" body2="box_small" active="false" solref="0.004 1" />
    <weld name="grasp_box_medium" body1="vacuum_gripper" body2="box_medium" active="false" solref="0.004 1" />
    <weld name="grasp_box_large" body1="vacuum_gripper" body2="box_large" active="false" solref="0.004 1" />
  </equality>
</mujoco>
