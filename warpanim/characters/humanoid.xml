<mujoco model="warpanim_humanoid">
  <!-- Written by warpanim/characters/make_humanoid.py; edit that script, not this file. -->
  <compiler angle="degree" autolimits="true"/>
  <option timestep="0.001"/>
  <default>
    <joint type="hinge" armature="0.01" damping="0.5" limited="true"/>
    <geom contype="1" conaffinity="1" friction="1 0.005 0.0001" rgba="0.75 0.6 0.5 1"/>
    <motor gear="1" ctrllimited="true"/>
  </default>
  <worldbody>
    <geom name="floor" type="plane" size="0 0 0.05" rgba="0.4 0.45 0.5 1"/>
    <body name="pelvis" pos="0 0 0.928978">
      <freejoint name="root"/>
      <inertial pos="0 0 0.0568971" mass="7.819" diaginertia="0.0634306 0.0509157 0.0577863"/>
      <geom name="pelvis" type="capsule" fromto="0 -0.07 0.06 0 0.07 0.06" size="0.09"/>
      <body name="torso" pos="0 0 0.146453">
        <inertial pos="0 0 0.22667" mass="22.603" diaginertia="0.560863 0.414108 0.260315"/>
        <joint name="spine_flex" axis="0 1 0" range="-30 70"/>
        <joint name="spine_bend" axis="1 0 0" range="-35 35"/>
        <joint name="spine_rot" axis="0 0 1" range="-40 40"/>
        <geom name="trunk" type="box" pos="0 0 0.154098" size="0.100517 0.140724 0.134098"/>
        <geom name="chest" type="capsule" fromto="0 -0.12 0.308196 0 0.12 0.308196" size="0.08"/>
        <body name="head" pos="0 0 0.388196">
          <inertial pos="0 0 0.164253" mass="4.858" diaginertia="0.0265845 0.0286805 0.0197479"/>
          <joint name="neck_flex" axis="0 1 0" range="-60 50"/>
          <joint name="neck_bend" axis="1 0 0" range="-40 40"/>
          <joint name="neck_rot" axis="0 0 1" range="-70 70"/>
          <geom name="head" type="sphere" pos="0.01 0 0.176373" size="0.1"/>
        </body>
        <body name="upper_arm_l" pos="0 0.18093 0.363067">
          <inertial pos="0 0 -0.163438" mass="1.897" diaginertia="0.012354 0.0110059 0.00379694"/>
          <joint name="shoulder_flex_l" axis="0 -1 0" range="-50 170"/>
          <joint name="shoulder_abd_l" axis="1 0 0" range="-30 170"/>
          <joint name="shoulder_rot_l" axis="0 0 -1" range="-90 70"/>
          <geom name="upper_arm_l" type="capsule" fromto="0 0 -0.03 0 0 -0.253156" size="0.045"/>
          <body name="forearm_l" pos="0 0 -0.283156">
            <inertial pos="0 0 -0.123631" mass="1.134" diaginertia="0.0063109 0.00581788 0.00121295"/>
            <joint name="elbow_flex_l" axis="0 -1 0" range="-5 150"/>
            <joint name="elbow_pron_l" axis="0 0 -1" range="-80 80"/>
            <geom name="forearm_l" type="capsule" fromto="0 0 -0.02 0 0 -0.25029" size="0.038"/>
            <body name="hand_l" pos="0 0 -0.27029">
              <inertial pos="0 0 -0.06845" mass="0.427" diaginertia="0.00126427 0.000843637 0.000515477"/>
              <geom name="hand_l" type="sphere" pos="0 0 -0.0603102" size="0.045"/>
            </body>
          </body>
        </body>
        <body name="upper_arm_r" pos="0 -0.18093 0.363067">
          <inertial pos="0 0 -0.163438" mass="1.897" diaginertia="0.012354 0.0110059 0.00379694"/>
          <joint name="shoulder_flex_r" axis="0 -1 0" range="-50 170"/>
          <joint name="shoulder_abd_r" axis="-1 0 0" range="-30 170"/>
          <joint name="shoulder_rot_r" axis="0 0 1" range="-90 70"/>
          <geom name="upper_arm_r" type="capsule" fromto="0 0 -0.03 0 0 -0.253156" size="0.045"/>
          <body name="forearm_r" pos="0 0 -0.283156">
            <inertial pos="0 0 -0.123631" mass="1.134" diaginertia="0.0063109 0.00581788 0.00121295"/>
            <joint name="elbow_flex_r" axis="0 -1 0" range="-5 150"/>
            <joint name="elbow_pron_r" axis="0 0 1" range="-80 80"/>
            <geom name="forearm_r" type="capsule" fromto="0 0 -0.02 0 0 -0.25029" size="0.038"/>
            <body name="hand_r" pos="0 0 -0.27029">
              <inertial pos="0 0 -0.06845" mass="0.427" diaginertia="0.00126427 0.000843637 0.000515477"/>
              <geom name="hand_r" type="sphere" pos="0 0 -0.0603102" size="0.045"/>
            </body>
          </body>
        </body>
      </body>
      <body name="thigh_l" pos="0 0.0884549 0">
        <inertial pos="0 0 -0.173785" mass="9.912" diaginertia="0.193227 0.193227 0.0396323"/>
        <joint name="hip_flex_l" axis="0 -1 0" range="-30 120"/>
        <joint name="hip_abd_l" axis="1 0 0" range="-30 45"/>
        <joint name="hip_rot_l" axis="0 0 -1" range="-45 45"/>
        <geom name="thigh_l" type="capsule" fromto="0 0 -0.06 0 0 -0.384383" size="0.07"/>
        <body name="shin_l" pos="0 0 -0.424383">
          <inertial pos="0 0 -0.191729" mass="3.031" diaginertia="0.0363405 0.0349071 0.00600129"/>
          <joint name="knee_flex_l" axis="0 1 0" range="-5 150"/>
          <joint name="knee_rot_l" axis="0 0 -1" range="-25 25"/>
          <geom name="shin_l" type="capsule" fromto="0 0 -0.04 0 0 -0.376244" size="0.05"/>
          <body name="foot_l" pos="0 0 -0.436244">
            <inertial pos="0.0642817 0 -0.0341758" mass="0.959" diaginertia="0.000992468 0.00387441 0.00426324"/>
            <joint name="ankle_flex_l" axis="0 -1 0" range="-50 35"/>
            <joint name="ankle_inv_l" axis="-1 0 0" range="-20 30"/>
            <geom name="heel_l" type="box" pos="0.0171944 0 -0.0462378" size="0.0674529 0.0341758 0.0221137"/>
            <geom name="toe_l" type="box" pos="0.146912 0.00402068 -0.0462378" size="0.0622642 0.0462378 0.0221137"/>
          </body>
        </body>
      </body>
      <body name="thigh_r" pos="0 -0.0884549 0">
        <inertial pos="0 0 -0.173785" mass="9.912" diaginertia="0.193227 0.193227 0.0396323"/>
        <joint name="hip_flex_r" axis="0 -1 0" range="-30 120"/>
        <joint name="hip_abd_r" axis="-1 0 0" range="-30 45"/>
        <joint name="hip_rot_r" axis="0 0 1" range="-45 45"/>
        <geom name="thigh_r" type="capsule" fromto="0 0 -0.06 0 0 -0.384383" size="0.07"/>
        <body name="shin_r" pos="0 0 -0.424383">
          <inertial pos="0 0 -0.191729" mass="3.031" diaginertia="0.0363405 0.0349071 0.00600129"/>
          <joint name="knee_flex_r" axis="0 1 0" range="-5 150"/>
          <joint name="knee_rot_r" axis="0 0 1" range="-25 25"/>
          <geom name="shin_r" type="capsule" fromto="0 0 -0.04 0 0 -0.376244" size="0.05"/>
          <body name="foot_r" pos="0 0 -0.436244">
            <inertial pos="0.0642817 0 -0.0341758" mass="0.959" diaginertia="0.000992468 0.00387441 0.00426324"/>
            <joint name="ankle_flex_r" axis="0 -1 0" range="-50 35"/>
            <joint name="ankle_inv_r" axis="1 0 0" range="-20 30"/>
            <geom name="heel_r" type="box" pos="0.0171944 0 -0.0462378" size="0.0674529 0.0341758 0.0221137"/>
            <geom name="toe_r" type="box" pos="0.146912 -0.00402068 -0.0462378" size="0.0622642 0.0462378 0.0221137"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="spine_flex" joint="spine_flex" ctrlrange="-250 180"/>
    <motor name="spine_bend" joint="spine_bend" ctrlrange="-150 150"/>
    <motor name="spine_rot" joint="spine_rot" ctrlrange="-80 80"/>
    <motor name="neck_flex" joint="neck_flex" ctrlrange="-50 40"/>
    <motor name="neck_bend" joint="neck_bend" ctrlrange="-40 40"/>
    <motor name="neck_rot" joint="neck_rot" ctrlrange="-25 25"/>
    <motor name="shoulder_flex_l" joint="shoulder_flex_l" ctrlrange="-100 80"/>
    <motor name="shoulder_abd_l" joint="shoulder_abd_l" ctrlrange="-100 80"/>
    <motor name="shoulder_rot_l" joint="shoulder_rot_l" ctrlrange="-45 60"/>
    <motor name="elbow_flex_l" joint="elbow_flex_l" ctrlrange="-60 75"/>
    <motor name="elbow_pron_l" joint="elbow_pron_l" ctrlrange="-10 10"/>
    <motor name="shoulder_flex_r" joint="shoulder_flex_r" ctrlrange="-100 80"/>
    <motor name="shoulder_abd_r" joint="shoulder_abd_r" ctrlrange="-100 80"/>
    <motor name="shoulder_rot_r" joint="shoulder_rot_r" ctrlrange="-45 60"/>
    <motor name="elbow_flex_r" joint="elbow_flex_r" ctrlrange="-60 75"/>
    <motor name="elbow_pron_r" joint="elbow_pron_r" ctrlrange="-10 10"/>
    <motor name="hip_flex_l" joint="hip_flex_l" ctrlrange="-260 180"/>
    <motor name="hip_abd_l" joint="hip_abd_l" ctrlrange="-170 150"/>
    <motor name="hip_rot_l" joint="hip_rot_l" ctrlrange="-80 80"/>
    <motor name="knee_flex_l" joint="knee_flex_l" ctrlrange="-260 140"/>
    <motor name="knee_rot_l" joint="knee_rot_l" ctrlrange="-30 30"/>
    <motor name="ankle_flex_l" joint="ankle_flex_l" ctrlrange="-200 50"/>
    <motor name="ankle_inv_l" joint="ankle_inv_l" ctrlrange="-30 40"/>
    <motor name="hip_flex_r" joint="hip_flex_r" ctrlrange="-260 180"/>
    <motor name="hip_abd_r" joint="hip_abd_r" ctrlrange="-170 150"/>
    <motor name="hip_rot_r" joint="hip_rot_r" ctrlrange="-80 80"/>
    <motor name="knee_flex_r" joint="knee_flex_r" ctrlrange="-260 140"/>
    <motor name="knee_rot_r" joint="knee_rot_r" ctrlrange="-30 30"/>
    <motor name="ankle_flex_r" joint="ankle_flex_r" ctrlrange="-200 50"/>
    <motor name="ankle_inv_r" joint="ankle_inv_r" ctrlrange="-30 40"/>
  </actuator>
</mujoco>
