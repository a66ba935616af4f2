<?xml version="1.0"?>
<!--
  mavftc.xml - MAVLink dialect of mavftc, the MAVLink fault-tolerance companion.

  It includes common.xml. common.xml, standard.xml and minimal.xml sit beside
  this file as unchanged copies of the definitions bundled with the Rust
  `mavlink` crate 0.21.0 (message_definitions/v1.0), so every tool builds the
  same set of messages and commands.

  ID BLOCK
    messages: 43000 - 43099
    commands: 44000 - 44099 (MAV_CMD values)

  Why these ranges: in the upstream all.xml bundled with mavlink 0.21.0, no
  dialect uses message ids 43000-49999. The taken blocks nearby are
  42000-42999 (icarous.xml messages), 50000-50099 (cubepilot.xml) and
  52000-52099 (csAirLink.xml). The MAV_CMD values 43000-43006 are already
  used (MAV_CMD_GUIDED_CHANGE_SPEED/_ALTITUDE/_HEADING and
  MAV_CMD_EXTERNAL_POSITION_ESTIMATE in common.xml,
  MAV_CMD_EXTERNAL_WIND_ESTIMATE and MAV_CMD_ESTIMATOR_SENSOR_ENABLE in
  development.xml, MAV_CMD_SET_HAGL in ardupilotmega.xml), and upstream is
  still adding to that run. So our commands start at 44000. No upstream
  dialect uses any MAV_CMD value from 44000 to 49999.

  Once an id, an enum value or a field layout has been published in a
  release, it is never renumbered or reused. Changes only add things:
  new ids from this block, new enum entries, or MAVLink 2 extension fields.

  CONVENTIONS
    Frame: every vector is in the vehicle body frame FRD (x forward,
      y right, z down). Indices 0,1,2 are the body angular-rate axes p (roll),
      q (pitch), r (yaw).
    Units go in units= attributes: rad/s, rad/s/s (angular acceleration,
      following the m/s/s convention), rad, us, s.
    Surface slots: up to 8 control surfaces, 0-based, in the order of the
      vehicle model's control-effectiveness matrix B. Unused slots are NaN
      (float) or 0 (flags).
    Element index (FTC_STATUS.blamed_element): 0-7 is a surface; 8+axis is a
      gyro axis (8=p, 9=q, 10=r); -1 means none.
