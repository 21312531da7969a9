<!-- Fixed parts of the lasersim work cell: options, visual settings, materials, key light.
     The tissue block, the table, the floor (in that order: MuJoCo draws opaque geoms in model order,
     and front to back lets the depth test reject hidden fragments), the cameras and the robot mount are placed in code
     (lasersim.envs.scene) from a SceneConfig. -->
<mujoco model="lasersim_workcell">
  <compiler angle="radian" autolimits="true"/>
  <!-- The arm never touches anything: the IK keeps it clear (mink collision avoidance against
       proxy geoms), so physics contacts are off; hfield-vs-mesh collision would be costly. -->
  <option timestep="0.002" integrator="implicitfast">
    <flag contact="disable"/>
  </option>
  <visual>
    <global offwidth="640" offheight="480"/>
    <quality shadowsize="0" offsamples="0"/>
    <headlight ambient="0.22 0.22 0.22" diffuse="0.1 0.1 0.1" specular="0.05 0.05 0.05"/>
    <rgba haze="0.15 0.25 0.35 1"/>
    <!-- near clipping at 1 mm (0.0007 x the ~1.4 m extent): the close-up sits 2-3 cm from the tissue -->
    <map znear="0.0007"/>
  </visual>
  <asset>
    <texture name="floor_checker" type="2d" builtin="checker" rgb1="0.32 0.34 0.36" rgb2="0.26 0.28 0.30"
             width="256" height="256"/>
    <material name="floor" texture="floor_checker" texrepeat="6 6" reflectance="0"/>
    <material name="table" rgba="0.55 0.57 0.60 1" reflectance="0"/>
    <material name="pedestal" rgba="0.35 0.37 0.40 1"/>
    <material name="arm" rgba="0.70 0.74 0.78 1"/>
    <material name="tissue" rgba="0.86 0.52 0.50 1" specular="0.3" shininess="0.4"/>
  </asset>
  <worldbody>
    <light name="key" directional="true" pos="0.5 -0.5 2.5" dir="-0.2 0.2 -1" castshadow="false"
           diffuse="0.3 0.3 0.3"/>
    <!-- The low, raking light that shows the craters' relief is placed in code (lasersim.envs.scene). -->
  </worldbody>
</mujoco>
