<?xml version="1.0"?>
<!--
  ardupilot_subset.xml - the ArduPilot-dialect messages mavftc decodes, copied unchanged
  (names, ids, field names, types and order) from ardupilotmega.xml as bundled with
  pymavlink 2.4.x, so that their CRC_EXTRA is ArduPilot's and a frame from an ArduPilot
  autopilot decodes here exactly as in pymavlink/MAVProxy with the ardupilotmega dialect.
  Nothing here is allocated by mavftc: these ids belong to ardupilotmega.xml.

  EKF_STATUS_REPORT (193): the EKF's health flags (flight-phase gate).
  PID_TUNING (194): the rate controllers' desired and achieved rates. The XML gives no units;
    ArduPlane's roll/pitch/yaw controllers fill desired/achieved in deg/s (checked on
    ArduPlane SITL: PID_TUNING roll achieved = ATTITUDE.rollspeed x 180/pi).
-->
<mavlink>
  <enums>
    <enum name="EKF_STATUS_FLAGS" bitmask="true">
      <description>Flags in EKF_STATUS message.</description>
      <entry value="1" name="EKF_ATTITUDE">
        <description>Set if EKF's attitude estimate is good.</description>
      </entry>
      <entry value="2" name="EKF_VELOCITY_HORIZ">
        <description>Set if EKF's horizontal velocity estimate is good.</description>
      </entry>
      <entry value="4" name="EKF_VELOCITY_VERT">
        <description>Set if EKF's vertical velocity estimate is good.</description>
      </entry>
      <entry value="8" name="EKF_POS_HORIZ_REL">
        <description>Set if EKF's horizontal position (relative) estimate is good.</description>
      </entry>
      <entry value="16" name="EKF_POS_HORIZ_ABS">
        <description>Set if EKF's horizontal position (absolute) estimate is good.</description>
      </entry>
      <entry value="32" name="EKF_POS_VERT_ABS">
        <description>Set if EKF's vertical position (absolute) estimate is good.</description>
      </entry>
      <entry value="64" name="EKF_POS_VERT_AGL">
        <description>Set if EKF's vertical position (above ground) estimate is good.</description>
      </entry>
      <entry value="128" name="EKF_CONST_POS_MODE">
        <description>EKF is in constant position mode and does not know it's absolute or relative position.</description>
      </entry>
      <entry value="256" name="EKF_PRED_POS_HORIZ_REL">
        <description>Set if EKF's predicted horizontal position (relative) estimate is good.</description>
      </entry>
      <entry value="512" name="EKF_PRED_POS_HORIZ_ABS">
        <description>Set if EKF's predicted horizontal position (absolute) estimate is good.</description>
      </entry>
      <entry value="32768" name="EKF_GPS_GLITCHING">
        <description>Set if EKF believes the GPS input data is faulty.</description>
      </entry>
      <entry value="1024" name="EKF_UNINITIALIZED">
        <description>Set if EKF has never been healthy.</description>
      </entry>
    </enum>
    <enum name="PID_TUNING_AXIS">
      <entry value="1" name="PID_TUNING_ROLL"/>
      <entry value="2" name="PID_TUNING_PITCH"/>
      <entry value="3" name="PID_TUNING_YAW"/>
      <entry value="4" name="PID_TUNING_ACCZ"/>
      <entry value="5" name="PID_TUNING_STEER"/>
      <entry value="6" name="PID_TUNING_LANDING"/>
      <entry value="7" name="PID_TUNING_WHEEL_LEFT">
        <description>Left wheel rate.</description>
      </entry>
      <entry value="8" name="PID_TUNING_WHEEL_RIGHT">
        <description>Right wheel rate.</description>
      </entry>
      <entry value="9" name="PID_TUNING_SAIL_HEEL">
        <description>Sailboat heel to mainsail.</description>
      </entry>
      <entry value="10" name="PID_TUNING_VEL_NORTH">
        <description>Velocity north.</description>
      </entry>
      <entry value="11" name="PID_TUNING_VEL_EAST">
        <description>Velocity east.</description>
      </entry>
      <entry value="12" name="PID_TUNING_VEL_DOWN">
        <description>Velocity down.</description>
      </entry>
      <entry value="13" name="PID_TUNING_POS_NORTH">
        <description>Position north.</description>
      </entry>
      <entry value="14" name="PID_TUNING_POS_EAST">
        <description>Position east.</description>
      </entry>
      <entry value="15" name="PID_TUNING_POS_DOWN">
        <description>Position down.</description>
      </entry>
      <entry value="16" name="PID_TUNING_YAW_ANGLE">
        <description>Yaw angle.</description>
      </entry>
    </enum>
  </enums>
  <messages>
    <message id="193" name="EKF_STATUS_REPORT">
      <description>EKF Status message including flags and variances.</description>
      <field type="uint16_t" name="flags" enum="EKF_STATUS_FLAGS">Flags.</field>
      <!-- supported flags see EKF_STATUS_FLAGS enum -->
      <field type="float" name="velocity_variance">Velocity variance.</field>
      <!-- below 0.5 is good, 0.5~0.79 is warning, 0.8 or higher is bad -->
      <field type="float" name="pos_horiz_variance">Horizontal Position variance.</field>
      <field type="float" name="pos_vert_variance">Vertical Position variance.</field>
      <field type="float" name="compass_variance">Compass variance.</field>
      <field type="float" name="terrain_alt_variance">Terrain Altitude variance.</field>
      <extensions/>
      <field type="float" name="airspeed_variance">Airspeed variance.</field>
    </message>
    <message id="194" name="PID_TUNING">
      <description>PID tuning information.</description>
      <field type="uint8_t" name="axis" enum="PID_TUNING_AXIS" instance="true">Axis.</field>
      <field type="float" name="desired">Desired rate.</field>
      <field type="float" name="achieved">Achieved rate.</field>
      <field type="float" name="FF">FF component.</field>
      <field type="float" name="P">P component.</field>
      <field type="float" name="I">I component.</field>
      <field type="float" name="D">D component.</field>
      <extensions/>
      <field type="float" name="SRate">Slew rate.</field>
      <field type="float" name="PDmod">P/D oscillation modifier.</field>
    </message>
  </messages>
</mavlink>
