<?xml version="1.0" encoding="UTF-8" standalone="no" ?>
<package format="1" xmlns="https://wiki.freecad.org/Package_Metadata">
  <name>Tessera</name>
  <description>Space-filling, topologically interlocking tiles (Delaunay Lofts, Generalized Abeille Tiles) as parametric Part solids: presets of the Tessera kernel, or lofts of your own control curves (wires, sketches, BSpline edges). Every tile is a closed, valid Part.Solid, so STEP export, Booleans and FEM work on them.</description>
  <version>0.1.0</version>
  <date>2026-12-12</date>
  <maintainer email="tessera@example.invalid">Tessera developers</maintainer>
  <license>MIT OR Apache-2.0</license>
  <url type="repository" branch="main">https://example.invalid/tessera</url>
  <icon>Resources/icons/tessera.svg</icon>
  <freecadmin>0.20.0</freecadmin>
  <pythonmin>3.11</pythonmin>

  <content>
    <workbench>
      <classname>TesseraWorkbench</classname>
      <subdirectory>./</subdirectory>
      <icon>Resources/icons/tessera.svg</icon>
      <tag>tiling</tag>
      <tag>interlocking</tag>
      <tag>architecture</tag>
      <tag>3D printing</tag>
    </workbench>
  </content>
</package>
