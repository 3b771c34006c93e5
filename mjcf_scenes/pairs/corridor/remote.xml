<mujoco model="corridor_remote">
  <compiler angle="degree"/>
  <visual><global offwidth="1280" offheight="720"/></visual>
  <worldbody>
    <light name="sun" pos="4 0 4" dir="0 0 -1" directional="true"/>
    <geom name="floor" type="plane" pos="4 0 0" size="4.5 2 0.05" rgba="0.85 0.85 0.8 1"/>
    <site name="room.0" pos="0 -1.5 0" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
    <site name="room.1" pos="8 -1.5 0" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
    <site name="room.2" pos="8 1.5 0" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
    <site name="room.3" pos="0 1.5 0" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
    <site name="cp.floor.0" pos="0 -1.5 0" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
    <site name="cp.floor.1" pos="0 1.5 0" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
    <site name="cp.floor.2" pos="2 -1.5 0" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
    <site name="cp.floor.3" pos="2 1.5 0" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
    <site name="cp.floor.4" pos="6 -1.5 0" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
    <site name="cp.floor.5" pos="6 1.5 0" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
    <site name="cp.floor.6" pos="8 -1.5 0" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
    <site name="cp.floor.7" pos="8 1.5 0" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
    <site name="cp.floor.8" pos="0 0 0" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
    <site name="cp.floor.9" pos="8 0 0" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
    <site name="cp.floor.10" pos="3.7 0.9 0" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
    <site name="cp.floor.11" pos="4.3 0.9 0" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
    <site name="cp.floor.12" pos="4.3 1.5 0" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
    <site name="cp.floor.13" pos="3.7 1.5 0" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
    <site name="cp.floor.14" pos="3.7 -0.25 0" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
    <site name="cp.floor.15" pos="4.3 -0.25 0" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
    <site name="cp.floor.16" pos="4.3 0.35 0" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
    <site name="cp.floor.17" pos="3.7 0.35 0" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
    <body name="cabinet_a" pos="4 1.2 0" euler="0 0 0">
      <geom name="cabinet_a.top" type="box" pos="0 0 0.5" size="0.3 0.3 0.5" rgba="0.5 0.5 0.5 1"/>
      <site name="cp.cabinet_a.0" pos="-0.3 -0.3 0" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
      <site name="cp.cabinet_a.1" pos="-0.3 0.3 0" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
      <site name="cp.cabinet_a.2" pos="0.3 -0.3 0" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
      <site name="cp.cabinet_a.3" pos="0.3 0.3 0" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
      <site name="cp.cabinet_a.4" pos="-0.3 -0.3 1" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
      <site name="cp.cabinet_a.5" pos="-0.3 0.3 1" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
      <site name="cp.cabinet_a.6" pos="0.3 -0.3 1" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
      <site name="cp.cabinet_a.7" pos="0.3 0.3 1" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
    </body>
    <body name="cabinet_b" pos="4 0.05 0" euler="0 0 0">
      <geom name="cabinet_b.top" type="box" pos="0 0 0.5" size="0.3 0.3 0.5" rgba="0.5 0.5 0.5 1"/>
      <site name="cp.cabinet_b.0" pos="-0.3 -0.3 0" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
      <site name="cp.cabinet_b.1" pos="-0.3 0.3 0" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
      <site name="cp.cabinet_b.2" pos="0.3 -0.3 0" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
      <site name="cp.cabinet_b.3" pos="0.3 0.3 0" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
      <site name="cp.cabinet_b.4" pos="-0.3 -0.3 1" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
      <site name="cp.cabinet_b.5" pos="-0.3 0.3 1" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
      <site name="cp.cabinet_b.6" pos="0.3 -0.3 1" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
      <site name="cp.cabinet_b.7" pos="0.3 0.3 1" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
    </body>
  </worldbody>
</mujoco>
