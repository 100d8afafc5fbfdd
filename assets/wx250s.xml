<!-- WidowX-250 6DOF (wx250s), written for this project from the published kinematics.
     How every number was derived: assets/README.md. Frames: x forward, y left, z up; all link
     frames parallel to the base at q = 0 (an "L": upper arm up, forearm and gripper along +x).
     Included by the scene files; it holds no keyframe of its own (see wx250s_alone.xml). -->
<mujoco model="wx250s">
  <compiler angle="radian" autolimits="true"/>

  <default>
    <default class="wx250s">
      <joint frictionloss="0.1" armature="0.05" damping="0.3"/>
      <!-- Arm geoms collide with the kitchen (conaffinity 1 objects) but not with each other. -->
      <geom contype="2" conaffinity="1" condim="3" friction="0.8 0.005 0.0001"
            rgba="0.16 0.16 0.18 1" density="0"/>
      <position dampratio="1.0"/>
      <default class="arm_link">
        <geom type="box"/>
      </default>
      <default class="bracket">
        <geom rgba="0.55 0.55 0.58 1"/>
      </default>
      <default class="finger">
        <joint type="slide" axis="0 1 0" armature="0.01" damping="2" frictionloss="0.05"/>
        <!-- Finger pads: stiff, high-friction, torsional friction (condim 4) for handles. -->
        <geom type="box" condim="4" friction="1.5 0.01 0.0001" solref="0.004 1"
              solimp="0.95 0.99 0.001" rgba="0.1 0.1 0.1 1" priority="1"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="base_link" childclass="wx250s">
      <inertial pos="-0.0380446 0.000613892 0.0193354" mass="0.538736"
                diaginertia="2.52518e-3 2.11519e-3 6.90737e-4"/>
      <geom name="base_box" class="arm_link" pos="-0.04025 0 0.0358" size="0.11675 0.0765 0.0358"/>
      <body name="shoulder_link" pos="0 0 0.072" gravcomp="1">
        <inertial pos="2.23482e-5 4.14609e-5 0.0066287" mass="0.480879"
                  diaginertia="5.88946e-4 5.55655e-4 3.78999e-4"/>
        <joint name="waist" axis="0 0 1" range="-3.14158 3.14158"/>
        <geom name="shoulder_drum" type="cylinder" pos="0 0 0.0232" size="0.05 0.0262"/>
        <body name="upper_arm_link" pos="0 0 0.03865" gravcomp="1">
          <inertial pos="0.0171605 2.725e-7 0.191323" mass="0.430811"
                    diaginertia="3.64425e-3 3.463e-3 3.99348e-4"/>
          <joint name="shoulder" axis="0 1 0" range="-1.88496 1.98968"/>
          <geom name="shoulder_bracket" class="bracket" type="box" pos="0 0 0.01" size="0.016 0.05 0.024"/>
          <geom name="upper_arm_beam" type="capsule" fromto="0 0 0.02 0.04975 0 0.25" size="0.02"/>
          <body name="upper_forearm_link" pos="0.04975 0 0.25" gravcomp="1">
            <inertial pos="0.107963 0.000115876 0" mass="0.234589"
                      diaginertia="8.88e-4 8.87807e-4 3.97035e-5"/>
            <joint name="elbow" axis="0 1 0" range="-2.14675 1.60570"/>
            <geom name="elbow_drum" class="bracket" type="cylinder" zaxis="0 1 0" size="0.024 0.035"/>
            <geom name="upper_forearm_tube" type="capsule" fromto="0.02 0 0 0.175 0 0" size="0.018"/>
            <body name="lower_forearm_link" pos="0.175 0 0" gravcomp="1">
              <inertial pos="0.0374395 0.00522252 0" mass="0.220991"
                        diaginertia="1.834e-4 1.72527e-4 5.88633e-5"/>
              <joint name="forearm_roll" axis="1 0 0" range="-3.14158 3.14158"/>
              <geom name="lower_forearm_box" class="arm_link" pos="0.041 0.0054 0" size="0.0454 0.0299 0.0245"/>
              <body name="wrist_link" pos="0.075 0 0" gravcomp="1">
                <inertial pos="0.04236 -1.0663e-5 0.010577" mass="0.084957"
                          diaginertia="3.29057e-5 3.082e-5 2.68343e-5"/>
                <joint name="wrist_angle" axis="0 1 0" range="-1.74533 2.14675"/>
                <geom name="wrist_box" class="bracket" type="box" pos="0.0308 0 0.00765" size="0.0342 0.022 0.02765"/>
                <body name="gripper_link" pos="0.065 0 0" gravcomp="1">
                  <!-- Gripper body + servo horn + rail (bar), the URDF's 1 g dummy links dropped. -->
                  <inertial pos="0.0306 0 0.0095" mass="0.111424" diaginertia="6.0e-5 5.0e-5 4.0e-5"/>
                  <joint name="wrist_rotate" axis="1 0 0" range="-3.14158 3.14158"/>
                  <geom name="gripper_body" class="arm_link" pos="0.0215 0 0.00765" size="0.0215 0.02 0.02765"/>
                  <geom name="gripper_rail" class="bracket" type="box" pos="0.057 0 0.0045" size="0.014 0.05175 0.0245"/>
                  <site name="tool" pos="0.093575 0 0" size="0.004" rgba="1 0.2 0.2 0" group="4"/>
                  <camera name="hand" pos="0.075 0 0.05" xyaxes="0 -1 0 0.507 0 0.862" fovy="42.5"/>
                  <body name="left_finger_link" pos="0.066 0.037 0" childclass="finger" gravcomp="1">
                    <inertial pos="0.013816 0 0" mass="0.016246" diaginertia="4.79509e-6 3.7467e-6 1.48651e-6"/>
                    <joint name="left_finger" range="0.015 0.037" ref="0.037"/>
                    <geom name="left_finger_pad" pos="0.0156 -0.002 0" size="0.0276 0.007 0.0145"/>
                  </body>
                  <body name="right_finger_link" pos="0.066 -0.037 0" childclass="finger" gravcomp="1">
                    <inertial pos="0.013816 0 0" mass="0.016246" diaginertia="4.79509e-6 3.7467e-6 1.48651e-6"/>
                    <joint name="right_finger" range="-0.037 -0.015" ref="-0.037"/>
                    <geom name="right_finger_pad" pos="0.0156 0.002 0" size="0.0276 0.007 0.0145"/>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <equality>
    <!-- The two fingers move as one, as the real linkage does (URDF mimic = -1). -->
    <joint name="finger_coupling" joint1="right_finger" joint2="left_finger" polycoef="0 -1 0 0 0"
           solref="0.005 1"/>
  </equality>

  <actuator>
    <position name="waist" class="wx250s" joint="waist" kp="80" ctrlrange="-3.14158 3.14158" forcerange="-8 8"/>
    <position name="shoulder" class="wx250s" joint="shoulder" kp="160" ctrlrange="-1.88496 1.98968" forcerange="-16 16"/>
    <position name="elbow" class="wx250s" joint="elbow" kp="120" ctrlrange="-2.14675 1.60570" forcerange="-16 16"/>
    <position name="forearm_roll" class="wx250s" joint="forearm_roll" kp="40" ctrlrange="-3.14158 3.14158" forcerange="-8 8"/>
    <position name="wrist_angle" class="wx250s" joint="wrist_angle" kp="60" ctrlrange="-1.74533 2.14675" forcerange="-8 8"/>
    <position name="wrist_rotate" class="wx250s" joint="wrist_rotate" kp="20" ctrlrange="-3.14158 3.14158" forcerange="-3 3"/>
    <position name="gripper" class="wx250s" joint="left_finger" kp="2500" ctrlrange="0.015 0.037" forcerange="-15 15"/>
  </actuator>
</mujoco>
