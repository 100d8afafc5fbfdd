<!-- The benchmark scene: the wx250s at the back edge of the counter, facing +x, the toy kitchen,
     three D435-like cameras (vertical field of view 42.5 deg) and an overview camera. -->
<mujoco model="kitchen_scene">
  <include file="wx250s.xml"/>
  <include file="kitchen.xml"/>

  <option timestep="0.002" integrator="implicitfast" cone="elliptic" impratio="10"
          solver="Newton" tolerance="1e-8" iterations="50" noslip_iterations="0"/>

  <visual>
    <!-- Software GL: no shadow map, no MSAA, coarse primitives. See kitchen_sim/render.py. -->
    <quality shadowsize="0" offsamples="0" numslices="16" numstacks="6" numquads="1"/>
    <global offwidth="640" offheight="480"/>
    <headlight ambient="0.35 0.35 0.35" diffuse="0.45 0.45 0.45" specular="0 0 0"/>
    <map znear="0.01" zfar="10"/>
  </visual>

  <worldbody>
    <light name="ceiling" pos="0.3 0 1.5" dir="0 0 -1" directional="true" castshadow="false"
           diffuse="0.5 0.5 0.5" specular="0.05 0.05 0.05"/>
    <camera name="top" pos="0.26 -0.09 1.0" xyaxes="0 -1 0 1 0 0" fovy="42.5"/>
    <camera name="side" pos="0.30 0.78 0.42" xyaxes="-1 0 0 0 -0.42 0.91" fovy="42.5"/>
    <camera name="overview" pos="0.95 -0.75 0.75" xyaxes="0.62 0.78 0 -0.42 0.34 0.84" fovy="45"/>
  </worldbody>

  <keyframe>
    <!-- Arm above the counter, gripper pointing down, fingers open. Kitchen objects: as placed. -->
    <key name="home" qpos="0 -0.179 0.3679 0 1.3819 0 0.037 -0.037"
         ctrl="0 -0.179 0.3679 0 1.3819 0 0.037"/>
  </keyframe>
</mujoco>
