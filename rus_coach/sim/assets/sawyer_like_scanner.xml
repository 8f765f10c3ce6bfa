<!--
  rus_coach scanning cell: a 7-DOF arm with Sawyer-like kinematics holding a
  micro-convex ultrasound probe over a phantom on a table. Written for this
  project from primitive geoms. Link offsets and joint limits approximate the
  Rethink Robotics Sawyer (shoulder height 0.317 m, 0.081 m shoulder offset,
  0.40 m upper arm, 0.40 m forearm, ~1.26 m reach).

  World frame = phantom frame: origin at the centre of P0's top surface, z up.
  Placeholders in braces are filled from rus_coach.envs.probe.ProbeSpec and
  rus_coach.envs.phantoms.Phantom by rus_coach.envs.scene.build_mjcf.
-->
<mujoco model="rus_coach_scanner">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="{timestep}" integrator="implicitfast" cone="elliptic" impratio="10" gravity="0 0 -9.81"/>
  <visual>
    <global offwidth="640" offheight="480"/>
  </visual>

  <default>
    <default class="arm">
      <joint damping="4" armature="0.4" frictionloss="0"/>
      <geom type="capsule" contype="0" conaffinity="0" density="900" rgba="0.72 0.12 0.12 1"/>
      <position kp="4000" kv="200"/>
    </default>
    <default class="wrist">
      <joint damping="1" armature="0.1"/>
      <geom type="capsule" contype="0" conaffinity="0" density="900" rgba="0.72 0.12 0.12 1"/>
      <position kp="1200" kv="50"/>
    </default>
    <default class="scenery">
      <geom contype="1" conaffinity="1" rgba="0.55 0.45 0.35 1"/>
    </default>
  </default>

  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.2 0.22 0.25" rgb2="0.25 0.27 0.3" width="256" height="256"/>
    <material name="floor" texture="grid" texrepeat="8 8"/>
  </asset>

  <worldbody>
    <light pos="0.3 -0.6 1.5" dir="-0.2 0.4 -1" diffuse="0.8 0.8 0.8"/>
    <camera name="overview" pos="0.32 -0.42 0.22" mode="targetbody" target="phantom"/>
    <geom name="floor" type="plane" size="2 2 0.1" pos="0 0 -0.85" material="floor" contype="0" conaffinity="0"/>
    <geom name="table" class="scenery" type="box" size="0.35 0.3 0.02" pos="0 0 {table_top_minus_half}"/>
    <geom name="table_leg" class="scenery" type="box" size="0.05 0.05 0.35" pos="0 0 -0.48" contype="0" conaffinity="0"/>

    {phantom}

    <body name="pedestal" pos="-0.62 0 -0.10">
      <geom name="pedestal" type="cylinder" size="0.12 0.375" pos="0 0 -0.375" rgba="0.2 0.2 0.2 1" contype="0" conaffinity="0"/>
      <body name="right_l0" pos="0 0 0.08" gravcomp="1" childclass="arm">
        <joint name="right_j0" axis="0 0 1" range="-3.0503 3.0503"/>
        <geom name="right_l0" fromto="0 0 0 0 0 0.237" size="0.075"/>
        <body name="right_l1" pos="0.081 0.05 0.237" gravcomp="1">
          <joint name="right_j1" axis="0 1 0" range="-3.8095 2.2736"/>
          <geom name="right_l1" fromto="0 -0.06 0 0 0.06 0" size="0.07"/>
          <body name="right_l2" pos="0 0 0.2" gravcomp="1">
            <joint name="right_j2" axis="0 0 1" range="-3.0426 3.0426"/>
            <geom name="right_l2" fromto="0 0 -0.19 0 0 0.19" size="0.06"/>
            <body name="right_l3" pos="0 0 0.2" gravcomp="1">
              <joint name="right_j3" axis="0 1 0" range="-3.0439 3.0439"/>
              <geom name="right_l3" fromto="0 -0.055 0 0 0.055 0" size="0.06"/>
              <body name="right_l4" pos="0 0 0.2" gravcomp="1">
                <joint name="right_j4" axis="0 0 1" range="-2.9761 2.9761"/>
                <geom name="right_l4" fromto="0 0 -0.19 0 0 0.19" size="0.05"/>
                <body name="right_l5" pos="0 0 0.2" gravcomp="1" childclass="wrist">
                  <joint name="right_j5" axis="0 1 0" range="-2.9761 2.9761"/>
                  <geom name="right_l5" fromto="0 -0.045 0 0 0.045 0" size="0.045"/>
                  <body name="right_l6" pos="0 0 0.07" gravcomp="1">
                    <joint name="right_j6" axis="0 0 1" range="-4.7124 4.7124"/>
                    <geom name="right_l6" type="cylinder" size="0.04 0.03" pos="0 0 0" rgba="0.25 0.25 0.25 1"/>
                    <body name="probe" pos="0 0 0.03">
                      <!-- wrist force-torque sensor frame, at the flange -->
                      <site name="ft_sensor" pos="0 0 0" size="0.01" rgba="0 0.6 0.9 1"/>
                      <geom name="probe_holder" type="cylinder" size="0.022 0.02" pos="0 0 0.02" contype="0" conaffinity="0" mass="0.06" rgba="0.85 0.85 0.85 1"/>
                      <geom name="probe_handle" type="capsule" fromto="0 0 0.04 0 0 {handle_end}" size="0.014" contype="0" conaffinity="0" mass="{handle_mass}" rgba="0.92 0.92 0.95 1"/>
                      <!-- micro-convex array: an arc of radius {probe_radius} m in the lateral (x) - beam (z) plane,
                           extruded along the elevation (y); drawn as a capsule along the elevation direction.
                           Contact uses a sphere of the same radius about the same centre: one contact point on
                           the arc, which a capsule lying flat on a slab does not give (its two end contacts flicker) -->
                      <geom name="probe_array" type="capsule" fromto="0 -{half_elevation} {apex_z} 0 {half_elevation} {apex_z}"
                            size="{probe_radius}" contype="0" conaffinity="0" mass="0.005" rgba="0.3 0.3 0.35 1"/>
                      <geom name="probe_face" type="sphere" pos="0 0 {apex_z}" size="{probe_radius}" group="3"
                            contype="2" conaffinity="2" condim="3" friction="0.08 0.005 0.0001" solref="0.004 1"
                            mass="0.005" rgba="0.3 0.3 0.35 0"/>
                      <!-- probe_tip: centre of the array face; z = beam direction, x = lateral, y = elevation -->
                      <site name="probe_tip" pos="0 0 {tip_z}" size="0.004" rgba="1 0.8 0 1"/>
                      <site name="probe_apex" pos="0 0 {apex_z}" size="0.002" rgba="1 0 0 1"/>
                    </body>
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
    <position name="right_j0" joint="right_j0" class="arm" inheritrange="1"/>
    <position name="right_j1" joint="right_j1" class="arm" inheritrange="1"/>
    <position name="right_j2" joint="right_j2" class="arm" inheritrange="1"/>
    <position name="right_j3" joint="right_j3" class="arm" inheritrange="1"/>
    <position name="right_j4" joint="right_j4" class="arm" inheritrange="1"/>
    <position name="right_j5" joint="right_j5" class="wrist" inheritrange="1"/>
    <position name="right_j6" joint="right_j6" class="wrist" inheritrange="1"/>
  </actuator>

  <sensor>
    <force name="ft_force" site="ft_sensor"/>
    <torque name="ft_torque" site="ft_sensor"/>
  </sensor>
</mujoco>
