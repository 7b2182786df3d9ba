<!--
  One leg of the NUSBIP-I biped, clamped at the femur, with the knee drive train of
  Hu Jiayi (NUS 2005), sec. 4.2: Faulhaber 38/1 gearhead (<= 1 deg play), the motor
  mount where the pipe slides on the motor shaft (~23 deg play, dry friction) and the
  gear mesh (1.5-3 deg play). All hinges are coaxial with the knee axis (MuJoCo's
  backlash recipe); the knee angle is the sum of the chain's hinge angles.

  Values written here are the nominal ones the builder uses; knee_testbed.model applies
  KneeParams (gaps, friction, masses, fidelity) with mujoco.MjSpec and computes the rest
  (the motor's damping, the gap ends' contact law: knee_testbed.contact applies the
  ElastoBacklash spring-damper at each play hinge's range every physics step).
  Every value and its source: models/README.md.
-->
<mujoco model="nusbip_knee">
  <compiler angle="radian" autolimits="true" inertiafromgeom="false"/>

  <!-- No geom collides (the drive train's contacts are its joint limits): collision
       detection is switched off rather than run for nothing. -->
  <option timestep="0.00025" integrator="implicitfast">
    <flag contact="disable"/>
  </option>

  <default>
    <default class="nusbip">
      <joint type="hinge" axis="0 -1 0" limited="false" damping="0" armature="0" frictionloss="0"/>
      <geom contype="0" conaffinity="0" group="2" density="0"/>
      <!-- A play hinge's range is its gap. The gap ends' contact law (rigid on `ideal`,
           ElastoBacklash spring-damper otherwise) is set by knee_testbed.model. -->
      <default class="play">
        <joint limited="true"/>
      </default>
      <default class="frame">
        <geom rgba="0.62 0.64 0.68 1"/>
      </default>
      <default class="motor_can">
        <geom type="cylinder" rgba="0.15 0.15 0.17 1"/>
      </default>
      <default class="shaft">
        <geom type="cylinder" rgba="0.8 0.8 0.82 1"/>
      </default>
      <default class="key">
        <geom type="box" rgba="0.9 0.55 0.1 1"/>
      </default>
      <default class="socket">
        <geom rgba="0.2 0.45 0.8 1"/>
      </default>
      <default class="shank">
        <geom type="capsule" rgba="0.75 0.76 0.8 1"/>
      </default>
      <default class="marker">
        <geom type="box" rgba="0.9 0.1 0.1 1"/>
      </default>
    </default>
  </default>

  <worldbody>
    <!-- The femur, screwed to boards clamped to the desk (sec. 4.2.1). -->
    <body name="thigh" pos="0 0 0.9" childclass="nusbip">
      <geom name="clamp" class="frame" type="box" pos="0 0 0.36" size="0.08 0.06 0.03"/>
      <geom name="femur" class="frame" type="capsule" fromto="0 0 0.33 0 0 0.04" size="0.025"/>
      <geom name="knee_bracket" class="frame" type="box" pos="0 0.0 0.02" size="0.035 0.045 0.03"/>
      <geom name="motor_can" class="motor_can" pos="0 -0.12 0" zaxis="0 1 0" size="0.019 0.05"/>
      <geom name="gearhead_can" class="motor_can" pos="0 -0.055 0" zaxis="0 1 0" size="0.019 0.015" rgba="0.35 0.35 0.38 1"/>

      <!-- Gearhead output (rotor and three planetary stages reflected through 134:1): the
           armature is the rotor's; the output stage's carrier is the body (steel, 30 mm
           across, 6 mm thick). Viscous damping: computed (time constant T, Table 4.3). -->
      <body name="rotor">
        <inertial pos="0 0 0" mass="0.033" diaginertia="2.0e-6 3.7e-6 2.0e-6"/>
        <joint name="motor" armature="0.05797" frictionloss="0.2"/>
        <geom name="output_shaft" class="shaft" pos="0 -0.03 0" zaxis="0 1 0" size="0.005 0.012"/>
        <geom name="rotor_marker" class="marker" pos="0 -0.172 0.01" size="0.002 0.002 0.009"/>

        <!-- Output shaft behind the gearhead's own play (<= 1 deg, Table 4.1); it runs
             through the knee to the coupling on the far side. -->
        <!-- Steel, 8 mm across, 100 mm long (about the hinge axis: m r^2 / 2). On `full`
             the builder lumps a larger inertia here (models/README.md). -->
        <body name="motor_shaft">
          <inertial pos="0 0 0" mass="0.039" diaginertia="3.3e-5 3.1e-7 3.3e-5"/>
          <joint name="gearhead_play" class="play" range="-0.0070 0.0070"/>
          <geom name="through_shaft" class="shaft" pos="0 0.035 0" zaxis="0 1 0" size="0.004 0.05"/>
          <geom name="key" class="key" pos="0 0.082 0.011" size="0.0018 0.004 0.0035"/>

          <!-- The pipe that slides on the motor shaft: the 23 deg mount play (sec. 4.2.4). -->
          <!-- Aluminium socket ring (34 mm across, 6 mm) and steel pinion (24 mm, 8 mm). On
               `full` the builder lumps a larger inertia here (models/README.md). -->
          <body name="coupling_pipe">
            <inertial pos="0 0 0" mass="0.043" diaginertia="2.3e-6 4.2e-6 2.3e-6"/>
            <joint name="mount_play" class="play" range="-0.2007 0.2007" frictionloss="0.03"/>
            <geom name="socket_ring" class="socket" type="cylinder" pos="0 0.074 0" zaxis="0 1 0" size="0.017 0.003" rgba="0.12 0.22 0.42 1"/>
            <geom name="slot_wall_pos" class="socket" type="box" pos="0 0.082 0.011" size="0.0015 0.004 0.0035"/>
            <geom name="slot_wall_neg" class="socket" type="box" pos="0 0.082 0.011" size="0.0015 0.004 0.0035"/>
            <geom name="pinion" class="socket" type="cylinder" pos="0 0.064 0" zaxis="0 1 0" size="0.012 0.004"/>

            <!-- Knee gear behind the gear mesh play (1.5-3 deg, sec. 4.2.4). -->
            <!-- Aluminium gear, 60 mm across, 10 mm thick; it turns with the shank. On `full`
                 the builder lumps a larger inertia here (models/README.md). -->
            <body name="knee_gear">
              <inertial pos="0 0 0" mass="0.076" diaginertia="1.8e-5 3.4e-5 1.8e-5"/>
              <joint name="mesh_play" class="play" range="-0.0196 0.0196"/>
              <geom name="knee_gear" class="frame" type="cylinder" pos="0 0.05 0" zaxis="0 1 0" size="0.03 0.005" rgba="0.55 0.5 0.35 1"/>

              <!-- Shank with the ankle motors: 2.115 kg, centre of mass 0.4 m below the knee. -->
              <body name="shank">
                <inertial pos="0 0 -0.4" mass="2.115" diaginertia="0.0212 0.0212 0.0021"/>
                <joint name="shank_flex" stiffness="1500" damping="2.3"/>
                <geom name="shank" class="shank" fromto="0 0.03 -0.02 0 0.03 -0.48" size="0.022"/>
                <geom name="ankle" class="motor_can" pos="0 0.03 -0.48" zaxis="0 1 0" size="0.025 0.035"/>
                <geom name="foot" class="frame" type="box" pos="0.04 0.03 -0.52" size="0.1 0.045 0.012"/>
                <site name="shank_tip" pos="0 0.03 -0.48" size="0.005"/>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <tendon>
    <!-- The knee angle: the sum of the chain's coaxial hinge angles. -->
    <fixed name="knee">
      <joint joint="motor" coef="1"/>
      <joint joint="gearhead_play" coef="1"/>
      <joint joint="mount_play" coef="1"/>
      <joint joint="mesh_play" coef="1"/>
      <joint joint="shank_flex" coef="1"/>
    </fixed>
  </tendon>

  <actuator>
    <!-- Current-mode servo amplifier: volts in, 2.8 A/V (sec. 4.2.2); gear = N m at the knee per volt. -->
    <motor name="knee_motor" joint="motor" gear="10" ctrlrange="-1 1"/>
  </actuator>

  <sensor>
    <jointpos name="motor_encoder" joint="motor"/>
    <tendonpos name="knee_encoder" tendon="knee"/>
    <jointvel name="motor_tachometer" joint="motor"/>
    <tendonvel name="knee_tachometer" tendon="knee"/>
  </sensor>
</mujoco>
