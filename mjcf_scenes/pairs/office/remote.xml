<mujoco model="office_remote">
  <compiler angle="degree"/>
  <visual><global offwidth="1280" offheight="720"/></visual>
  <worldbody>
    <light name="sun" pos="2 1.6 4" dir="0 0 -1" directional="true"/>
    <geom name="floor" type="plane" pos="2 1.6 0" size="2.5 2.1 0.05" rgba="0.85 0.85 0.8 1"/>
    <site name="room.0" pos="0 0 0" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
    <site name="room.1" pos="4 0 0" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
    <site name="room.2" pos="4 3.2 0" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
    <site name="room.3" pos="0 3.2 0" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
    <site name="cp.floor.0" pos="0 0 0" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
    <site name="cp.floor.1" pos="4 0 0" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
    <site name="cp.floor.2" pos="4 3.2 0" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
    <site name="cp.floor.3" pos="0 3.2 0" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
    <site name="cp.floor.4" pos="1.33333 0 0" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
    <site name="cp.floor.5" pos="2.66667 0 0" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
    <site name="cp.floor.6" pos="4 1.06667 0" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
    <site name="cp.floor.7" pos="4 2.13333 0" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
    <site name="cp.floor.8" pos="2.66667 3.2 0" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
    <site name="cp.floor.9" pos="1.33333 3.2 0" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
    <site name="cp.floor.10" pos="0 2.13333 0" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
    <site name="cp.floor.11" pos="0 1.06667 0" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
    <site name="cp.floor.12" pos="1.59 2.03 0" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
    <site name="cp.floor.13" pos="2.99 2.03 0" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
    <site name="cp.floor.14" pos="2.99 2.83 0" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
    <site name="cp.floor.15" pos="1.59 2.83 0" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
    <site name="cp.floor.16" pos="1.26 0.5 0" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
    <site name="cp.floor.17" pos="1.26 0.94 0" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
    <site name="cp.floor.18" pos="0.82 0.94 0" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
    <site name="cp.floor.19" pos="0.82 0.5 0" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
    <site name="cp.floor.20" pos="3.38113 0.77 0" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
    <site name="cp.floor.21" pos="3.07 1.08113 0" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
    <site name="cp.floor.22" pos="2.75887 0.77 0" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
    <site name="cp.floor.23" pos="3.07 0.458873 0" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
    <body name="table" pos="2.29 2.43 0" euler="0 0 0">
      <geom name="table.top" type="box" pos="0 0 0.72" size="0.7 0.4 0.02" rgba="0.55 0.38 0.24 1"/>
      <geom name="table.g1" type="box" pos="-0.64 -0.34 0.35" size="0.03 0.03 0.35" rgba="0.55 0.38 0.24 1"/>
      <geom name="table.g2" type="box" pos="-0.64 0.34 0.35" size="0.03 0.03 0.35" rgba="0.55 0.38 0.24 1"/>
      <geom name="table.g3" type="box" pos="0.64 -0.34 0.35" size="0.03 0.03 0.35" rgba="0.55 0.38 0.24 1"/>
      <geom name="table.g4" type="box" pos="0.64 0.34 0.35" size="0.03 0.03 0.35" rgba="0.55 0.38 0.24 1"/>
      <site name="cp.table.0" pos="-0.7 -0.4 0.74" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
      <site name="cp.table.1" pos="-0.7 0.4 0.74" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
      <site name="cp.table.2" pos="0.7 -0.4 0.74" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
      <site name="cp.table.3" pos="0.7 0.4 0.74" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
      <site name="cp.table.4" pos="0 0 0.74" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
      <site name="cp.table.5" pos="-0.64 -0.34 0" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
      <site name="cp.table.6" pos="-0.64 0.34 0" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
      <site name="cp.table.7" pos="0.64 -0.34 0" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
      <site name="cp.table.8" pos="0.64 0.34 0" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
    </body>
    <body name="chair_1" pos="1.04 0.72 0" euler="0 0 90">
      <geom name="chair_1.seat" type="box" pos="0 0 0.425" size="0.22 0.22 0.025" rgba="0.55 0.38 0.24 1"/>
      <geom name="chair_1.g1" type="box" pos="-0.19 -0.19 0.2" size="0.02 0.02 0.2" rgba="0.55 0.38 0.24 1"/>
      <geom name="chair_1.g2" type="box" pos="-0.19 0.19 0.2" size="0.02 0.02 0.2" rgba="0.55 0.38 0.24 1"/>
      <geom name="chair_1.g3" type="box" pos="0.19 -0.19 0.2" size="0.02 0.02 0.2" rgba="0.55 0.38 0.24 1"/>
      <geom name="chair_1.g4" type="box" pos="0.19 0.19 0.2" size="0.02 0.02 0.2" rgba="0.55 0.38 0.24 1"/>
      <geom name="chair_1.back" type="box" pos="-0.2 0 0.675" size="0.02 0.22 0.225" rgba="0.55 0.38 0.24 1"/>
      <site name="cp.chair_1.0" pos="-0.19 -0.19 0" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
      <site name="cp.chair_1.1" pos="-0.19 0.19 0" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
      <site name="cp.chair_1.2" pos="0.19 -0.19 0" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
      <site name="cp.chair_1.3" pos="0.19 0.19 0" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
      <site name="cp.chair_1.4" pos="-0.22 -0.22 0.45" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
      <site name="cp.chair_1.5" pos="-0.22 0.22 0.45" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
      <site name="cp.chair_1.6" pos="0.22 -0.22 0.45" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
      <site name="cp.chair_1.7" pos="0.22 0.22 0.45" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
      <site name="cp.chair_1.8" pos="0 0 0.45" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
      <site name="cp.chair_1.9" pos="0.22 0 0.45" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
      <site name="cp.chair_1.10" pos="-0.22 -0.22 0.9" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
      <site name="cp.chair_1.11" pos="-0.22 0.22 0.9" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
      <site name="cp.chair_1.12" pos="-0.18 -0.22 0.675" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
      <site name="cp.chair_1.13" pos="-0.18 0.22 0.675" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
    </body>
    <body name="chair_2" pos="3.07 0.77 0" euler="0 0 135">
      <geom name="chair_2.seat" type="box" pos="0 0 0.425" size="0.22 0.22 0.025" rgba="0.55 0.38 0.24 1"/>
      <geom name="chair_2.g1" type="box" pos="-0.19 -0.19 0.2" size="0.02 0.02 0.2" rgba="0.55 0.38 0.24 1"/>
      <geom name="chair_2.g2" type="box" pos="-0.19 0.19 0.2" size="0.02 0.02 0.2" rgba="0.55 0.38 0.24 1"/>
      <geom name="chair_2.g3" type="box" pos="0.19 -0.19 0.2" size="0.02 0.02 0.2" rgba="0.55 0.38 0.24 1"/>
      <geom name="chair_2.g4" type="box" pos="0.19 0.19 0.2" size="0.02 0.02 0.2" rgba="0.55 0.38 0.24 1"/>
      <geom name="chair_2.back" type="box" pos="-0.2 0 0.675" size="0.02 0.22 0.225" rgba="0.55 0.38 0.24 1"/>
      <site name="cp.chair_2.0" pos="-0.19 -0.19 0" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
      <site name="cp.chair_2.1" pos="-0.19 0.19 0" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
      <site name="cp.chair_2.2" pos="0.19 -0.19 0" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
      <site name="cp.chair_2.3" pos="0.19 0.19 0" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
      <site name="cp.chair_2.4" pos="-0.22 -0.22 0.45" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
      <site name="cp.chair_2.5" pos="-0.22 0.22 0.45" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
      <site name="cp.chair_2.6" pos="0.22 -0.22 0.45" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
      <site name="cp.chair_2.7" pos="0.22 0.22 0.45" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
      <site name="cp.chair_2.8" pos="0 0 0.45" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
      <site name="cp.chair_2.9" pos="0.22 0 0.45" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
      <site name="cp.chair_2.10" pos="-0.22 -0.22 0.9" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
      <site name="cp.chair_2.11" pos="-0.22 0.22 0.9" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
      <site name="cp.chair_2.12" pos="-0.18 -0.22 0.675" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
      <site name="cp.chair_2.13" pos="-0.18 0.22 0.675" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
    </body>
  </worldbody>
</mujoco>
