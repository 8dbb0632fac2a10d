<!--
  UR5e-like arm: the single source of truth for MuJoCo (sims.arm) and Pinocchio (platforms.arm,
  via pinocchio.buildModelFromMJCF).

  Kinematics from UR's published standard DH parameters of the UR5e
    d1 = 0.1625, a2 = -0.425, a3 = -0.3922, d4 = 0.1333, d5 = 0.0997, d6 = 0.0996 [m],
    alpha = (pi/2, 0, 0, pi/2, -pi/2, 0).
  Body i carries joint i (a hinge about its local z) and sits in DH frame {i-1}; its child is placed
  at Tz(d_i) Tx(a_i) Rx(alpha_i), so the tool flange is DH frame {6}.
  Masses from UR (3.761, 8.058, 2.846, 1.37, 1.3, 0.365 kg); centres of mass are UR's published
  values moved from DH frame {i} into body i. Every body has an explicit <inertial> (Pinocchio gives
  mass 0 to a body whose inertia would come from geoms only). Rotational inertias are slender-body
  estimates about the centre of mass, principal axes along the body axes.
  Torque limits 150, 150, 150, 28, 28, 28 N m (motor ctrlrange, forcelimited).
  The tool (0.2 kg) hangs from the flange through the 6-axis F/T sensor at site "ft_site"; its
  contact tip is site "tool_tip", 60 mm out along the flange z axis. Only the tool tip collides.
  Angles are in radians.
-->
<mujoco model="ur5e_like">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.0005" integrator="implicitfast" gravity="0 0 -9.81"/>

  <default>
    <default class="link">
      <geom type="capsule" contype="0" conaffinity="0" rgba="0.7 0.7 0.75 1"/>
    </default>
    <default class="big_joint">
      <joint axis="0 0 1" range="-6.2832 6.2832" armature="0.1" damping="1.0"/>
    </default>
    <default class="wrist_joint">
      <joint axis="0 0 1" range="-6.2832 6.2832" armature="0.02" damping="0.2"/>
    </default>
  </default>

  <worldbody>
    <body name="base" pos="0 0 0">
      <inertial pos="0 0 0.03" mass="4.0" diaginertia="0.00443 0.00443 0.0072"/>
      <geom class="link" type="cylinder" size="0.075 0.03" pos="0 0 0.03"/>
      <body name="shoulder_link" pos="0 0 0">
        <inertial pos="0 -0.00193 0.13689" mass="3.761" diaginertia="0.0102 0.0102 0.00666"/>
        <joint name="shoulder_pan" class="big_joint"/>
        <geom class="link" fromto="0 0 0.06 0 0 0.1625" size="0.06"/>
        <body name="upper_arm_link" pos="0 0 0.1625" quat="0.70710678 0.70710678 0 0">
          <inertial pos="-0.2125 0 0.11336" mass="8.058" diaginertia="0.0151 0.1338 0.1338"/>
          <joint name="shoulder_lift" class="big_joint"/>
          <geom class="link" fromto="0 0 0.13 -0.425 0 0.13" size="0.055"/>
          <body name="forearm_link" pos="-0.425 0 0">
            <inertial pos="-0.2422 0 0.0265" mass="2.846" diaginertia="0.004 0.0364 0.0364"/>
            <joint name="elbow" class="big_joint"/>
            <geom class="link" fromto="0 0 0.02 -0.3922 0 0.02" size="0.04"/>
            <body name="wrist_1_link" pos="-0.3922 0 0">
              <inertial pos="0 -0.01634 0.1315" mass="1.37" diaginertia="0.00272 0.00272 0.0025"/>
              <joint name="wrist_1" class="wrist_joint"/>
              <geom class="link" fromto="0 0 0.03 0 0 0.1333" size="0.04"/>
              <body name="wrist_2_link" pos="0 0 0.1333" quat="0.70710678 0.70710678 0 0">
                <inertial pos="0 0.01634 0.0979" mass="1.3" diaginertia="0.00255 0.00255 0.0024"/>
                <joint name="wrist_2" class="wrist_joint"/>
                <geom class="link" fromto="0 0 0.02 0 0 0.0997" size="0.04"/>
                <body name="wrist_3_link" pos="0 0 0.0997" quat="0.70710678 -0.70710678 0 0">
                  <inertial pos="0 0 0.09844" mass="0.365" diaginertia="0.0002 0.0002 0.0003"/>
                  <joint name="wrist_3" class="wrist_joint"/>
                  <geom class="link" fromto="0 0 0.06 0 0 0.0996" size="0.035"/>
                  <site name="flange" pos="0 0 0.0996"/>
                  <body name="tool" pos="0 0 0.0996">
                    <inertial pos="0 0 0.03" mass="0.2" diaginertia="0.0001 0.0001 0.00005"/>
                    <site name="ft_site" pos="0 0 0"/>
                    <geom class="link" type="cylinder" size="0.015 0.02" pos="0 0 0.02"/>
                    <geom name="tool_tip_geom" type="sphere" size="0.01" pos="0 0 0.05" contype="1" conaffinity="1" friction="0.2 0.005 0.0001" rgba="0.9 0.3 0.2 1"/>
                    <site name="tool_tip" pos="0 0 0.06"/>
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
    <motor name="shoulder_pan" joint="shoulder_pan" ctrlrange="-150 150"/>
    <motor name="shoulder_lift" joint="shoulder_lift" ctrlrange="-150 150"/>
    <motor name="elbow" joint="elbow" ctrlrange="-150 150"/>
    <motor name="wrist_1" joint="wrist_1" ctrlrange="-28 28"/>
    <motor name="wrist_2" joint="wrist_2" ctrlrange="-28 28"/>
    <motor name="wrist_3" joint="wrist_3" ctrlrange="-28 28"/>
  </actuator>

  <sensor>
    <force name="ft_force" site="ft_site"/>
    <torque name="ft_torque" site="ft_site"/>
  </sensor>
</mujoco>
