<?xml version="1.0" encoding="utf-8"?>
<!-- A Mitsuba 0.3 scene in three files, as 0.3's exporters wrote them (written for the tests from
     the 0.3/0.4 documentation and the upgrade stylesheets of mitsuba-renderer/mitsuba,
     data/schema/upgrade_0.4.0.xsl): a camera with mapSmallerSide, an ldsampler, a pngfilm,
     luminaires with intensityScale (an environment map and a mesh area light), lambertian and
     phong materials in an included file, and the geometry (serialized meshes picked by
     shapeIndex, placed by toWorld matrices) in a file named on the command line:
         mitsuba -D geometry=geometry.xml scene.xml
         phongvsphys upgrade -D geometry=geometry.xml scene.xml -o NEW.xml -->
<scene version="0.3.0">
    <integrator type="direct">
        <integer name="luminaireSamples" value="1"/>
    </integrator>

    <camera type="perspective">
        <float name="fov" value="45"/>
        <boolean name="mapSmallerSide" value="true"/>
        <transform name="toWorld">
            <lookAt origin="0, 1, 4.5" target="0, 1, 0" up="0, 1, 0"/>
        </transform>
        <sampler type="ldsampler">
            <integer name="sampleCount" value="4"/>
            <integer name="depth" value="4"/>
        </sampler>
        <film type="pngfilm">
            <integer name="width" value="32"/>
            <integer name="height" value="24"/>
            <boolean name="alpha" value="false"/>
            <boolean name="banner" value="false"/>
            <rfilter type="gaussian"/>
        </film>
    </camera>

    <luminaire type="envmap">
        <string name="filename" value="textures/sky.exr"/>
        <float name="intensityScale" value="0.5"/>
    </luminaire>

    <include filename="materials.xml"/>
    <include filename="$geometry"/>
</scene>
