<!-- scara_gym/mjcf.py to_xml at c631572 (the f-string generator), frozen as a test oracle: case 'euler_changed_robot' of tests/test_mjcf.py, integrator 'Euler'. Do not edit. -->
<mujoco model="scara">
  <compiler angle="radian" autolimits="true" inertiafromgeom="false"/>
  <option timestep="0.001" integrator="Euler" gravity="0 0 -9.80665">
    <flag contact="disable"/>
  </option>
  <visual>
    <global offwidth="1280" offheight="960"/>
    <quality shadowsize="2048"/>
  </visual>
  <asset>
    <texture type="skybox" builtin="gradient" rgb1="0.55 0.65 0.80" rgb2="0.10 0.12 0.16" width="256" height="256"/>
    <texture name="grid" type="2d" builtin="checker" rgb1=".82 .84 .86" rgb2=".72 .74 .76" width="300" height="300"/>
    <material name="floor" texture="grid" texrepeat="8 8" reflectance="0.05"/>
    <material name="orange" rgba="0.93 0.45 0.10 1"/>
    <material name="grey" rgba="0.35 0.37 0.40 1"/>
    <material name="steel" rgba="0.75 0.77 0.80 1"/>
    <material name="payload" rgba="0.20 0.45 0.85 1"/>
  </asset>
  <default>
    <default class="scara">
      <geom type="capsule" contype="0" conaffinity="0" group="2" material="orange"/>
      <default class="hinge"><joint type="hinge" limited="true"/></default>
      <default class="slide"><joint type="slide" limited="true"/></default>
      <site group="3" rgba="1 0 0 1" size="0.01"/>
    </default>
  </default>
  <worldbody>
    <light name="key" pos="0.5 -1.5 3" dir="-0.2 0.5 -1" directional="true"/>
    <geom name="floor" type="plane" size="2.0 2.0 0.05" pos="0 0 -0.01" material="floor"
          contype="0" conaffinity="0"/>
    <camera name="overview" pos="2.0 -2.3 2.4"
            xyaxes="0.77 0.64 0 -0.3 0.36 0.88"/>
    <camera name="top" pos="0.3 0 3.4000000000000004" xyaxes="1 0 0 0 1 0"/>
    <body name="base" childclass="scara">
      <geom name="pedestal" type="cylinder" size="0.09 0.6" pos="0 0 0.6" material="grey"/>
      <body name="link1" pos="0 0 1.2">
        <inertial pos="0.2 0.0 0.0" mass="11.0" diaginertia="0.012 0.25 0.26"/>
        <joint name="theta1" class="hinge" axis="0 0 1" range="-2.5 2.4" armature="1.0799999999999998" damping="7.2"/>
        <geom name="link1" fromto="0 0 0.04 0.45 0 0.04" size="0.06"/>
        <body name="link2" pos="0.45 0 0">
          <inertial pos="0.3 0.0 0.0" mass="6.5" diaginertia="0.008 0.1693 0.1733"/>
          <joint name="theta2" class="hinge" axis="0 0 1" range="-2.6 2.7" armature="0.24" damping="1.6"/>
          <geom name="link2" fromto="0 0 0.12 0.55 0 0.12" size="0.05"/>
          <geom name="joint2" type="cylinder" size="0.065 0.06" pos="0 0 0.08" material="grey"/>
          <body name="quill" pos="0.55 0 0">
            <inertial pos="0.0 0.0 0.0" mass="2.5" diaginertia="0.042 0.042 0.0004"/>
            <joint name="d3" class="slide" axis="0 0 -1" range="0.2 1.1" armature="39.47841760435744" damping="78.95683520871488"/>
            <geom name="quill" type="cylinder" fromto="0 0 0.02 0 0 1.3" size="0.015" material="steel"/>
            <body name="wrist">
              <inertial pos="0.0 0.0 0.0" mass="0.8" diaginertia="0.002 0.002 0.003"/>
              <joint name="theta4" class="hinge" axis="0 0 -1" range="-6.0 5.5" armature="0.01875" damping="0.37499999999999994"/>
              <geom name="flange" type="box" size="0.05 0.02 0.01" pos="0 0 0.03" material="grey"/>
              <site name="tool" quat="0 1 0 0"/>
              <body name="payload">
                <inertial pos="0.0 0.0 0.0" mass="1.5" diaginertia="0.001 0.002 0.0025"/>
                <geom name="payload" type="box" size="0.025 0.025 0.02" pos="0 0 0.0" material="payload"/>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="theta1" joint="theta1" ctrlrange="-200.0 200.0"/>
    <motor name="theta2" joint="theta2" ctrlrange="-90.0 90.0"/>
    <motor name="d3" joint="d3" ctrlrange="-350.0 350.0"/>
    <motor name="theta4" joint="theta4" ctrlrange="-8.0 8.0"/>
  </actuator>
</mujoco>
