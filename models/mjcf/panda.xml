<mujoco model="panda">
  <compiler angle="radian" autolimits="true" />
  <option timestep="0.0005" integrator="implicitfast" />
  <default>
    <default class="panda">
      <geom contype="2" conaffinity="5" group="2" />
      <joint type="hinge" axis="0 0 1" actuatorgravcomp="true" />
      <site group="4" size="0.005" />
    </default>
  </default>
  <asset>
    <material name="arm_link" rgba="0.92 0.92 0.93 1" specular="0.5" />
    <material name="arm_joint" rgba="0.3 0.3 0.32 1" specular="0.5" />
    <material name="arm_flange" rgba="0.15 0.15 0.16 1" />
  </asset>
  <worldbody>
    <light pos="0 0 3" dir="0 0 -1" directional="true" />
    <body name="base" childclass="panda">
      <geom name="base_foot" type="cylinder" fromto="0 0 0 0 0 0.1665" size="0.075" material="arm_joint" />
      <site name="base" />
      <body name="link1" pos="0 0 0.333" gravcomp="1">
        <inertial pos="0.003875 0.002081 -0.04762" mass="4.970684" fullinertia="0.0212362159898 0.0212893280665 0.00752843159267 -4.00829744405e-05 0.000163033880495 8.75544529832e-05" />
        <joint name="joint1" range="-2.8973 2.8973" actuatorfrcrange="-87 87" armature="0.087" damping="1.74" />
        <geom name="link1_d" type="cylinder" fromto="0 0 -0.1665 0 0 0" size="0.048" material="arm_link" />
        <geom name="link1_housing" type="cylinder" fromto="0 0 -0.06 0 0 0.06" size="0.06" material="arm_joint" />
        <body name="link2" pos="0 0 0" quat="0.7071067811865476 -0.7071067811865475 0 0" gravcomp="1">
          <inertial pos="-0.003141 -0.02872 0.003495" mass="0.646926" fullinertia="0.00190005622402 0.00137282931219 0.00170445870169 -5.83588839355e-05 7.10182100817e-06 6.49361029464e-05" />
          <joint name="joint2" range="-1.7628 1.7628" actuatorfrcrange="-87 87" armature="0.087" damping="1.74" />
          <geom name="link2_housing" type="cylinder" fromto="0 0 -0.06 0 0 0.06" size="0.06" material="arm_joint" />
          <body name="link3" pos="0 -0.316 1.934941942652818e-17" quat="0.7071067811865476 0.7071067811865475 0 0" gravcomp="1">
            <inertial pos="0.027518 0.039252 -0.066502" mass="3.228604" fullinertia="0.0443123344162 0.0415203009709 0.0115454765913 -0.00275136865783 -0.00290823463688 -0.00236975492146" />
            <joint name="joint3" range="-2.8973 2.8973" actuatorfrcrange="-87 87" armature="0.087" damping="1.74" />
            <geom name="link3_d" type="cylinder" fromto="0 0 -0.316 0 0 0" size="0.048" material="arm_link" />
            <geom name="link3_housing" type="cylinder" fromto="0 0 -0.06 0 0 0.06" size="0.06" material="arm_joint" />
            <geom name="link3_a" type="cylinder" fromto="0 0 0 0.0825 0 0" size="0.048" material="arm_link" />
            <body name="link4" pos="0.0825 0 0" quat="0.7071067811865476 0.7071067811865475 0 0" gravcomp="1">
              <inertial pos="-0.05317 0.104419 0.027454" mass="3.587895" fullinertia="0.0483195561659 0.0163895274397 0.0520577679428 0.0151977626144 0.00399581852743 -0.0102854875774" />
              <joint name="joint4" range="-3.0718 -0.0698" actuatorfrcrange="-87 87" armature="0.087" damping="1.74" />
              <geom name="link4_housing" type="cylinder" fromto="0 0 -0.06 0 0 0.06" size="0.06" material="arm_joint" />
              <geom name="link4_a" type="cylinder" fromto="0 0 0 -0.0825 0 0" size="0.048" material="arm_link" />
              <body name="link5" pos="-0.0825 0.384 2.3513218543629182e-17" quat="0.7071067811865476 -0.7071067811865475 0 0" gravcomp="1">
                <inertial pos="-0.011953 0.041065 -0.038437" mass="1.225946" fullinertia="0.0367938073824 0.0349016087496 0.00283468216807 0.000601755526673 0.00160505522468 -0.00551423013483" />
                <joint name="joint5" range="-2.8973 2.8973" actuatorfrcrange="-12 12" armature="0.012" damping="0.24" />
                <geom name="link5_d" type="cylinder" fromto="0 0 -0.384 0 0 0" size="0.0292520788718" material="arm_link" />
                <geom name="link5_housing" type="cylinder" fromto="0 0 -0.0365650985897 0 0 0.0365650985897" size="0.0365650985897" material="arm_joint" />
                <body name="link6" pos="0 0 0" quat="0.7071067811865476 0.7071067811865475 0 0" gravcomp="1">
                  <inertial pos="0.060149 -0.014117 -0.010517" mass="1.666555" fullinertia="0.00156095938602 0.00513692981951 0.0051798262252 0.000964735491367 0.000718716665206 -0.000247430902685" />
                  <joint name="joint6" range="-0.0175 3.7525" actuatorfrcrange="-12 12" armature="0.012" damping="0.24" />
                  <geom name="link6_housing" type="cylinder" fromto="0 0 -0.0365650985897 0 0 0.0365650985897" size="0.0365650985897" material="arm_joint" />
                  <geom name="link6_a" type="cylinder" fromto="0 0 0 0.088 0 0" size="0.0292520788718" material="arm_link" />
                  <body name="link7" pos="0.088 0 0" quat="0.7071067811865476 0.7071067811865475 0 0" gravcomp="1">
                    <inertial pos="0.010517 -0.004252 0.061597" mass="0.735522" fullinertia="0.00216014437696 0.00222820059844 0.000499093974817 3.28912816842e-05 -0.00025234585324 0.000102022874201" />
                    <joint name="joint7" range="-2.8973 2.8973" actuatorfrcrange="-12 12" armature="0.012" damping="0.24" />
                    <geom name="link7_housing" type="cylinder" fromto="0 0 -0.0365650985897 0 0 0.0365650985897" size="0.0365650985897" material="arm_joint" />
                    <geom name="link7_tube" type="cylinder" fromto="0 0 0 0 0 0.107" size="0.0292520788718" material="arm_link" />
                    <geom name="link7_flange" type="cylinder" fromto="0 0 0.099 0 0 0.107" size="0.0315" material="arm_flange" />
                    <site name="flange" pos="0 0 0.107" />
                    <site name="tcp" pos="0 0 0.107" />
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <general name="joint1_ref" joint="joint1" dyntype="integrator" gaintype="fixed" biastype="affine" gainprm="203372.231456" biasprm="0 -203372.231456 0" actrange="-2.8973 2.8973" actearly="true" ctrlrange="-2.175 2.175" />
    <velocity name="joint1_vel" joint="joint1" kv="1626.97785165" ctrlrange="-2.175 2.175" />
    <general name="joint2_ref" joint="joint2" dyntype="integrator" gaintype="fixed" biastype="affine" gainprm="202888.561422" biasprm="0 -202888.561422 0" actrange="-1.7628 1.7628" actearly="true" ctrlrange="-2.175 2.175" />
    <velocity name="joint2_vel" joint="joint2" kv="1623.10849138" ctrlrange="-2.175 2.175" />
    <general name="joint3_ref" joint="joint3" dyntype="integrator" gaintype="fixed" biastype="affine" gainprm="82408.4272612" biasprm="0 -82408.4272612 0" actrange="-2.8973 2.8973" actearly="true" ctrlrange="-2.175 2.175" />
    <velocity name="joint3_vel" joint="joint3" kv="659.267418089" ctrlrange="-2.175 2.175" />
    <general name="joint4_ref" joint="joint4" dyntype="integrator" gaintype="fixed" biastype="affine" gainprm="58167.0061607" biasprm="0 -58167.0061607 0" actrange="-3.0718 -0.0698" actearly="true" ctrlrange="-2.175 2.175" />
    <velocity name="joint4_vel" joint="joint4" kv="465.336049286" ctrlrange="-2.175 2.175" />
    <general name="joint5_ref" joint="joint5" dyntype="integrator" gaintype="fixed" biastype="affine" gainprm="2468.62420836" biasprm="0 -2468.62420836 0" actrange="-2.8973 2.8973" actearly="true" ctrlrange="-2.61 2.61" />
    <velocity name="joint5_vel" joint="joint5" kv="19.7489936669" ctrlrange="-2.61 2.61" />
    <general name="joint6_ref" joint="joint6" dyntype="integrator" gaintype="fixed" biastype="affine" gainprm="2239.53548776" biasprm="0 -2239.53548776 0" actrange="-0.0175 3.7525" actearly="true" ctrlrange="-2.61 2.61" />
    <velocity name="joint6_vel" joint="joint6" kv="17.916283902" ctrlrange="-2.61 2.61" />
    <general name="joint7_ref" joint="joint7" dyntype="integrator" gaintype="fixed" biastype="affine" gainprm="787.109121386" biasprm="0 -787.109121386 0" actrange="-2.8973 2.8973" actearly="true" ctrlrange="-2.61 2.61" />
    <velocity name="joint7_vel" joint="joint7" kv="6.29687297109" ctrlrange="-2.61 2.61" />
  </actuator>
</mujoco>
