<mujoco model="mjworm_n10">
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
    <geom name="floor" size="140 20 0.5" pos="60 0 -20" type="plane" contype="0" conaffinity="0" material="floor"/>
    <camera name="overview" quat="0.835152 0.484536 -0.130618 -0.225134" pos="-15 -25 15"/>
    <light name="sun" castshadow="false" pos="0 0 50" dir="0.276172 0.276172 -0.920575" diffuse="0.6 0.6 0.6" specular="0.1 0.1 0.1" type="directional"/>
    <body name="ramp" quat="0.965926 0 -0.258819 0">
      <geom name="ramp_surface" size="66 0.6 0.05" pos="54 0 -0.05" type="box" contype="0" conaffinity="0" density="0" material="ramp"/>
      <camera name="track" quat="0.761348 0.594443 0.204003 -0.15928" pos="0.5 -13.3333 0.866025" mode="trackcom"/>
      <camera name="chase" quat="0.734769 0.428628 -0.264906 -0.454112" pos="-12 -6 8" mode="trackcom"/>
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
      <body name="segment_3" pos="-3 0 0.15">
        <inertial pos="0 0 0" mass="1" diaginertia="0.009 0.009 0.009"/>
        <joint name="slide_3" type="slide" solreflimit="0.002" solimplimit="0.9999 0.9999" range="-3 999997" ref="-3" axis="1 0 0" limited="true"/>
        <geom name="body_3" size="0.15" contype="0" conaffinity="0" density="0" material="segment"/>
        <site name="anchor_3" size="0.03"/>
      </body>
      <body name="segment_4" pos="-4 0 0.15">
        <inertial pos="0 0 0" mass="1" diaginertia="0.009 0.009 0.009"/>
        <joint name="slide_4" type="slide" solreflimit="0.002" solimplimit="0.9999 0.9999" range="-4 999996" ref="-4" axis="1 0 0" limited="true"/>
        <geom name="body_4" size="0.15" contype="0" conaffinity="0" density="0" material="segment"/>
        <site name="anchor_4" size="0.03"/>
      </body>
      <body name="segment_5" pos="-5 0 0.15">
        <inertial pos="0 0 0" mass="1" diaginertia="0.009 0.009 0.009"/>
        <joint name="slide_5" type="slide" solreflimit="0.002" solimplimit="0.9999 0.9999" range="-5 999995" ref="-5" axis="1 0 0" limited="true"/>
        <geom name="body_5" size="0.15" contype="0" conaffinity="0" density="0" material="segment"/>
        <site name="anchor_5" size="0.03"/>
      </body>
      <body name="segment_6" pos="-6 0 0.15">
        <inertial pos="0 0 0" mass="1" diaginertia="0.009 0.009 0.009"/>
        <joint name="slide_6" type="slide" solreflimit="0.002" solimplimit="0.9999 0.9999" range="-6 999994" ref="-6" axis="1 0 0" limited="true"/>
        <geom name="body_6" size="0.15" contype="0" conaffinity="0" density="0" material="segment"/>
        <site name="anchor_6" size="0.03"/>
      </body>
      <body name="segment_7" pos="-7 0 0.15">
        <inertial pos="0 0 0" mass="1" diaginertia="0.009 0.009 0.009"/>
        <joint name="slide_7" type="slide" solreflimit="0.002" solimplimit="0.9999 0.9999" range="-7 999993" ref="-7" axis="1 0 0" limited="true"/>
        <geom name="body_7" size="0.15" contype="0" conaffinity="0" density="0" material="segment"/>
        <site name="anchor_7" size="0.03"/>
      </body>
      <body name="segment_8" pos="-8 0 0.15">
        <inertial pos="0 0 0" mass="1" diaginertia="0.009 0.009 0.009"/>
        <joint name="slide_8" type="slide" solreflimit="0.002" solimplimit="0.9999 0.9999" range="-8 999992" ref="-8" axis="1 0 0" limited="true"/>
        <geom name="body_8" size="0.15" contype="0" conaffinity="0" density="0" material="segment"/>
        <site name="anchor_8" size="0.03"/>
      </body>
      <body name="segment_9" pos="-9 0 0.15">
        <inertial pos="0 0 0" mass="1" diaginertia="0.009 0.009 0.009"/>
        <joint name="slide_9" type="slide" solreflimit="0.002" solimplimit="0.9999 0.9999" range="-9 999991" ref="-9" axis="1 0 0" limited="true"/>
        <geom name="body_9" size="0.15" contype="0" conaffinity="0" density="0" material="segment"/>
        <site name="anchor_9" size="0.03"/>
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
    <spatial name="link_3" width="0.0375" stiffness="10" damping="5" springlength="1" material="link">
      <site site="anchor_2"/>
      <site site="anchor_3"/>
    </spatial>
    <spatial name="link_4" width="0.0375" stiffness="10" damping="5" springlength="1" material="link">
      <site site="anchor_3"/>
      <site site="anchor_4"/>
    </spatial>
    <spatial name="link_5" width="0.0375" stiffness="10" damping="5" springlength="1" material="link">
      <site site="anchor_4"/>
      <site site="anchor_5"/>
    </spatial>
    <spatial name="link_6" width="0.0375" stiffness="10" damping="5" springlength="1" material="link">
      <site site="anchor_5"/>
      <site site="anchor_6"/>
    </spatial>
    <spatial name="link_7" width="0.0375" stiffness="10" damping="5" springlength="1" material="link">
      <site site="anchor_6"/>
      <site site="anchor_7"/>
    </spatial>
    <spatial name="link_8" width="0.0375" stiffness="10" damping="5" springlength="1" material="link">
      <site site="anchor_7"/>
      <site site="anchor_8"/>
    </spatial>
    <spatial name="link_9" width="0.0375" stiffness="10" damping="5" springlength="1" material="link">
      <site site="anchor_8"/>
      <site site="anchor_9"/>
    </spatial>
  </tendon>

  <actuator>
    <general name="motor_1" tendon="link_1" ctrllimited="false" forcelimited="false" gear="-1"/>
    <general name="motor_2" tendon="link_2" ctrllimited="false" forcelimited="false" gear="-1"/>
    <general name="motor_3" tendon="link_3" ctrllimited="false" forcelimited="false" gear="-1"/>
    <general name="motor_4" tendon="link_4" ctrllimited="false" forcelimited="false" gear="-1"/>
    <general name="motor_5" tendon="link_5" ctrllimited="false" forcelimited="false" gear="-1"/>
    <general name="motor_6" tendon="link_6" ctrllimited="false" forcelimited="false" gear="-1"/>
    <general name="motor_7" tendon="link_7" ctrllimited="false" forcelimited="false" gear="-1"/>
    <general name="motor_8" tendon="link_8" ctrllimited="false" forcelimited="false" gear="-1"/>
    <general name="motor_9" tendon="link_9" ctrllimited="false" forcelimited="false" gear="-1"/>
  </actuator>
</mujoco>
