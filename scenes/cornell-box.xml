<?xml version="1.0" encoding="utf-8"?>
<!-- The Cornell box of cornell-box.json as a Mitsuba 3 scene: the same meshes, camera, materials, light
     and render defaults (veach render scenes/cornell-box.xml gives the image of cornell-box.json).
     Mitsuba's BSDFs are one-sided, so each diffuse material is wrapped in twosided, as veach's JSON
     materials are two-sided by default; the light emits on the side of its normal in both. The box filter
     matches veach's pixel reconstruction. -->
<scene version="3.0.0">
    <default name="spp" value="64"/>
    <default name="res" value="512"/>

    <integrator type="path">
        <integer name="max_depth" value="16"/>
    </integrator>

    <sensor type="perspective">
        <float name="fov" value="39.3"/>
        <string name="fov_axis" value="y"/>
        <transform name="to_world">
            <lookat origin="2.78, 2.73, -8.0" target="2.78, 2.73, 0.0" up="0, 1, 0"/>
        </transform>
        <sampler type="independent">
            <integer name="sample_count" value="$spp"/>
            <integer name="seed" value="0"/>
        </sampler>
        <film type="hdrfilm">
            <integer name="width" value="$res"/>
            <integer name="height" value="$res"/>
            <rfilter type="box"/>
        </film>
    </sensor>

    <bsdf type="twosided" id="white">
        <bsdf type="diffuse"><rgb name="reflectance" value="0.725, 0.71, 0.68"/></bsdf>
    </bsdf>
    <bsdf type="twosided" id="red">
        <bsdf type="diffuse"><rgb name="reflectance" value="0.63, 0.065, 0.05"/></bsdf>
    </bsdf>
    <bsdf type="twosided" id="green">
        <bsdf type="diffuse"><rgb name="reflectance" value="0.14, 0.45, 0.091"/></bsdf>
    </bsdf>
    <bsdf type="twosided" id="lamp">
        <bsdf type="diffuse"><rgb name="reflectance" value="0.78, 0.78, 0.78"/></bsdf>
    </bsdf>

    <shape type="obj" id="white walls and blocks">
        <string name="filename" value="cornell-box/white.obj"/>
        <transform name="to_world"><scale value="0.01"/></transform>
        <ref id="white"/>
    </shape>
    <shape type="obj" id="left wall">
        <string name="filename" value="cornell-box/red.obj"/>
        <transform name="to_world"><scale value="0.01"/></transform>
        <ref id="red"/>
    </shape>
    <shape type="obj" id="right wall">
        <string name="filename" value="cornell-box/green.obj"/>
        <transform name="to_world"><scale value="0.01"/></transform>
        <ref id="green"/>
    </shape>
    <shape type="obj" id="ceiling light">
        <string name="filename" value="cornell-box/light.obj"/>
        <transform name="to_world"><scale value="0.01"/></transform>
        <ref id="lamp"/>
        <emitter type="area"><rgb name="radiance" value="17, 12, 4"/></emitter>
    </shape>
</scene>
