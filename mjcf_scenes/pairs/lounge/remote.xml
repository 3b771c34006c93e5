<mujoco model="lounge_remote">
  <compiler angle="degree"/>
  <visual><global offwidth="1280" offheight="720"/></visual>
  <worldbody>
    <light name="sun" pos="3.25 2.75 4" dir="0 0 -1" directional="true"/>
    <geom name="floor" type="plane" pos="3.25 2.75 0" size="3.75 3.25 0.05" rgba="0.85 0.85 0.8 1"/>
    <site name="room.0" pos="0 0 0" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
    <site name="room.1" pos="6.5 0 0" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
    <site name="room.2" pos="6.5 4 0" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
    <site name="room.3" pos="5 5.5 0" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
    <site name="room.4" pos="0 5.5 0" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
    <site name="cp.floor.0" pos="0 0 0" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
    <site name="cp.floor.1" pos="6.5 0 0" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
    <site name="cp.floor.2" pos="6.5 4 0" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
    <site name="cp.floor.3" pos="0 5.5 0" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
    <site name="cp.floor.4" pos="5 5.5 0" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
    <site name="cp.floor.5" pos="2.16667 0 0" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
    <site name="cp.floor.6" pos="4.33333 0 0" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
    <site name="cp.floor.7" pos="6.5 1.33333 0" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
    <site name="cp.floor.8" pos="6.5 2.66667 0" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
    <site name="cp.floor.9" pos="6 4.5 0" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
    <site name="cp.floor.10" pos="5.5 5 0" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
    <site name="cp.floor.11" pos="3.33333 5.5 0" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
    <site name="cp.floor.12" pos="1.66667 5.5 0" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
    <site name="cp.floor.13" pos="0 3.66667 0" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
    <site name="cp.floor.14" pos="0 1.83333 0" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
    <site name="cp.floor.15" pos="1.02921 4.88177 0" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
    <site name="cp.floor.16" pos="1.30966 4.11122 0" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
    <site name="cp.floor.17" pos="2.13659 4.4122 0" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
    <site name="cp.floor.18" pos="1.85614 5.18275 0" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
    <site name="cp.floor.19" pos="1.35101 2.96697 0" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
    <site name="cp.floor.20" pos="2.33582 3.14062 0" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
    <site name="cp.floor.21" pos="2.24899 3.63303 0" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
    <site name="cp.floor.22" pos="1.26418 3.45938 0" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
    <site name="cp.floor.23" pos="4.62679 1.62679 0" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
    <site name="cp.floor.24" pos="4.97321 1.82679 0" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
    <site name="cp.floor.25" pos="4.77321 2.17321 0" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
    <site name="cp.floor.26" pos="4.42679 1.97321 0" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
    <body name="armchair" pos="1.6 4.6 0" euler="0 0 -70">
      <geom name="armchair.g0" type="box" pos="0 0 0.17" size="0.3 0.3 0.17" rgba="0.25 0.35 0.55 1"/>
      <geom name="armchair.seat" type="box" pos="0 0 0.4" size="0.3 0.3 0.06" rgba="0.25 0.35 0.55 1"/>
      <geom name="armchair.g2" type="box" pos="0 0.37 0.33" size="0.36 0.07 0.33" rgba="0.25 0.35 0.55 1"/>
      <geom name="armchair.g3" type="box" pos="0 -0.37 0.33" size="0.36 0.07 0.33" rgba="0.25 0.35 0.55 1"/>
      <geom name="armchair.back" type="box" pos="-0.38 0 0.435" size="0.08 0.44 0.435" rgba="0.25 0.35 0.55 1"/>
      <site name="cp.armchair.0" pos="-0.3 -0.3 0.46" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
      <site name="cp.armchair.1" pos="-0.3 0.3 0.46" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
      <site name="cp.armchair.2" pos="0.3 -0.3 0.46" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
      <site name="cp.armchair.3" pos="0.3 0.3 0.46" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
      <site name="cp.armchair.4" pos="0 0 0.46" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
      <site name="cp.armchair.5" pos="-0.36 -0.44 0.66" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
      <site name="cp.armchair.6" pos="-0.36 0.44 0.66" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
      <site name="cp.armchair.7" pos="0.36 -0.44 0.66" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
      <site name="cp.armchair.8" pos="0.36 0.44 0.66" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
      <site name="cp.armchair.9" pos="-0.46 -0.44 0.87" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
      <site name="cp.armchair.10" pos="-0.46 0.44 0.87" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
      <site name="cp.armchair.11" pos="-0.3 0 0.67" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
      <site name="cp.armchair.12" pos="-0.46 -0.44 0" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
      <site name="cp.armchair.13" pos="-0.46 0.44 0" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
      <site name="cp.armchair.14" pos="0.36 -0.44 0" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
      <site name="cp.armchair.15" pos="0.36 0.44 0" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
    </body>
    <body name="coffee_table" pos="1.8 3.3 0" euler="0 0 10">
      <geom name="coffee_table.top" type="box" pos="0 0 0.38" size="0.5 0.25 0.02" rgba="0.55 0.38 0.24 1"/>
      <geom name="coffee_table.g1" type="box" pos="-0.44 -0.19 0.18" size="0.03 0.03 0.18" rgba="0.55 0.38 0.24 1"/>
      <geom name="coffee_table.g2" type="box" pos="-0.44 0.19 0.18" size="0.03 0.03 0.18" rgba="0.55 0.38 0.24 1"/>
      <geom name="coffee_table.g3" type="box" pos="0.44 -0.19 0.18" size="0.03 0.03 0.18" rgba="0.55 0.38 0.24 1"/>
      <geom name="coffee_table.g4" type="box" pos="0.44 0.19 0.18" size="0.03 0.03 0.18" rgba="0.55 0.38 0.24 1"/>
      <site name="cp.coffee_table.0" pos="-0.5 -0.25 0.4" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
      <site name="cp.coffee_table.1" pos="-0.5 0.25 0.4" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
      <site name="cp.coffee_table.2" pos="0.5 -0.25 0.4" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
      <site name="cp.coffee_table.3" pos="0.5 0.25 0.4" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
      <site name="cp.coffee_table.4" pos="0 0 0.4" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
      <site name="cp.coffee_table.5" pos="-0.44 -0.19 0" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
      <site name="cp.coffee_table.6" pos="-0.44 0.19 0" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
      <site name="cp.coffee_table.7" pos="0.44 -0.19 0" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
      <site name="cp.coffee_table.8" pos="0.44 0.19 0" size="0.02" rgba="1 0.2 0.2 1" group="4"/>
    </body>
    <body name="stool" pos="4.7 1.9 0" euler="0 0 30">
      <geom name="stool.g0" type="cylinder" pos="0 0 0.01" size="0.2 0.01" rgba="0.6 0.6 0.62 1"/>
      <geom name="stool.g1" type="cylinder" pos="0 0 0.235" size="0.03 0.215" rgba="0.6 0.6 0.62 1"/>
      <geom name="stool.seat" type="cylinder" pos="0 0 0.475" size="0.17 0.025" rgba="0.25 0.35 0.55 1"/>
    </body>
  </worldbody>
</mujoco>
