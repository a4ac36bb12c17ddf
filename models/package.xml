<?xml version="1.0"?>
<!-- Makes package://twin_models/... resolve for Drake's parser (parser.package_map().AddPackageXml). -->
<package format="2">
  <name>twin_models</name>
  <version>0.1.0</version>
  <description>Environment and robot models of twin (SDF/URDF with OBJ meshes).</description>
  <maintainer email="twin@localhost">twin</maintainer>
  <license>BSD-3-Clause</license>
  <!-- Two real scenes are not ours; each LICENSE.txt beside its mesh gives the source and the attribution. -->
  <license>MIT-0</license>  <!-- warehouse/env.obj: aws-robotics/aws-robomaker-small-warehouse-world -->
  <license>CC-BY-3.0</license>  <!-- collapsed_industrial/env.obj: osrf/gazebo_models, by Nate Koenig -->
</package>
