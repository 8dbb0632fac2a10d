<?xml version="1.0"?>
<!--
  The project's MAVLink dialect: common (with SET_ATTITUDE_TARGET's upstream thrust_body extension,
  see links/mavlink/dialect.py) plus two messages for fully actuated vehicles that no standard
  message covers. Frames as MAVLink's: body FRD, local NED.
-->
<mavlink>
  <include>common.xml</include>
  <dialect>54</dialect>
  <messages>
    <message id="54000" name="BODY_WRENCH_SETPOINT">
      <description>Body wrench setpoint for a fully actuated vehicle: force [N] and torque [N.m] about the body origin, in body FRD axes. The vehicle allocates it to its actuators; it is an offboard setpoint like SET_ATTITUDE_TARGET (the same offboard rules and timeouts apply).</description>
      <field type="uint32_t" name="time_boot_ms" units="ms">Timestamp (time since system boot of the sender).</field>
      <field type="uint8_t" name="target_system">System ID</field>
      <field type="uint8_t" name="target_component">Component ID</field>
      <field type="float[3]" name="force">Force, body FRD [N].</field>
      <field type="float[3]" name="torque">Torque about the body origin, body FRD [N.m].</field>
    </message>
    <message id="54001" name="TOOL_WRENCH">
      <description>Wrench the environment exerts on the vehicle's tool, from its force/torque sensor after tool gravity and inertia compensation: force [N] and torque [N.m] about the tool tip, in body FRD axes.</description>
      <field type="uint64_t" name="time_usec" units="us">Timestamp (time since system boot).</field>
      <field type="float[3]" name="force">Force on the tool, body FRD [N].</field>
      <field type="float[3]" name="torque">Torque about the tool tip, body FRD [N.m].</field>
    </message>
  </messages>
</mavlink>
