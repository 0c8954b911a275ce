<mujoco model="mjworm_n3">
  <compiler angle="radian" autolimits="false"/>

  <option timestep="0.0002" gravity="0 0 -9.806">
    <flag contact="disable" eulerdamp="disable" autoreset="disable"/>
  </option>

  <visual>
    <global offwidth="1280" offheight="720"/>
    <quality shadowsize="0"/>
    <headlight ambient="0.35 0.35 0.35" diffuse="0.5 0.5 0.5"/>
    <map zfar="200"/>
  </visual>

  <asset>
    <texture type="skybox" colorspace="auto" name="sky" builtin="gradient" rgb1="0.55 0.7 0.85" rgb2="0.1 0.12 0.16" width="256" height="1536"/>
    <texture type="2d" colorspace="auto" name="grid" builtin="checker" mark="edge" rgb1="0.45 0.38 0.3" rgb2="0.38 0.32 0.25" markrgb="0.6 0.55 0.45" width="256" height="256"/>
    <material name="ramp" texture="grid" texuniform="true"/>
    <material name="segment" specular="0.3" shininess="0.3" rgba="0.85 0.45 0.5 1"/>
    <material name="head" specular="0.3" shininess="0.3" rgba="0.7 0.2 0.3 1"/>
    <material name="link" rgba="0.95 0.75 0.3 1"/>
    <material name="floor" texture="grid" texrepeat="0.1 0.1" texuniform="true"/>
  </asset>

  <worldbody>
    <geom name="floor" size="140 20 0.5" pos="60 0 -6" type="plane" contype="0" conaffinity="0" material="floor"/>
    <camera name="overview" quat="0.835152 0.484536 -0.130618 -0.225134" pos="-4.5 -7.5 4.5"/>
    <light name="sun" castshadow="false" pos="0 0 50" dir="0.276172 0.276172 -0.920575" diffuse="0.6 0.6 0.6" specular="0.1 0.1 0.1" type="directional"/>
    <body name="ramp" quat="0.965926 0 -0.258819 0">
      <geom name="ramp_surface" size="62.5 0.6 0.05" pos="57.5 0 -0.05" type="box" contype="0" conaffinity="0" density="0" material="ramp"/>
      <camera name="track" quat="0.761348 0.594443 0.204003 -0.15928" pos="0.5 -4 0.866025" mode="trackcom"/>
      <camera name="chase" quat="0.734769 0.428628 -0.264906 -0.454112" pos="-3.6 -1.8 2.4" mode="trackcom"/>
      <body name="segment_0" pos="0 0 0.15">
        <inertial pos="0 0 0" mass="1" diaginertia="0.009 0.009 0.009"/>
        <joint name="slide_0" type="slide" solreflimit="0.002" solimplimit="0.9999 0.9999" range="0 1000000" axis="1 0 0" limited="true"/>
        <geom name="body_0" size="0.15" contype="0" conaffinity="0" density="0" material="head"/>
        <site name="anchor_0" size="0.03"/>
      </body>
      <body name="segment_1" pos="-1 0 0.15">
        <inertial pos="0 0 0" mass="1" diaginertia="0.009 0.009 0.009"/>
        <joint name="slide_1" type="slide" solreflimit="0.002" solimplimit="0.9999 0.9999" range="-1 999999" ref="-1" axis="1 0 0" limited="true"/>
        <geom name="body_1" size="0.15" contype="0" conaffinity="0" density="0" material="segment"/>
        <site name="anchor_1" size="0.03"/>
      </body>
      <body name="segment_2" pos="-2 0 0.15">
        <inertial pos="0 0 0" mass="1" diaginertia="0.009 0.009 0.009"/>
        <joint name="slide_2" type="slide" solreflimit="0.002" solimplimit="0.9999 0.9999" range="-2 999998" ref="-2" axis="1 0 0" limited="true"/>
        <geom name="body_2" size="0.15" contype="0" conaffinity="0" density="0" material="segment"/>
        <site name="anchor_2" size="0.03"/>
      </body>
    </body>
  </worldbody>

  <tendon>
    <spatial name="link_1" width="0.0375" stiffness="10" damping="5" springlength="1" material="link">
      <site site="anchor_0"/>
      <site site="anchor_1"/>
    </spatial>
    <spatial name="link_2" width="0.0375" stiffness="10" damping="5" springlength="1" material="link">
      <site site="anchor_1"/>
      <site site="anchor_2"/>
    </spatial>
  </tendon>

  <actuator>
    <general name="motor_1" tendon="link_1" ctrllimited="false" forcelimited="false" gear="-1"/>
    <general name="motor_2" tendon="link_2" ctrllimited="false" forcelimited="false" gear="-1"/>
  </actuator>
</mujoco>
