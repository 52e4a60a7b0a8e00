<mujoco model="scara">
  <compiler angle="radian" inertiafromgeom="false"/>

  <option timestep="0.001" integrator="implicitfast">
    <flag contact="disable"/>
  </option>

  <visual>
    <global offwidth="1280" offheight="960"/>
    <quality shadowsize="2048"/>
  </visual>

  <default>
    <default class="scara">
      <geom type="capsule" contype="0" conaffinity="0" group="2" material="orange"/>
      <site size="0.01" group="3" rgba="1 0 0 1"/>
      <default class="hinge">
        <joint limited="true"/>
      </default>
      <default class="slide">
        <joint type="slide" limited="true"/>
      </default>
    </default>
  </default>

  <asset>
    <texture type="skybox" builtin="gradient" rgb1="0.55 0.65 0.8" rgb2="0.1 0.12 0.16" width="256" height="256"/>
    <texture type="2d" name="grid" builtin="checker" rgb1="0.82 0.84 0.86" rgb2="0.72 0.74 0.76" width="300" height="300"/>
    <material name="floor" texture="grid" texrepeat="8 8" reflectance="0.05"/>
    <material name="orange" rgba="0.93 0.45 0.1 1"/>
    <material name="grey" rgba="0.35 0.37 0.4 1"/>
    <material name="steel" rgba="0.75 0.77 0.8 1"/>
    <material name="payload" rgba="0.2 0.45 0.85 1"/>
  </asset>

  <worldbody>
    <geom name="floor" size="2 2 0.05" pos="0 0 -0.01" type="plane" contype="0" conaffinity="0" material="floor"/>
    <camera name="overview" xyaxes="0.77 0.64 0 -0.3 0.36 0.88" pos="2 -2.3 2.2"/>
    <camera name="top" xyaxes="1 0 0 0 1 0" pos="0.3 0 3.2"/>
    <light name="key" pos="0.5 -1.5 3" dir="-0.2 0.5 -1" type="directional"/>
    <body name="base" childclass="scara">
      <geom name="pedestal" size="0.09 0.5" pos="0 0 0.5" type="cylinder" material="grey"/>
      <body name="link1" pos="0 0 1">
        <inertial pos="0.25 0 0" mass="10" diaginertia="0.01 0.2117 0.2167"/>
        <joint name="theta1" class="hinge" range="-2.9670597283903604 2.9670597283903604" armature="0.5" damping="2.5"/>
        <geom name="link1" size="0.06" fromto="0 0 0.04 0.5 0 0.04"/>
        <body name="link2" pos="0.5 0 0">
          <inertial pos="0.25 0 0" mass="8" diaginertia="0.008 0.1693 0.1733"/>
          <joint name="theta2" class="hinge" range="-3.0543261909900767 3.0543261909900767" armature="0.09000000000000001" damping="0.7200000000000001"/>
          <geom name="link2" size="0.05" fromto="0 0 0.12 0.5 0 0.12"/>
          <geom name="joint2" size="0.065 0.06" pos="0 0 0.08" type="cylinder" material="grey"/>
          <body name="quill" pos="0.5 0 0">
            <inertial pos="0 0 0" mass="2" diaginertia="0.042 0.042 0.0004"/>
            <joint name="d3" class="slide" range="0.25 1.05" armature="21.515737594374805" damping="9.86960440108936" axis="0 0 -1"/>
            <geom name="quill" size="0.015" fromto="0 0 0.02 0 0 1.25" type="cylinder" material="steel"/>
            <body name="wrist">
              <inertial pos="0 0 0" mass="1" diaginertia="0.001 0.001 0.00125"/>
              <joint name="theta4" class="hinge" range="-6.283185307179586 6.283185307179586" armature="0.008" damping="0.2" axis="0 0 -1"/>
              <geom name="flange" size="0.05 0.02 0.01" pos="0 0 0.03" type="box" material="grey"/>
              <site name="tool" quat="0 1 0 0"/>
              <body name="payload">
                <inertial pos="0 0 0" mass="3" diaginertia="0.003 0.003 0.003"/>
                <geom name="payload" size="0.025 0.025 0.02" type="box" material="payload"/>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <general name="theta1" joint="theta1" ctrlrange="-100 100"/>
    <general name="theta2" joint="theta2" ctrlrange="-50 50"/>
    <general name="d3" joint="d3" ctrlrange="-300 300"/>
    <general name="theta4" joint="theta4" ctrlrange="-10 10"/>
  </actuator>

  <keyframe>
    <key name="home" qpos="0 -1.5707963267948966 0.65 0"/>
  </keyframe>
</mujoco>
