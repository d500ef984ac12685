<?xml version="1.0"?>
<robot name="malformed">
  <link name="base_link"><collision><geometry><box size="0.05 0.05 0.1"/></geometry></collision></link>
  <link name="link1"><collision><geometry><box size="0.05 0.05 0.1"/></geometry></collision></link>
  <link name="link2"><collision><geometry><box size="0.05 0.05 0.1"/></geometry></collision></link>
  <link name="link3"><collision><geometry><box size="0.05 0.05 0.1"/></geometry></collision></link>
  <link name="link4"><collision><geometry><box size="0.05 0.05 0.1"/></geometry></collision></link>
  <link name="link5"><collision><geometry><box size="0.05 0.05 0.1"/></geometry></collision></link>
  <link name="link6"><collision><geometry><box size="0.05 0.05 0.1"/></geometry></collision></link>
  <link name="tool0"/>

  <joint name="joint1" type="revolute"><parent link="base_link"/><child link="link1"/><origin xyz="0 0 0.1"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" velocity="1" effort="1"/></joint>
  <joint name="joint2" type="revolute"><parent link="link1"/><child link="link2"/><origin xyz="0 0 0.1"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" velocity="1" effort="1"/></joint>
  <joint name="joint3" type="revolute"><parent link="link2"/><child link="link3"/><origin xyz="0 0 0.1"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" velocity="1" effort="1"/></joint>
  <joint name="joint4" type="revolute"><parent link="link3"/><child link="link4"/><origin xyz="0 0 0.1"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" velocity="1" effort="1"/></joint>
  <joint name="joint5" type="revolute"><parent link="link4"/><child link="link5"/><origin xyz="0 0 0.1"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" velocity="1" effort="1"/></joint>
  <joint name="joint6" type="revolute"><parent link="link5"/><child link="link6"/><origin xyz="0 0 0.1"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" velocity="1" effort="1"/></joint>
  <joint name="flange" type="fixed"><parent link="link6"/><child link="tool0"/></joint>
</robt>