-->
<mavlink>
  <include>common.xml</include>
  <include>ardupilot_subset.xml</include>
  <version>3</version>
  <dialect>0</dialect>
  <enums>
    <enum name="FTC_SUPERVISOR_STATE">
      <description>State of the mavftc fault supervisor.</description>
      <entry value="0" name="FTC_SUPERVISOR_STATE_NOMINAL">
        <description>No fault: the residual norm is below its threshold.</description>
      </entry>
      <entry value="1" name="FTC_SUPERVISOR_STATE_SUSPECT">
        <description>The residual is above its threshold, but not for long enough to confirm a fault.</description>
      </entry>
      <entry value="2" name="FTC_SUPERVISOR_STATE_CONFIRMED">
        <description>A fault has been confirmed, and compensation has not started yet.</description>
      </entry>
      <entry value="3" name="FTC_SUPERVISOR_STATE_COMPENSATING">
        <description>A fault has been confirmed and is being compensated, within the remaining control authority.</description>
      </entry>
      <entry value="4" name="FTC_SUPERVISOR_STATE_DEGRADED">
        <description>The fault is beyond the remaining control authority, so it cannot be fully compensated. Advise landing.</description>
      </entry>
    </enum>
    <enum name="FTC_FAULT_FLAGS" bitmask="true">
      <description>Detected fault classes (FTC_STATUS.fault_flags).</description>
      <entry value="1" name="FTC_FAULT_FLAGS_ACTUATOR">
        <description>Actuator (control surface) fault detected.</description>
      </entry>
      <entry value="2" name="FTC_FAULT_FLAGS_GYRO">
        <description>Rate gyro fault detected.</description>
      </entry>
      <entry value="4" name="FTC_FAULT_FLAGS_STUCK">
        <description>Surface stuck (locked in place).</description>
      </entry>
      <entry value="8" name="FTC_FAULT_FLAGS_HARDOVER">
        <description>Surface hard-over (driven to a deflection limit).</description>
      </entry>
      <entry value="16" name="FTC_FAULT_FLAGS_FLOAT">
        <description>Surface floating (no hinge moment; it follows the airflow).</description>
      </entry>
      <entry value="32" name="FTC_FAULT_FLAGS_LOSS_OF_EFFECTIVENESS">
        <description>Surface loss of effectiveness (partial).</description>
      </entry>
      <entry value="64" name="FTC_FAULT_FLAGS_GYRO_BIAS">
        <description>Gyro bias (constant offset).</description>
      </entry>
      <entry value="128" name="FTC_FAULT_FLAGS_GYRO_DRIFT">
        <description>Gyro drift (offset that grows over time).</description>
      </entry>
      <entry value="256" name="FTC_FAULT_FLAGS_GYRO_STUCK">
        <description>Gyro output stuck at a constant value.</description>
      </entry>
      <entry value="512" name="FTC_FAULT_FLAGS_GYRO_NOISE">
        <description>Gyro noise higher than its nominal level.</description>
      </entry>
      <entry value="1024" name="FTC_FAULT_FLAGS_ADDITIVE">
        <description>Additive moment fault (the term E f of the fault model) that is not attributed to one element.</description>
      </entry>
      <entry value="2048" name="FTC_FAULT_FLAGS_TELEMETRY_LOSS">
        <description>Telemetry from the autopilot is stale or lost.</description>
      </entry>
      <entry value="4096" name="FTC_FAULT_FLAGS_AUTHORITY_EXCEEDED">
        <description>The required compensation exceeds the remaining control authority (see FTC_SUPERVISOR_STATE_DEGRADED).</description>
      </entry>
    </enum>
    <enum name="FTC_OUTPUT_MODE">
      <description>What mavftc sends to the autopilot.</description>
      <entry value="0" name="FTC_OUTPUT_MODE_MONITOR">
        <description>Monitor only: detect and report, send no setpoints.</description>
      </entry>
      <entry value="1" name="FTC_OUTPUT_MODE_RATES">
        <description>Sends corrected body-rate setpoints (body FRD).</description>
      </entry>
      <entry value="2" name="FTC_OUTPUT_MODE_ATTITUDE">
        <description>Sends attitude setpoints (body FRD relative to the local frame).</description>
      </entry>
      <entry value="3" name="FTC_OUTPUT_MODE_INHIBITED">
        <description>An output mode is configured, but nothing is being sent right now (for example because telemetry is stale).</description>
      </entry>
    </enum>
    <enum name="FTC_SURFACE_HEALTH" bitmask="true">
      <description>Health of one control surface (FTC_ACTUATOR_HEALTH.health_flags).</description>
      <entry value="1" name="FTC_SURFACE_HEALTH_SUSPECT">
        <description>This surface is a candidate for the current fault.</description>
      </entry>
      <entry value="2" name="FTC_SURFACE_HEALTH_STUCK">
        <description>Stuck (locked in place); see FTC_ACTUATOR_HEALTH.stuck_position.</description>
      </entry>
      <entry value="4" name="FTC_SURFACE_HEALTH_HARDOVER">
        <description>Hard-over (at a deflection limit).</description>
      </entry>
      <entry value="8" name="FTC_SURFACE_HEALTH_FLOAT">
        <description>Floating.</description>
      </entry>
      <entry value="16" name="FTC_SURFACE_HEALTH_LOSS_OF_EFFECTIVENESS">
        <description>Loss of effectiveness; see FTC_ACTUATOR_HEALTH.effectiveness.</description>
      </entry>
      <entry value="32" name="FTC_SURFACE_HEALTH_BLAMED">
        <description>Isolated as the faulty element.</description>
      </entry>
    </enum>
    <enum name="FTC_SENSOR_FLAGS" bitmask="true">
      <description>Health of the rate gyro (FTC_SENSOR_HEALTH.flags). Axes are body FRD.</description>
      <entry value="1" name="FTC_SENSOR_FLAGS_BIAS_P">
        <description>Bias detected on the p (roll rate, body x) axis.</description>
      </entry>
      <entry value="2" name="FTC_SENSOR_FLAGS_BIAS_Q">
        <description>Bias detected on the q (pitch rate, body y) axis.</description>
      </entry>
      <entry value="4" name="FTC_SENSOR_FLAGS_BIAS_R">
        <description>Bias detected on the r (yaw rate, body z) axis.</description>
      </entry>
      <entry value="8" name="FTC_SENSOR_FLAGS_STUCK">
        <description>Gyro output stuck.</description>
      </entry>
      <entry value="16" name="FTC_SENSOR_FLAGS_NOISE">
        <description>Gyro noise higher than its nominal level.</description>
      </entry>
      <entry value="32" name="FTC_SENSOR_FLAGS_STALE">
        <description>Gyro data stale (no fresh samples).</description>
      </entry>
      <entry value="64" name="FTC_SENSOR_FLAGS_CORRECTED">
        <description>The estimated bias is being subtracted from the rates that mavftc uses (FTC_SENSOR_HEALTH.corrected_rates).</description>
      </entry>
    </enum>
    <enum name="FTC_FAULT_UNIT">
      <description>Which kind of element a fault is injected into.</description>
      <entry value="0" name="FTC_FAULT_UNIT_SURFACE">
        <description>A control surface (index = surface slot, 0-based).</description>
      </entry>
      <entry value="1" name="FTC_FAULT_UNIT_GYRO">
        <description>A rate-gyro axis (index = axis, 0=p, 1=q, 2=r, body FRD).</description>
      </entry>
      <entry value="2" name="FTC_FAULT_UNIT_ADDITIVE">
        <description>An additive body moment (the term E f of the fault model; index = body FRD axis, 0=p, 1=q, 2=r).</description>
      </entry>
    </enum>
    <enum name="FTC_FAULT_KIND">
      <description>Kind of injected fault.</description>
      <entry value="0" name="FTC_FAULT_KIND_NONE">
        <description>No fault.</description>
      </entry>
      <entry value="1" name="FTC_FAULT_KIND_STUCK">
        <description>Surface locked in place, at the deflection given by magnitude (rad).</description>
      </entry>
      <entry value="2" name="FTC_FAULT_KIND_HARDOVER">
        <description>Surface driven to a deflection limit, given by magnitude (rad, with sign).</description>
      </entry>
      <entry value="3" name="FTC_FAULT_KIND_FLOAT">
        <description>Surface floating (no hinge moment). Magnitude is unused.</description>
      </entry>
      <entry value="4" name="FTC_FAULT_KIND_LOSS_OF_EFFECTIVENESS">
        <description>Surface loss of effectiveness. Magnitude is the remaining effectiveness eta in [0,1].</description>
      </entry>
      <entry value="5" name="FTC_FAULT_KIND_BIAS">
        <description>Bias: surface bias/misalignment (magnitude in rad), or gyro bias (magnitude in rad/s).</description>
      </entry>
      <entry value="6" name="FTC_FAULT_KIND_GYRO_DRIFT">
        <description>Gyro drift. Magnitude is the drift rate in rad/s/s.</description>
      </entry>
      <entry value="7" name="FTC_FAULT_KIND_GYRO_SCALE">
        <description>Gyro scale-factor error. Magnitude is the scale factor (1 = nominal).</description>
      </entry>
      <entry value="8" name="FTC_FAULT_KIND_GYRO_STUCK">
        <description>Gyro output frozen at its value at onset. Magnitude is unused.</description>
      </entry>
      <entry value="9" name="FTC_FAULT_KIND_GYRO_NOISE">
        <description>Extra gyro noise. Magnitude is the standard deviation in rad/s.</description>
      </entry>
      <entry value="10" name="FTC_FAULT_KIND_ADDITIVE">
        <description>Additive body moment (E f). Magnitude is in rad/s/s, about the body FRD axis given by index.</description>
      </entry>
    </enum>
    <enum name="FTC_FAULT_PROFILE">
      <description>How an injected fault's magnitude evolves after onset.</description>
      <entry value="0" name="FTC_FAULT_PROFILE_STEP">
        <description>Full magnitude from onset on.</description>
      </entry>
      <entry value="1" name="FTC_FAULT_PROFILE_PULSE">
        <description>Pulse of full magnitude; its period (s) is given by the profile parameter.</description>
      </entry>
      <entry value="2" name="FTC_FAULT_PROFILE_OSCILLATORY">
        <description>Sinusoid of amplitude magnitude, at angular frequency omega (rad/s) given by the profile parameter.</description>
      </entry>
      <entry value="3" name="FTC_FAULT_PROFILE_TRIANGULAR">
        <description>Triangle wave of amplitude magnitude.</description>
      </entry>
      <entry value="4" name="FTC_FAULT_PROFILE_SIGMOIDAL">
        <description>Sigmoid rise to magnitude, with steepness omega (rad/s) given by the profile parameter.</description>
      </entry>
      <entry value="5" name="FTC_FAULT_PROFILE_INCIPIENT">
        <description>Slow (incipient) rise toward magnitude, at rate omega (rad/s) given by the profile parameter.</description>
      </entry>
      <entry value="6" name="FTC_FAULT_PROFILE_INTERMITTENT">
        <description>Full magnitude that switches on and off, with period (s) given by the profile parameter.</description>
      </entry>
    </enum>
    <!-- mavftc commands: 44000-44099 (43000-43006 are already used upstream, see the top of this file). -->
    <enum name="MAV_CMD">
      <entry value="44000" name="MAV_CMD_FTC_INJECT_FAULT" hasLocation="false" isDestination="false">
        <description>Inject one fault (used with the mavftc built-in SITL). It adds to the faults already injected. The built-in SITL reports the injected faults in FTC_FAULT_TRUTH.</description>
        <param index="1" label="Unit" enum="FTC_FAULT_UNIT" minValue="0" maxValue="2" increment="1">Kind of element that fails (FTC_FAULT_UNIT).</param>
        <param index="2" label="Index" minValue="0" maxValue="7" increment="1">Element index: surface slot (0-based) for a surface, or body FRD axis (0=p, 1=q, 2=r) for a gyro or additive fault.</param>
        <param index="3" label="Kind" enum="FTC_FAULT_KIND" minValue="0" maxValue="10" increment="1">Fault kind (FTC_FAULT_KIND).</param>
        <param index="4" label="Magnitude">Depends on the kind: effectiveness eta in [0,1] for loss of effectiveness; deflection angle in rad for stuck, hard-over and surface bias; rad/s for gyro bias; rad/s/s for gyro drift and additive; scale factor for gyro scale; noise standard deviation in rad/s for gyro noise. Surface angles are deflections in the surface's own sign convention; gyro values are about the body FRD axis given by Index.</param>
        <param index="5" label="Profile" enum="FTC_FAULT_PROFILE" minValue="0" maxValue="6" increment="1">How the magnitude evolves over time (FTC_FAULT_PROFILE).</param>
        <param index="6" label="Onset delay" units="s" minValue="0">Delay from receipt of this command to fault onset (greater than or equal to 0).</param>
        <param index="7" label="Profile parameter">Depends on the profile: omega in rad/s for incipient, sigmoidal and oscillatory; period in s for pulse and intermittent. 0: use the default.</param>
      </entry>
      <entry value="44001" name="MAV_CMD_FTC_CLEAR_FAULTS" hasLocation="false" isDestination="false">
        <description>Clear every fault injected with MAV_CMD_FTC_INJECT_FAULT. Takes no parameters.</description>
      </entry>
    </enum>
  </enums>
  <messages>
    <message id="43000" name="FTC_STATUS">
      <description>Fault detection and compensation status from mavftc, for one telemetry sample. Vectors are in body FRD (p, q, r).</description>
      <field type="uint64_t" name="time_usec" units="us">Timestamp of the telemetry sample this estimate is for, in autopilot time since boot.</field>
      <field type="float[3]" name="fault_estimate" units="rad/s/s">Estimated additive fault f-hat, as angular acceleration about the body FRD p, q, r axes.</field>
      <field type="float[3]" name="residual" units="rad/s">Observer output error y-hat - y on the body FRD angular rates p, q, r.</field>
      <field type="float" name="residual_norm" units="rad/s">Euclidean norm of residual (body FRD p, q, r).</field>
      <field type="float" name="residual_threshold" units="rad/s">Detection threshold on residual_norm (body FRD p, q, r) in force for this sample; +Inf while the detector is not armed yet (diagnosis.arm_s after start or after an estimator reset).</field>
      <field type="uint32_t" name="fault_flags" enum="FTC_FAULT_FLAGS" display="bitmask">Detected fault classes. Gyro classes refer to body FRD axes.</field>
      <field type="uint8_t" name="state" enum="FTC_SUPERVISOR_STATE">Supervisor state (no frame).</field>
      <field type="uint8_t" name="output_mode" enum="FTC_OUTPUT_MODE">Output mode in effect; this says whether the rate setpoints in FTC_CONTROL were sent (body FRD).</field>
      <field type="int8_t" name="blamed_element" invalid="-1">Isolated faulty element: 0-7 is a surface slot; 8+axis is a gyro axis (8=p, 9=q, 10=r, body FRD); -1 means none.</field>
    </message>
    <message id="43001" name="FTC_ACTUATOR_HEALTH">
      <description>Estimated health of each control surface. Slots follow the vehicle model's surface order (0-based).</description>
      <field type="uint64_t" name="time_usec" units="us">Timestamp of the telemetry sample this estimate is for, in autopilot time since boot.</field>
      <field type="float[8]" name="effectiveness" invalid="[NaN]">Estimated effectiveness of each surface, 0 (none) to 1 (nominal), as a fraction of its nominal column of the body FRD control-effectiveness matrix. NaN: unused slot.</field>
      <field type="float[8]" name="stuck_position" units="rad" invalid="[NaN]">Suspected stuck deflection of each surface, in the surface's own sign convention (its moment acts on the body FRD axes through the control-effectiveness matrix). NaN: not stuck, or unused slot.</field>
      <field type="uint8_t[8]" name="health_flags" enum="FTC_SURFACE_HEALTH" display="bitmask">Health flags of each surface (per surface, no frame). 0 for unused slots.</field>
      <field type="uint8_t" name="surface_count">Number of slots in use (0-8), starting from slot 0.</field>
    </message>
    <message id="43002" name="FTC_SENSOR_HEALTH">
      <description>Estimated health of the rate gyro, body FRD.</description>
      <field type="uint64_t" name="time_usec" units="us">Timestamp of the telemetry sample this estimate is for, in autopilot time since boot.</field>
      <field type="float[3]" name="gyro_bias" units="rad/s">Estimated gyro bias on the body FRD p, q, r axes.</field>
      <field type="float[3]" name="corrected_rates" units="rad/s">Body FRD angular rates p, q, r with the estimated bias removed.</field>
      <field type="uint16_t" name="flags" enum="FTC_SENSOR_FLAGS" display="bitmask">Gyro health flags (axes body FRD).</field>
    </message>
    <message id="43003" name="FTC_CONTROL">
      <description>Terms of the fault-tolerant rate control law, body FRD (p, q, r).</description>
      <field type="uint64_t" name="time_usec" units="us">Timestamp of the telemetry sample this command is computed from, in autopilot time since boot.</field>
      <field type="float[3]" name="reference_rates" units="rad/s">Reference (pilot or autopilot) body FRD rates p, q, r, before correction.</field>
      <field type="float[3]" name="setpoint_rates" units="rad/s">Corrected body FRD rate setpoint p, q, r as computed. Whether it was sent is given by FTC_STATUS.output_mode.</field>
      <field type="float[3]" name="fault_compensation" units="rad/s/s">Fault compensation term (from f-hat) about the body FRD p, q, r axes.</field>
      <field type="float[3]" name="robust_term" units="rad/s/s">Robust control term about the body FRD p, q, r axes.</field>
    </message>
    <message id="43004" name="FTC_FAULT_TRUTH">
      <description>The faults injected in the mavftc built-in SITL (ground truth), sent by the SITL only, so that clients can score detectors. Only the first fault_count slots are valid.</description>
      <field type="uint64_t" name="time_usec" units="us">Simulation time of this message, in simulated autopilot time since boot.</field>
      <field type="uint8_t" name="fault_count">Number of valid slots (0-4).</field>
      <field type="uint8_t[4]" name="unit" enum="FTC_FAULT_UNIT">Kind of element that fails, per slot (no frame).</field>
      <field type="uint8_t[4]" name="index">Element index per slot: surface slot (0-based), or body FRD axis (0=p, 1=q, 2=r) for gyro and additive faults.</field>
      <field type="uint8_t[4]" name="kind" enum="FTC_FAULT_KIND">Fault kind per slot (no frame).</field>
      <field type="uint8_t[4]" name="profile" enum="FTC_FAULT_PROFILE">Time profile per slot (no frame).</field>
      <field type="float[4]" name="onset_s" units="s">Simulation time of onset per slot, in the time base of time_usec.</field>
      <field type="float[4]" name="magnitude">Magnitude per slot. The unit depends on the kind, as in MAV_CMD_FTC_INJECT_FAULT param 4 (gyro and additive values are about body FRD axes).</field>
    </message>
  </messages>
</mavlink>
