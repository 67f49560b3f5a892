<?xml version="1.0"?>
<!--
  Hybrid-swarm field bus dialect.

  Includes the standard MAVLink common set (resolved against the common.xml shipped with the
  installed pymavlink when the module is regenerated: `python -m companion.link.dialect`).
  Message ids: 46000 - 46099 (a range used by no dialect of mavlink/mavlink's all.xml; ids above
  255 need MAVLink 2 framing, which the field bus always uses).
  Frames: positions are WGS-84 like GLOBAL_POSITION_INT; heading and velocity are in the project's
  local ENU frame (x east, y north), heading radians counter-clockwise from east. The velocity
  fields are named for their axes (v_east, v_north): GLOBAL_POSITION_INT on the same bus has vx
  north and vy east (NED).
  Version (companion.link.dialect.DIALECT_VERSION, kept in step with the comment here): 2.
  Version 1 had FORMATION's velocity as vx, vy; the names are part of the CRC extra, so the two
  versions do not decode each other's FORMATION.
-->
<mavlink>
  <include>common.xml</include>
  <dialect>46</dialect>
  <enums>
    <enum name="HYBRIDSWARM_TANGENTIAL_MODE">
      <description>Tangential term of the formation field (docs/equations.md, eq 12).</description>
      <entry value="0" name="HYBRIDSWARM_TANGENTIAL_REAR">
        <description>SGN as printed: both halves of the ring move toward the rear.</description>
      </entry>
      <entry value="1" name="HYBRIDSWARM_TANGENTIAL_FRONT">
        <description>-SGN: gather at the front.</description>
      </entry>
      <entry value="2" name="HYBRIDSWARM_TANGENTIAL_CW">
        <description>Constant +1: circulate clockwise seen from above.</description>
      </entry>
      <entry value="3" name="HYBRIDSWARM_TANGENTIAL_CCW">
        <description>Constant -1: circulate counter-clockwise seen from above.</description>
      </entry>
      <entry value="4" name="HYBRIDSWARM_TANGENTIAL_NONE">
        <description>No tangential term.</description>
      </entry>
    </enum>
    <enum name="HYBRIDSWARM_FORMATION_FLAGS" bitmask="true">
      <description>Flags of the FORMATION message.</description>
      <entry value="1" name="HYBRIDSWARM_FORMATION_FLAGS_VELOCITY_VALID">
        <description>v_east, v_north hold the centre's velocity; followers may add it as feed-forward.</description>
      </entry>
      <entry value="2" name="HYBRIDSWARM_FORMATION_FLAGS_ENCLOSING_ELLIPSE">
        <description>The ellipse encloses a convoy (computed by the convoy lead from its members).</description>
      </entry>
    </enum>
  </enums>
  <messages>
    <message id="46000" name="FORMATION">
      <description>The elliptical formation a leader wants its followers to hold. The ring is r = r_star with r = sqrt(x_r^2 + gamma^2 y_r^2) in the formation frame (semi-axes a = r_star along the heading, b = r_star / gamma across it).</description>
      <field type="uint32_t" name="time_boot_ms" units="ms">Sender time since its boot.</field>
      <field type="uint8_t" name="leader_sysid">System id of the formation leader (the vehicle the formation is centred on, or the convoy lead).</field>
      <field type="uint16_t" name="seq">Formation broadcast counter, incremented per message by the sender, wraps at 65535.</field>
      <field type="int32_t" name="lat" units="degE7">Latitude of the centre (WGS-84).</field>
      <field type="int32_t" name="lon" units="degE7">Longitude of the centre (WGS-84).</field>
      <field type="int32_t" name="alt" units="mm">Altitude of the centre (MSL, as GLOBAL_POSITION_INT.alt).</field>
      <field type="float" name="heading" units="rad">Orientation of the formation's x axis: local ENU, counter-clockwise from east, in [-pi, pi).</field>
      <field type="float" name="r_star" units="m">Ring radius R* (semi-axis along the heading).</field>
      <field type="float" name="gamma">Axis ratio gamma = a / b (dimensionless, greater than 0).</field>
      <field type="float" name="dr_in" units="m">Inner band width dR_in.</field>
      <field type="float" name="dr_out" units="m">Outer band width dR_out.</field>
      <field type="float" name="dr_avoid" units="m">Avoidance radius dR_avoid.</field>
      <field type="float" name="kappa">Avoidance gain kappa (dimensionless).</field>
      <field type="float" name="eps">Band edge level eps (dimensionless, 0 &lt; eps &lt; 0.5).</field>
      <field type="uint8_t" name="tangential" enum="HYBRIDSWARM_TANGENTIAL_MODE">Tangential mode.</field>
      <field type="float" name="v_east" units="m/s">Velocity of the centre, east component (local ENU; not GLOBAL_POSITION_INT's NED vx).</field>
      <field type="float" name="v_north" units="m/s">Velocity of the centre, north component (local ENU; not GLOBAL_POSITION_INT's NED vy).</field>
      <field type="uint8_t" name="flags" enum="HYBRIDSWARM_FORMATION_FLAGS" display="bitmask">Flags.</field>
    </message>
  </messages>
</mavlink>
