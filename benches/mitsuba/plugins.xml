<?xml version="1.0" encoding="utf-8"?>
<!-- A scene using most plugins veach reads from Mitsuba 3 files, for benches/mitsuba_crosscheck.py:
     a wide (non-square) image with the default fov_axis x, a one-sided textured floor, plastic, glass,
     rough gold, copper, a thin pane, a disk light, a point and a spot light and a constant sky. -->
<scene version="3.0.0">
    <default name="spp" value="64"/>
    <default name="res" value="64"/>

    <integrator type="path"><integer name="max_depth" value="8"/></integrator>

    <sensor type="perspective">
        <float name="fov" value="50"/>
        <transform name="to_world"><lookat origin="0.3, 2.2, 5.5" target="0, 0.6, 0" up="0, 1, 0"/></transform>
        <sampler type="independent"><integer name="sample_count" value="$spp"/></sampler>
        <film type="hdrfilm">
            <integer name="width" value="$res"/>
            <integer name="height" value="$res"/>
            <rfilter type="box"/>
        </film>
    </sensor>

    <emitter type="constant"><rgb name="radiance" value="0.05, 0.06, 0.08"/></emitter>
    <emitter type="point">
        <point name="position" value="-2, 3, 2"/>
        <rgb name="intensity" value="4, 4, 3.5"/>
    </emitter>
    <emitter type="spot">
        <transform name="to_world"><lookat origin="2, 3.5, 1" target="0.8, 0, -0.3"/></transform>
        <rgb name="intensity" value="30, 25, 20"/>
        <float name="cutoff_angle" value="25"/>
        <float name="beam_width" value="12"/>
    </emitter>

    <!-- the floor faces up (+z rotated to +y); one-sided diffuse with a texture -->
    <shape type="rectangle">
        <transform name="to_world"><rotate x="1" angle="-90"/><scale value="3"/></transform>
        <bsdf type="diffuse">
            <texture name="reflectance" type="bitmap"><string name="filename" value="../../scenes/textures/checker.png"/></texture>
        </bsdf>
    </shape>
    <!-- a back wall facing the camera (+z) -->
    <shape type="rectangle">
        <transform name="to_world"><scale x="3" y="2"/><translate y="2" z="-2"/></transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.6, 0.55, 0.5"/></bsdf>
    </shape>
    <shape type="sphere">
        <point name="center" value="-1.2, 0.5, 0"/><float name="radius" value="0.5"/>
        <bsdf type="plastic"><rgb name="diffuse_reflectance" value="0.7, 0.2, 0.1"/></bsdf>
    </shape>
    <shape type="sphere">
        <point name="center" value="0, 0.5, 0.6"/><float name="radius" value="0.5"/>
        <bsdf type="dielectric"/>
    </shape>
    <shape type="sphere">
        <point name="center" value="1.2, 0.5, 0"/><float name="radius" value="0.5"/>
        <bsdf type="roughconductor">
            <string name="material" value="Au"/><string name="distribution" value="ggx"/>
            <float name="alpha" value="0.2"/>
        </bsdf>
    </shape>
    <shape type="cube">
        <transform name="to_world"><scale value="0.35"/><rotate y="1" angle="30"/><translate x="0.2" y="0.35" z="-1.2"/></transform>
        <bsdf type="conductor"><string name="material" value="Cu"/></bsdf>
    </shape>
    <shape type="rectangle">
        <transform name="to_world"><scale x="0.5" y="0.7"/><rotate y="1" angle="-35"/><translate x="2.1" y="0.7" z="-0.6"/></transform>
        <bsdf type="thindielectric"/>
    </shape>
    <!-- a disk light facing down -->
    <shape type="disk">
        <transform name="to_world"><scale value="0.6"/><rotate x="1" angle="90"/><translate y="3.2"/></transform>
        <emitter type="area"><rgb name="radiance" value="6, 5.5, 5"/></emitter>
    </shape>
</scene>
