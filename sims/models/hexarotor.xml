<!--
  Fully actuated tilted-rotor hexarotor with a rigid probe: the one source of truth for MuJoCo
  (sims.hexarotor) and for the allocation geometry (platforms.hexarotor reads the rotor sites).

  Body frame FLU (x forward, z up), origin at the centre of mass. Six rotors at azimuth
  psi_i = 60 i deg on 0.27 m arms, each tilted about its arm axis by +30 deg (even i) or -30 deg
  (odd i): thrust axis n_i = cos(a) z - sin(a) e_t(psi_i), e_t the arm's tangential direction
  (in FRD this is PX4's (sin a sin psi, sin a cos psi, -cos a)). Even rotors spin CCW seen from
  above (reaction torque -k_m f n), odd rotors CW (+k_m f n), k_m = 0.016 m.
  Each rotor is a site-transmission actuator: force f along the site z axis and torque
  -/+k_m f about it, with first-order rotor dynamics (filter, 30 ms) and thrust in [0, 20] N:
  6 x 20 N x cos 30 deg = 104 N against 34.3 N of weight: thrust-to-weight 3.0 after the tilt loss, which
  leaves margin for a 20 deg tilted hover (the most loaded rotors then need 14.8 N).
  Mass 3.5 kg (airframe 3.4 kg + probe 0.1 kg), explicit inertia. The probe points forward along
  body x; its 6-axis F/T sensor sits at its base (site "ft_site"); its contact tip is the
  interaction frame "probe_tip", whose z axis points along the probe; the tip is a ball caster
  (a 10 mm ball in a socket) that rolls along surfaces. The ball collides with surfaces
  (contype 1), three landing-gear spheres with the floor (contype 2), nothing else.
  Angles in radians.
-->
<mujoco model="tilted_hexarotor">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" integrator="implicitfast" gravity="0 0 -9.81"/>

  <default>
    <default class="frame">
      <geom type="capsule" contype="0" conaffinity="0" rgba="0.3 0.3 0.3 1" mass="0"/>
    </default>
  </default>

  <worldbody>
    <body name="airframe" pos="0 0 1">
      <freejoint name="root"/>
      <inertial pos="0 0 0" mass="3.4" diaginertia="0.05 0.05 0.09"/>
      <geom class="frame" type="cylinder" size="0.09 0.03"/>
      <!-- landing gear: the only geoms besides the probe tip that collide (with the floor, group 2) -->
      <geom name="gear0" type="sphere" size="0.015" pos="0.12 0 -0.12" contype="2" conaffinity="2" mass="0" rgba="0.2 0.2 0.2 1"/>
      <geom name="gear1" type="sphere" size="0.015" pos="-0.06 0.1039 -0.12" contype="2" conaffinity="2" mass="0" rgba="0.2 0.2 0.2 1"/>
      <geom name="gear2" type="sphere" size="0.015" pos="-0.06 -0.1039 -0.12" contype="2" conaffinity="2" mass="0" rgba="0.2 0.2 0.2 1"/>
      <site name="rotor0" pos="0.270000 0.000000 0" quat="0.965925826 0.258819045 0.000000000 0.000000000" size="0.06 0.005" type="cylinder" rgba="0.2 0.6 0.9 0.5"/>
      <geom class="frame" fromto="0 0 0 0.270000 0.000000 0" size="0.012"/>
      <site name="rotor1" pos="0.135000 0.233827 0" quat="0.965925826 -0.129409523 -0.224143868 0.000000000" size="0.06 0.005" type="cylinder" rgba="0.9 0.5 0.2 0.5"/>
      <geom class="frame" fromto="0 0 0 0.135000 0.233827 0" size="0.012"/>
      <site name="rotor2" pos="-0.135000 0.233827 0" quat="0.965925826 -0.129409523 0.224143868 0.000000000" size="0.06 0.005" type="cylinder" rgba="0.2 0.6 0.9 0.5"/>
      <geom class="frame" fromto="0 0 0 -0.135000 0.233827 0" size="0.012"/>
      <site name="rotor3" pos="-0.270000 0.000000 0" quat="0.965925826 0.258819045 0.000000000 0.000000000" size="0.06 0.005" type="cylinder" rgba="0.9 0.5 0.2 0.5"/>
      <geom class="frame" fromto="0 0 0 -0.270000 0.000000 0" size="0.012"/>
      <site name="rotor4" pos="-0.135000 -0.233827 0" quat="0.965925826 -0.129409523 -0.224143868 0.000000000" size="0.06 0.005" type="cylinder" rgba="0.2 0.6 0.9 0.5"/>
      <geom class="frame" fromto="0 0 0 -0.135000 -0.233827 0" size="0.012"/>
      <site name="rotor5" pos="0.135000 -0.233827 0" quat="0.965925826 -0.129409523 0.224143868 0.000000000" size="0.06 0.005" type="cylinder" rgba="0.9 0.5 0.2 0.5"/>
      <geom class="frame" fromto="0 0 0 0.135000 -0.233827 0" size="0.012"/>
      <body name="probe" pos="0.15 0 0">
        <inertial pos="0.2 0 0" mass="0.1" diaginertia="0.00001 0.0014 0.0014"/>
        <site name="ft_site" pos="0 0 0"/>
        <geom class="frame" fromto="0 0 0 0.39 0 0" size="0.008" rgba="0.8 0.8 0.8 1"/>
        <site name="probe_tip" pos="0.41 0 0" quat="0.707106781 0 0.707106781 0"/>
        <!-- the tip is a ball caster: a 10 mm ball in a socket, so it rolls along a surface instead of dragging -->
        <body name="tip_ball" pos="0.40 0 0">
          <inertial pos="0 0 0" mass="0.005" diaginertia="2e-7 2e-7 2e-7"/>
          <joint name="tip_ball" type="ball" damping="1e-6"/>
          <geom name="probe_tip_geom" type="sphere" size="0.01" contype="1" conaffinity="1" rgba="0.9 0.2 0.2 1"/>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <general name="rotor0" site="rotor0" gear="0 0 1 0 0 -0.016" dyntype="filter" dynprm="0.03" ctrlrange="0 20"/>  <!-- CCW, tilt +30 deg -->
    <general name="rotor1" site="rotor1" gear="0 0 1 0 0 0.016" dyntype="filter" dynprm="0.03" ctrlrange="0 20"/>  <!-- CW, tilt -30 deg -->
    <general name="rotor2" site="rotor2" gear="0 0 1 0 0 -0.016" dyntype="filter" dynprm="0.03" ctrlrange="0 20"/>  <!-- CCW, tilt +30 deg -->
    <general name="rotor3" site="rotor3" gear="0 0 1 0 0 0.016" dyntype="filter" dynprm="0.03" ctrlrange="0 20"/>  <!-- CW, tilt -30 deg -->
    <general name="rotor4" site="rotor4" gear="0 0 1 0 0 -0.016" dyntype="filter" dynprm="0.03" ctrlrange="0 20"/>  <!-- CCW, tilt +30 deg -->
    <general name="rotor5" site="rotor5" gear="0 0 1 0 0 0.016" dyntype="filter" dynprm="0.03" ctrlrange="0 20"/>  <!-- CW, tilt -30 deg -->
  </actuator>

  <sensor>
    <force name="ft_force" site="ft_site"/>
    <torque name="ft_torque" site="ft_site"/>
  </sensor>
</mujoco>
