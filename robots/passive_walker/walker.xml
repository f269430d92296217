<!--
  Planar passive-dynamic biped: a compass-gait walker with a point-like torso at the hip and two
  telescopic legs. Seven DoF: slide_x, slide_z and torso_pitch put the torso in the x-z plane;
  the left leg hangs from the torso on a lock hinge (range 0 to 0.01 rad, so it is rigid to the
  torso and the torso pitch is the left leg's pitch); the right leg swings on the hip hinge; each
  leg telescopes on a prismatic knee (positive = extension, negative = retraction).

  The slope is virtual: the floor is the plane z = 0 and gravity is rotated by 0.2 rad about y, so
  "downhill" is +x. The option line mirrors SLOPE_RAD and WALKER_TIMESTEP of __init__.py (a test
  checks it); a locomimic Scene replaces it with its own simulation options. This file has no floor
  and no actuators: walker_scene_spec() adds the floor, and the PD actuators come from
  WALKER_ACTUATORS.

  Only the feet collide (contype/conaffinity 1); the torso, thighs and shins have collisions off.
-->
<mujoco model="passive_walker">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" gravity="1.948946 0 -9.614453" integrator="implicitfast"/>

  <default>
    <geom contype="0" conaffinity="0" rgba="0.7 0.7 0.75 1"/>
    <default class="foot">
      <geom type="sphere" size="0.05" mass="0.1" contype="1" conaffinity="1" condim="3"
            friction="1.0 0.005 0.0001" rgba="0.2 0.2 0.25 1"/>
    </default>
    <default class="knee">
      <joint type="slide" axis="0 0 -1" range="-0.30 0.30"/>
    </default>
  </default>

  <worldbody>
    <body name="torso" pos="0 0 1.3">
      <joint name="slide_x" type="slide" axis="1 0 0"/>
      <joint name="slide_z" type="slide" axis="0 0 1"/>
      <joint name="torso_pitch" type="hinge" axis="0 1 0"/>
      <geom name="torso" type="sphere" size="0.1" mass="5" rgba="0.8 0.3 0.2 1"/>

      <body name="left_leg" pos="0 0.125 -0.5">
        <joint name="left_hip_lock" type="hinge" axis="0 -1 0" pos="0 0 0.5" range="0 0.01"/>
        <geom name="left_thigh" type="capsule" size="0.05 0.5" mass="1"/>
        <body name="left_foot" pos="0 0 -0.75">
          <joint name="left_knee" class="knee"/>
          <geom name="left_shin" type="capsule" fromto="0 0 0 0 0 0.3" size="0.04" mass="0.05"/>
          <geom name="left_foot" class="foot"/>
          <site name="left_foot" size="0.06" rgba="0 0 0 0"/>
        </body>
      </body>

      <body name="right_leg" pos="0 -0.125 -0.5">
        <joint name="hip" type="hinge" axis="0 -1 0" pos="0 0 0.5"/>
        <geom name="right_thigh" type="capsule" size="0.05 0.5" mass="1" rgba="0.55 0.55 0.7 1"/>
        <body name="right_foot" pos="0 0 -0.75">
          <joint name="right_knee" class="knee"/>
          <geom name="right_shin" type="capsule" fromto="0 0 0 0 0 0.3" size="0.04" mass="0.05"/>
          <geom name="right_foot" class="foot"/>
          <site name="right_foot" size="0.06" rgba="0 0 0 0"/>
        </body>
      </body>
    </body>
  </worldbody>

  <sensor>
    <touch name="left_foot_touch" site="left_foot"/>
    <touch name="right_foot_touch" site="right_foot"/>
  </sensor>
</mujoco>
