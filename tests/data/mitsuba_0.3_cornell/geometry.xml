<?xml version="1.0" encoding="utf-8"?>
<!-- The geometry of scene.xml: three meshes of meshes/cornell.serialized (0: a floor quad,
     1: a unit cube, 2: a ceiling light quad facing down). -->
<scene version="0.3.0">
    <shape type="serialized">
        <string name="filename" value="meshes/cornell.serialized"/>
        <integer name="shapeIndex" value="0"/>
        <ref id="white"/>
    </shape>
    <shape type="serialized">
        <string name="filename" value="meshes/cornell.serialized"/>
        <integer name="shapeIndex" value="1"/>
        <!-- the cube moved by (0.5, 0.5, -0.5) and halved: a row-major matrix -->
        <transform name="toWorld">
            <matrix value="0.5 0 0 0.5  0 0.5 0 0.5  0 0 0.5 -0.5  0 0 0 1"/>
        </transform>
        <ref id="glossy"/>
    </shape>
    <shape type="serialized">
        <string name="filename" value="meshes/cornell.serialized"/>
        <integer name="shapeIndex" value="2"/>
        <luminaire type="area">
            <spectrum name="intensity" value="4 4 4"/>
            <float name="intensityScale" value="2.5"/>
        </luminaire>
    </shape>
</scene>
