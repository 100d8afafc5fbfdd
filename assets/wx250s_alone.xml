<!-- The wx250s on its own: the arm on a floor plane, for tests and for checking the arm's
     kinematics and control without the kitchen. Same solver options as kitchen_scene.xml. -->
<mujoco model="wx250s_alone">
  <include file="wx250s.xml"/>

  <option timestep="0.002" integrator="implicitfast" cone="elliptic" impratio="10"
          solver="Newton" tolerance="1e-8" iterations="50" noslip_iterations="0"/>

  <worldbody>
    <light name="ceiling" pos="0 0 1.5" dir="0 0 -1" directional="true" castshadow="false"/>
    <geom name="floor" type="plane" size="1 1 0.05" rgba="0.8 0.8 0.8 1"/>
  </worldbody>

  <keyframe>
    <!-- Gripper pointing down, fingers open, as in kitchen_scene.xml. -->
    <key name="home" qpos="0 -0.179 0.3679 0 1.3819 0 0.037 -0.037"
         ctrl="0 -0.179 0.3679 0 1.3819 0 0.037"/>
  </keyframe>
</mujoco>
