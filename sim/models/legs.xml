<!--
  Legs of a 12-joint biped (floating base + two 6-joint legs), written for this project.
  The physical values (link lengths and offsets, masses, CoM offsets, inertias rotated into these
  world-aligned frames, joint ranges, effort and velocity limits, foot box) follow the published
  parameters in Appendix A of Y. Fan, "Biped walking control design based on Zero Moment Point
  dynamics", M.S. thesis, UIUC, 2017 (Reem-C lower body).  The base mass, the sole plane and the
  collision capsules are this project's choices; see sim/model_data.py, which generates this file.
  Frames: x forward, y left, z up at the zero configuration; units SI.
-->
<mujoco model="zmp_walk_legs">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" integrator="implicitfast" gravity="0 0 -9.81"/>
  <default>
    <joint damping="10" armature="0.1"/>
    <position inheritrange="0"/>
    <default class="body">
      <geom contype="2" conaffinity="1" rgba="0.7 0.7 0.75 1"/>
    </default>
    <default class="foot">
      <geom contype="2" conaffinity="1" friction="1 0.02 0.001"
            solref="0.01 1" rgba="0.3 0.3 0.35 1"/>
    </default>
    <default class="floor">
      <geom contype="1" conaffinity="2" friction="1 0.02 0.001"
            solref="0.01 1" rgba="0.8 0.85 0.8 1"/>
    </default>
  </default>
  <visual>
    <headlight ambient="0.35 0.35 0.35" diffuse="0.6 0.6 0.6" specular="0.1 0.1 0.1"/>
  </visual>
  <asset>
    <texture name="floor_grid" type="2d" builtin="checker" rgb1="0.82 0.86 0.82"
             rgb2="0.68 0.72 0.68" width="256" height="256"/>
    <material name="floor_grid" texture="floor_grid" texrepeat="10 10" texuniform="true"/>
  </asset>
  <custom>
    <numeric name="velocity_limit:left_hip_yaw" data="2.35"/>
    <numeric name="velocity_limit:left_hip_roll" data="2.27"/>
    <numeric name="velocity_limit:left_hip_pitch" data="3.64"/>
    <numeric name="velocity_limit:left_knee" data="3.225"/>
    <numeric name="velocity_limit:left_ankle_pitch" data="2.44"/>
    <numeric name="velocity_limit:left_ankle_roll" data="2.27"/>
    <numeric name="velocity_limit:right_hip_yaw" data="2.35"/>
    <numeric name="velocity_limit:right_hip_roll" data="2.27"/>
    <numeric name="velocity_limit:right_hip_pitch" data="3.64"/>
    <numeric name="velocity_limit:right_knee" data="3.225"/>
    <numeric name="velocity_limit:right_ankle_pitch" data="2.44"/>
    <numeric name="velocity_limit:right_ankle_roll" data="2.27"/>
  </custom>
  <worldbody>
    <light pos="0 0 3" dir="0 0 -1" directional="true"/>
    <geom name="floor" type="plane" size="0 0 0.05" class="floor" material="floor_grid"/>
    <body name="base" pos="0 0 0.86053">
      <freejoint name="root"/>
      <inertial pos="0 0 -0.015" mass="37" diaginertia="0.633933333333333 0.555 0.633933333333333"/>
      <geom name="base_geom" type="box" pos="0 0 -0.015" size="0.15 0.17 0.15"
            class="body"/>
      <site name="imu" pos="0 0 0" size="0.01"/>
      <body name="left_hip_yaw_link" pos="0 0.075 -0.14353">
        <joint name="left_hip_yaw" axis="0 0 1" range="-0.7853981634 0.5235987756"/>
        <inertial pos="-0.02571 0 0.02557" mass="1.02901" fullinertia="0.00132187534 0.0018528617 0.00084231334 1.514e-08 0.00040022268 5.0713e-07"/>
        <body name="left_hip_roll_link" pos="0 0 0">
          <joint name="left_hip_roll" axis="1 0 0" range="-0.2617993878 0.5235987756"/>
          <inertial pos="-0.01125 0.00881 -0.000570000000000001" mass="0.69621" fullinertia="0.00084196694 0.00039794844 0.0008416476 2.668971e-05 -6.67199e-06 2.68743e-06"/>
          <body name="left_hip_pitch_link" pos="0 0 0">
            <joint name="left_hip_pitch" axis="0 1 0" range="-1.745329252 0.7853981634"/>
            <inertial pos="0.01646 0.01793 -0.14784" mass="3.97852" fullinertia="0.02850097402 0.02632392239 0.00507885174 -3.04787400000003e-05 -0.000340764209999998 0.00225952731"/>
            <geom name="left_hip_pitch_geom" type="capsule" fromto="0 0 -0.05 0 0 -0.25" size="0.05" class="body"/>
            <body name="left_knee_link" pos="0 0 -0.3">
              <joint name="left_knee" axis="0 1 0" range="0 2.617993878"/>
              <inertial pos="0.00220000000000001 0.02189 -0.14618" mass="2.86055" fullinertia="0.02470649045 0.02272322206 0.00361006492 -8.129755e-05 0.000122182080000001 -0.00160208242"/>
              <geom name="left_knee_geom" type="capsule" fromto="0 0 -0.05 0 0 -0.25" size="0.045" class="body"/>
              <body name="left_ankle_pitch_link" pos="0 0 -0.3">
                <joint name="left_ankle_pitch" axis="0 1 0" range="-1.745329252 0.7853981634"/>
                <inertial pos="-0.01119 0.00859 0.000279999999999999" mass="0.68213" fullinertia="0.00082074105 0.00037614067 0.00082035023 2.892247e-05 4.8534e-07 -2.26301e-06"/>
                <body name="left_ankle_roll_link" pos="0 0 0">
                  <joint name="left_ankle_roll" axis="1 0 0" range="-0.5235987756 0.2617993878"/>
                  <inertial pos="-0.00497 0.00336 -0.06111" mass="2.00843" fullinertia="0.00353091463 0.00532618026 0.00366502559 0.00012133755 -0.00112439297 -0.00020479295"/>
                  <body name="left_sole" pos="0 0 -0.117">
                    <inertial pos="0 0 0" mass="0.001" diaginertia="1e-7 1e-7 1e-7"/>
                    <geom name="left_foot" type="box" pos="0.025 0.01 0.01" size="0.105 0.07 0.01" class="foot"/>
                    <site name="left_sole_site" pos="0 0 0" size="0.01"/>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
      <body name="right_hip_yaw_link" pos="0 -0.075 -0.14353">
        <joint name="right_hip_yaw" axis="0 0 1" range="-0.5235987756 0.7853981634"/>
        <inertial pos="-0.02571 0 0.02557" mass="1.02901" fullinertia="0.00132187534 0.0018528617 0.00084231334 -1.514e-08 0.00040022268 -5.0713e-07"/>
        <body name="right_hip_roll_link" pos="0 0 0">
          <joint name="right_hip_roll" axis="1 0 0" range="-0.5235987756 0.2617993878"/>
          <inertial pos="-0.01125 -0.00881 -0.000570000000000001" mass="0.69621" fullinertia="0.00084196694 0.00039794844 0.0008416476 -2.668971e-05 -6.67199e-06 -2.68743e-06"/>
          <body name="right_hip_pitch_link" pos="0 0 0">
            <joint name="right_hip_pitch" axis="0 1 0" range="-1.745329252 0.7853981634"/>
            <inertial pos="0.01646 -0.01793 -0.14784" mass="3.97852" fullinertia="0.02850097402 0.02632392239 0.00507885174 3.04787400000003e-05 -0.000340764209999998 -0.00225952731"/>
            <geom name="right_hip_pitch_geom" type="capsule" fromto="0 0 -0.05 0 0 -0.25" size="0.05" class="body"/>
            <body name="right_knee_link" pos="0 0 -0.3">
              <joint name="right_knee" axis="0 1 0" range="0 2.617993878"/>
              <inertial pos="0.00220000000000001 -0.02189 -0.14618" mass="2.86055" fullinertia="0.02470649045 0.02272322206 0.00361006492 8.129755e-05 0.000122182080000001 0.00160208242"/>
              <geom name="right_knee_geom" type="capsule" fromto="0 0 -0.05 0 0 -0.25" size="0.045" class="body"/>
              <body name="right_ankle_pitch_link" pos="0 0 -0.3">
                <joint name="right_ankle_pitch" axis="0 1 0" range="-1.745329252 0.7853981634"/>
                <inertial pos="-0.01119 -0.00859 0.000279999999999999" mass="0.68213" fullinertia="0.00082074105 0.00037614067 0.00082035023 -2.892247e-05 4.8534e-07 2.26301e-06"/>
                <body name="right_ankle_roll_link" pos="0 0 0">
                  <joint name="right_ankle_roll" axis="1 0 0" range="-0.2617993878 0.5235987756"/>
                  <inertial pos="-0.00497 -0.00336 -0.06111" mass="2.00843" fullinertia="0.00353091463 0.00532618026 0.00366502559 -0.00012133755 -0.00112439297 0.00020479295"/>
                  <body name="right_sole" pos="0 0 -0.117">
                    <inertial pos="0 0 0" mass="0.001" diaginertia="1e-7 1e-7 1e-7"/>
                    <geom name="right_foot" type="box" pos="0.025 -0.01 0.01" size="0.105 0.07 0.01" class="foot"/>
                    <site name="right_sole_site" pos="0 0 0" size="0.01"/>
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
    <position name="left_hip_yaw" joint="left_hip_yaw" kp="3000" ctrlrange="-0.7853981634 0.5235987756" forcerange="-42.7 42.7"/>
    <position name="left_hip_roll" joint="left_hip_roll" kp="3000" ctrlrange="-0.2617993878 0.5235987756" forcerange="-64 64"/>
    <position name="left_hip_pitch" joint="left_hip_pitch" kp="3000" ctrlrange="-1.745329252 0.7853981634" forcerange="-55.7 55.7"/>
    <position name="left_knee" joint="left_knee" kp="3000" ctrlrange="0 2.617993878" forcerange="-138.3 138.3"/>
    <position name="left_ankle_pitch" joint="left_ankle_pitch" kp="3000" ctrlrange="-1.745329252 0.7853981634" forcerange="-80.9 80.9"/>
    <position name="left_ankle_roll" joint="left_ankle_roll" kp="3000" ctrlrange="-0.5235987756 0.2617993878" forcerange="-64 64"/>
    <position name="right_hip_yaw" joint="right_hip_yaw" kp="3000" ctrlrange="-0.5235987756 0.7853981634" forcerange="-42.7 42.7"/>
    <position name="right_hip_roll" joint="right_hip_roll" kp="3000" ctrlrange="-0.5235987756 0.2617993878" forcerange="-64 64"/>
    <position name="right_hip_pitch" joint="right_hip_pitch" kp="3000" ctrlrange="-1.745329252 0.7853981634" forcerange="-55.7 55.7"/>
    <position name="right_knee" joint="right_knee" kp="3000" ctrlrange="0 2.617993878" forcerange="-138.3 138.3"/>
    <position name="right_ankle_pitch" joint="right_ankle_pitch" kp="3000" ctrlrange="-1.745329252 0.7853981634" forcerange="-80.9 80.9"/>
    <position name="right_ankle_roll" joint="right_ankle_roll" kp="3000" ctrlrange="-0.2617993878 0.5235987756" forcerange="-64 64"/>
  </actuator>
  <sensor>
    <force name="left_ft_force" site="left_sole_site"/>
    <torque name="left_ft_torque" site="left_sole_site"/>
    <force name="right_ft_force" site="right_sole_site"/>
    <torque name="right_ft_torque" site="right_sole_site"/>
  </sensor>
  <keyframe>
    <key name="home" qpos="-0.0249310844712979 0 0.750003195522776 1 0 0 0 0 0 -0.665764463950667 1.22974783585447 -0.563983371903802 0 0 0 -0.665764463950667 1.22974783585447 -0.563983371903802 0" ctrl="6.98586650517632e-06 -1.48605803061412e-06 -0.665879943767704 1.2163159695198 -0.563944535978485 -0.000547117487566724 -6.98586650517634e-06 1.48605803061276e-06 -0.665879943767704 1.2163159695198 -0.563944535978485 0.000547117487566724"/>
  </keyframe>
</mujoco>
