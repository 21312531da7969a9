<!-- Laser end-effector mounted on the UR5 flange (tool0). Its local +z is the flange normal;
     the site `laser` sits at the nozzle exit and its +z is the beam direction. -->
<mujoco model="laser_tool">
  <asset>
    <material name="laser_housing" rgba="0.15 0.16 0.18 1" specular="0.5"/>
    <material name="laser_ring" rgba="0.85 0.12 0.10 1"/>
  </asset>
  <worldbody>
    <body name="laser_tool">
      <inertial pos="0 0 0.06" mass="0.6" diaginertia="0.0008 0.0008 0.0002"/>
      <geom name="laser_flange" type="cylinder" size="0.032 0.006" pos="0 0 0.006" material="laser_housing"/>
      <geom name="laser_housing" type="cylinder" size="0.022 0.05" pos="0 0 0.062" material="laser_housing"/>
      <geom name="laser_ring" type="cylinder" size="0.0225 0.004" pos="0 0 0.1" material="laser_ring"/>
      <geom name="laser_nozzle" type="cylinder" size="0.008 0.012" pos="0 0 0.124" material="laser_housing"/>
      <site name="laser" pos="0 0 0.136" size="0.0015" rgba="1 0.1 0.1 1"/>
    </body>
  </worldbody>
</mujoco>
