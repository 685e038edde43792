<!-- A test chain for Robot.from_mjcf: hinge and slide joints, anchors off the body origin, a joint reference,
     rotated body frames, rotated inertial frames (quat and fullinertia), armature, damping, frictionloss, a body
     with two joints, a welded body on the chain, a finger (slide) off the chain, a tool site, actuator limits. -->
<mujoco model="mjcf_chain">
  <compiler angle="radian" autolimits="true"/>
  <option gravity="0 0 -9.81"/>
  <worldbody>
    <body name="base_plate" pos="0.1 0 0.05">
      <geom type="box" size="0.1 0.1 0.02" mass="4"/>
      <body name="l1" pos="0 0 0.1" quat="0.9659258 0 0 0.2588190">
        <joint name="j1" type="hinge" axis="0 0 1" pos="0.02 0 0" range="-2.5 2.5" armature="0.05" damping="0.4"
               frictionloss="0.2"/>
        <inertial pos="0.01 0.02 0.15" quat="0.9238795 0.3826834 0 0" mass="2.5" diaginertia="0.03 0.02 0.01"/>
        <body name="l2" pos="0 0 0.3" quat="0.7071068 0.7071068 0 0">
          <joint name="j2" type="hinge" axis="0 0 1" pos="0 0.01 0.02" ref="0.3" range="-2 2" armature="0.02"
                 damping="0.1"/>
          <inertial pos="0.12 0.01 0" mass="1.5" fullinertia="0.01 0.02 0.025 0.001 -0.0005 0.0008"/>
          <body name="carriage" pos="0.25 0 0">
            <joint name="s3" type="slide" axis="1 0 0" range="-0.1 0.2" armature="0.5" damping="2"/>
            <inertial pos="0.02 0 0.01" mass="0.8" diaginertia="0.002 0.003 0.0025"/>
            <body name="bracket" pos="0.05 0.02 0" euler="0.2 0 0">
              <geom type="box" size="0.02 0.02 0.02" mass="0.3"/>
              <body name="wrist" pos="0.04 0 0">
                <joint name="j4" type="hinge" axis="0 1 0" range="-1.5 1.5"/>
                <joint name="j5" type="hinge" axis="1 0 0" pos="0.01 0 0" range="-1.5 1.5" armature="0.01"/>
                <inertial pos="0.05 0 0" quat="0.9659258 0 0.2588190 0" mass="0.6" diaginertia="0.001 0.0012 0.0008"/>
                <site name="tool" pos="0.1 0 0.01" euler="0 0.3 0"/>
                <body name="finger" pos="0.08 0.02 0">
                  <joint name="finger_slide" type="slide" axis="0 1 0" range="0 0.04"/>
                  <geom type="box" size="0.01 0.005 0.02" mass="0.05"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor joint="j1" ctrlrange="-1 1" gear="80"/>
    <motor joint="j2" forcerange="-40 40" ctrlrange="-100 100"/>
    <position joint="s3" kp="100" ctrlrange="-0.1 0.2" forcerange="-150 150"/>
    <motor joint="j4" ctrlrange="-12 12"/>
  </actuator>
</mujoco>
