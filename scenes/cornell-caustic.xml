<?xml version="1.0" encoding="utf-8"?>
<!-- The caustic Cornell box of cornell-caustic.json (issue 8's anchor scene) as a Mitsuba 3 scene, for the
     side-by-side comparison with Mitsuba (benches/sidebyside.py). veach renders this file to the same image
     as the JSON scene, bit for bit (tests/mitsuba_xml.rs); the one difference is the default integrator:
     path here (Mitsuba 3 has no BDPT), bdpt in the JSON file.

     Box interior [-1, 1]^3 with an open front, a 0.5 x 0.5 one-sided light at y = 0.998 facing down, a
     smooth glass sphere (ior 1.5 in vacuum) and a mirror sphere; pinhole at (0, 0, 3.9), 39.3 degrees,
     256 x 256, max_depth 16 (path segments, as in veach; Russian roulette from rr_depth 5, the default of
     both).

     Each wall and the light is a Mitsuba `rectangle` ([-1, 1]^2 in z = 0, normal +z) placed by a matrix
     whose columns are edge_u / 2, edge_v / 2 and the unit normal edge_u x edge_v of the JSON quad, and whose
     translation is the quad's centre: every entry is exact in binary, so the corners are the JSON quad's
     corners exactly, in the same order, and the normal (Mitsuba transforms it by the inverse transpose)
     points the same way, into the box; the light's points down, the side it emits on in both renderers.
     Diffuse materials are wrapped in `twosided` (veach's JSON materials are two-sided; Mitsuba's BSDFs are
     not); so is the mirror. The glass needs ext_ior 1: Mitsuba's default outside is air (1.000277).
     The box filter matches veach's pixel reconstruction. -->
<scene version="3.0.0">
    <default name="spp" value="64"/>
    <default name="res" value="256"/>
    <default name="max_depth" value="16"/>

    <integrator type="path">
        <integer name="max_depth" value="$max_depth"/>
        <integer name="rr_depth" value="5"/>
    </integrator>

    <sensor type="perspective">
        <float name="fov" value="39.3"/>
        <string name="fov_axis" value="y"/>
        <transform name="to_world">
            <lookat origin="0, 0, 3.9" target="0, 0, 0" up="0, 1, 0"/>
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
    <bsdf type="dielectric" id="glass">
        <float name="int_ior" value="1.5"/>
        <float name="ext_ior" value="1"/>
    </bsdf>
    <bsdf type="twosided" id="mirror">
        <bsdf type="conductor">
            <string name="material" value="none"/>
            <rgb name="specular_reflectance" value="0.95, 0.95, 0.95"/>
        </bsdf>
    </bsdf>

    <!-- JSON: corner (-1, -1, 1), edge_u (2, 0, 0), edge_v (0, 0, -2); normal +y -->
    <shape type="rectangle" id="floor">
        <transform name="to_world">
            <matrix value="1 0 0 0  0 0 1 -1  0 -1 0 0  0 0 0 1"/>
        </transform>
        <ref id="white"/>
    </shape>
    <!-- corner (-1, 1, -1), edge_u (2, 0, 0), edge_v (0, 0, 2); normal -y -->
    <shape type="rectangle" id="ceiling">
        <transform name="to_world">
            <matrix value="1 0 0 0  0 0 -1 1  0 1 0 0  0 0 0 1"/>
        </transform>
        <ref id="white"/>
    </shape>
    <!-- corner (-1, -1, -1), edge_u (2, 0, 0), edge_v (0, 2, 0); normal +z -->
    <shape type="rectangle" id="back wall">
        <transform name="to_world">
            <matrix value="1 0 0 0  0 1 0 0  0 0 1 -1  0 0 0 1"/>
        </transform>
        <ref id="white"/>
    </shape>
    <!-- corner (-1, -1, 1), edge_u (0, 0, -2), edge_v (0, 2, 0); normal +x -->
    <shape type="rectangle" id="left wall">
        <transform name="to_world">
            <matrix value="0 0 1 -1  0 1 0 0  -1 0 0 0  0 0 0 1"/>
        </transform>
        <ref id="red"/>
    </shape>
    <!-- corner (1, -1, -1), edge_u (0, 0, 2), edge_v (0, 2, 0); normal -x -->
    <shape type="rectangle" id="right wall">
        <transform name="to_world">
            <matrix value="0 0 -1 1  0 1 0 0  1 0 0 0  0 0 0 1"/>
        </transform>
        <ref id="green"/>
    </shape>
    <!-- corner (-0.25, 0.998, -0.25), edge_u (0.5, 0, 0), edge_v (0, 0, 0.5); normal -y: emits down -->
    <shape type="rectangle" id="ceiling light">
        <transform name="to_world">
            <matrix value="0.25 0 0 0  0 0 -1 0.998  0 0.25 0 0  0 0 0 1"/>
        </transform>
        <ref id="white"/>
        <emitter type="area"><rgb name="radiance" value="17, 12, 4"/></emitter>
    </shape>
    <shape type="sphere" id="glass sphere">
        <point name="center" value="0.45, -0.7, 0.35"/>
        <float name="radius" value="0.3"/>
        <ref id="glass"/>
    </shape>
    <shape type="sphere" id="mirror sphere">
        <point name="center" value="-0.42, -0.62, -0.35"/>
        <float name="radius" value="0.38"/>
        <ref id="mirror"/>
    </shape>
</scene>
