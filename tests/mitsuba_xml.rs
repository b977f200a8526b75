//! Mitsuba 3 XML scenes: every supported plugin builds the same scene as its JSON counterpart, Mitsuba's
//! defaults and transform rules hold (values worked out by hand from Mitsuba's documentation), errors
//! point at the line, the Cornell box renders the same from both formats, and `hide_emitters` drops exactly
//! the directly seen emitters.
mod common;

use common::{assert_agree_resolved, region_stats, settings};
use glam::{Vec2, Vec3};
use std::f32::consts::PI;
use std::path::Path;
use veach::integrators::IntegratorKind;
use veach::light::Light;
use veach::material::{MaterialKind, Texture};
use veach::render::render;
use veach::scene::{Scene, ShapeGeometry};
use veach::scene_file::{load_json_str, load_xml_str, SceneError};

/// Scene files in tests are anchored in `scenes/`, so relative paths reach its meshes and textures.
const ANCHOR_XML: &str = "scenes/test.xml";
const ANCHOR_JSON: &str = "scenes/test.json";

fn xml(body: &str) -> Result<(Scene, Vec<String>), SceneError> {
    xml_with(body, &[])
}

fn xml_with(body: &str, defines: &[(&str, &str)]) -> Result<(Scene, Vec<String>), SceneError> {
    let d: Vec<(String, String)> = defines
        .iter()
        .map(|(k, v)| (k.to_string(), v.to_string()))
        .collect();
    load_xml_str(body, Path::new(ANCHOR_XML), &d)
}

/// The sensor every comparison uses: at (0, 0, 5) looking at the origin, vertical fov 40°, 32 × 24.
const SENSOR: &str = r#"<sensor type="perspective">
    <float name="fov" value="40"/><string name="fov_axis" value="y"/>
    <transform name="to_world"><lookat origin="0, 0, 5" target="0, 0, 0" up="0, 1, 0"/></transform>
    <film type="hdrfilm"><integer name="width" value="32"/><integer name="height" value="24"/></film>
</sensor>"#;

fn xml_scene(objects: &str) -> Scene {
    let text = format!("<scene version=\"3.0.0\">{SENSOR}{objects}</scene>");
    match xml(&text) {
        Ok((s, _)) => s,
        Err(e) => panic!("{e}\n{text}"),
    }
}

fn json_scene(materials: &str, shapes: &str, lights: &str) -> Scene {
    let text = format!(
        r#"{{"camera": {{"position": [0, 0, 5], "look_at": [0, 0, 0], "up": [0, 1, 0], "fov": 40,
             "resolution": [32, 24]}},
           "materials": {{{materials}}}, "shapes": [{shapes}], "lights": [{lights}]}}"#
    );
    match load_json_str(&text, Path::new(ANCHOR_JSON)) {
        Ok((s, _)) => s,
        Err(e) => panic!("{e}\n{text}"),
    }
}

fn close(a: f32, b: f32, tol: f32) -> bool {
    (a - b).abs() <= tol * (1.0 + a.abs().max(b.abs()))
}

fn close3(a: Vec3, b: Vec3, tol: f32) -> bool {
    close(a.x, b.x, tol) && close(a.y, b.y, tol) && close(a.z, b.z, tol)
}

/// Axis-aligned bounds of shape `i`.
fn shape_bounds(s: &Scene, i: usize) -> (Vec3, Vec3) {
    match s.shapes[i].geometry {
        ShapeGeometry::Mesh(m) => {
            let m = &s.meshes[m as usize];
            let lo = m.positions.iter().fold(Vec3::INFINITY, |a, p| a.min(*p));
            let hi = m
                .positions
                .iter()
                .fold(Vec3::NEG_INFINITY, |a, p| a.max(*p));
            (lo, hi)
        }
        ShapeGeometry::Sphere(k) => {
            let sp = &s.spheres[k as usize];
            (sp.center - sp.radius, sp.center + sp.radius)
        }
    }
}

/// The numbers that define a material: (kind, parameters, two-sided).
fn material_signature(s: &Scene, i: usize) -> (String, Vec<f32>, bool) {
    let m = &s.materials[s.shapes[i].material as usize];
    let tex = |t: &Texture| -> Vec<f32> {
        match t {
            Texture::Constant(c) => c.to_array().to_vec(),
            Texture::Image { image, scale } => {
                let sum: Vec3 = image.pixels.iter().copied().sum();
                let mut v = vec![image.width as f32, image.height as f32];
                v.extend((sum * *scale).to_array());
                v
            }
        }
    };
    let rough = |r: &Option<(f32, f32)>| r.map_or(vec![-1.0, -1.0], |(a, b)| vec![a, b]);
    let (kind, v) = match &m.kind {
        MaterialKind::Diffuse { albedo } => ("diffuse", tex(albedo)),
        MaterialKind::Dielectric {
            eta,
            roughness,
            reflectance,
            transmittance,
        } => {
            let mut v = vec![*eta];
            v.extend(rough(roughness));
            v.extend(reflectance.to_array());
            v.extend(transmittance.to_array());
            ("dielectric", v)
        }
        MaterialKind::ThinDielectric {
            eta,
            reflectance,
            transmittance,
        } => {
            let mut v = vec![*eta];
            v.extend(reflectance.to_array());
            v.extend(transmittance.to_array());
            ("thin dielectric", v)
        }
        MaterialKind::Conductor {
            fresnel,
            roughness,
            reflectance,
        } => {
            let mut v = match fresnel {
                veach::bsdf::ConductorFresnel::None => vec![-1.0],
                veach::bsdf::ConductorFresnel::Complex { eta, k } => {
                    let mut v = eta.to_array().to_vec();
                    v.extend(k.to_array());
                    v
                }
            };
            v.extend(rough(roughness));
            v.extend(reflectance.to_array());
            ("conductor", v)
        }
        MaterialKind::Plastic {
            diffuse,
            specular,
            eta,
            fdr_int,
        } => {
            let mut v = tex(diffuse);
            v.extend(specular.to_array());
            v.push(*eta);
            v.push(*fdr_int);
            ("plastic", v)
        }
    };
    (kind.to_string(), v, m.two_sided)
}

/// The emitting side's normal of a planar area light (an emitting triangle, or a rectangle made of two).
fn light_normal(l: &Light) -> Vec3 {
    match l {
        Light::Triangle(t) => t.n,
        Light::Rectangle(r) => r.n,
        _ => panic!("a planar area light"),
    }
}

fn light_kind(l: &Light) -> &'static str {
    match l {
        Light::Triangle(_) => "triangle",
        Light::Rectangle(_) => "rectangle",
        Light::Sphere(_) => "sphere",
        Light::Point(_) => "point",
        Light::Spot(_) => "spot",
        Light::Directional(_) => "directional",
        Light::Environment(_) => "environment",
    }
}

/// Same geometry bounds, materials, emission, light power and camera rays.
fn assert_same_scene(a: &Scene, b: &Scene, what: &str) {
    let tol = 2e-5;
    assert_eq!(a.shapes.len(), b.shapes.len(), "{what}: shape count");
    for i in 0..a.shapes.len() {
        let ((la, ha), (lb, hb)) = (shape_bounds(a, i), shape_bounds(b, i));
        assert!(
            close3(la, lb, tol) && close3(ha, hb, tol),
            "{what}: shape {i} bounds {la}..{ha} vs {lb}..{hb}"
        );
        let kind = |s: &Scene| match s.shapes[i].geometry {
            ShapeGeometry::Mesh(m) => (0, s.meshes[m as usize].indices.len()),
            ShapeGeometry::Sphere(_) => (1, 0),
        };
        assert_eq!(
            kind(a),
            kind(b),
            "{what}: shape {i} geometry kind / triangle count"
        );
        let (ma, mb) = (material_signature(a, i), material_signature(b, i));
        assert_eq!(ma.0, mb.0, "{what}: shape {i} material kind");
        assert_eq!(ma.2, mb.2, "{what}: shape {i} two-sidedness");
        assert_eq!(
            ma.1.len(),
            mb.1.len(),
            "{what}: shape {i} material parameters"
        );
        for (x, y) in ma.1.iter().zip(&mb.1) {
            assert!(
                close(*x, *y, tol),
                "{what}: shape {i} material {:?} vs {:?}",
                ma.1,
                mb.1
            );
        }
        let (ea, eb) = (a.shapes[i].emission, b.shapes[i].emission);
        assert_eq!(ea.is_some(), eb.is_some(), "{what}: shape {i} emits");
        if let (Some(x), Some(y)) = (ea, eb) {
            assert!(close3(x.radiance, y.radiance, tol) && x.two_sided == y.two_sided);
        }
    }
    assert_eq!(a.lights.len(), b.lights.len(), "{what}: light count");
    for (i, (x, y)) in a.lights.iter().zip(&b.lights).enumerate() {
        assert_eq!(light_kind(x), light_kind(y), "{what}: light {i}");
        assert!(
            close3(x.power(), y.power(), 1e-4),
            "{what}: light {i} power {} vs {}",
            x.power(),
            y.power()
        );
    }
    // the camera: the same rays through the corners and the centre
    let (ca, cb) = (&a.camera, &b.camera);
    assert_eq!(
        (ca.width, ca.height),
        (cb.width, cb.height),
        "{what}: resolution"
    );
    for r in [
        Vec2::ZERO,
        Vec2::new(32.0, 24.0),
        Vec2::new(16.0, 12.0),
        Vec2::new(3.0, 20.0),
    ] {
        for u in [Vec2::new(0.5, 0.5), Vec2::new(0.1, 0.9)] {
            let (ra, rb) = (ca.generate_ray(r, u), cb.generate_ray(r, u));
            assert!(
                close3(ra.o, rb.o, tol) && close3(ra.d, rb.d, tol),
                "{what}: camera ray at {r}: {:?} vs {:?}",
                ra,
                rb
            );
        }
    }
}

const QUAD: &str =
    r#""type": "quad", "corner": [-1, -1, 0], "edge_u": [2, 0, 0], "edge_v": [0, 2, 0]"#;

#[test]
fn bsdfs_match_their_json_counterparts() {
    let air = 1.000277f32;
    // (Mitsuba BSDF, JSON material); each on a rectangle, the JSON quad [-1, 1]² with normal +z
    let cases: Vec<(String, String)> = vec![
        (
            r#"<bsdf type="diffuse"><rgb name="reflectance" value="0.2, 0.4, 0.6"/></bsdf>"#.into(),
            r#"{"type": "diffuse", "albedo": [0.2, 0.4, 0.6], "two_sided": false}"#.into(),
        ),
        (
            r#"<bsdf type="twosided"><bsdf type="diffuse"><spectrum name="reflectance" value="0.3"/></bsdf></bsdf>"#.into(),
            r#"{"type": "diffuse", "albedo": [0.3, 0.3, 0.3]}"#.into(),
        ),
        (
            r#"<bsdf type="diffuse"><texture name="reflectance" type="bitmap"><string name="filename" value="textures/checker.png"/></texture></bsdf>"#.into(),
            r#"{"type": "diffuse", "albedo": {"texture": "textures/checker.png"}, "two_sided": false}"#.into(),
        ),
        (
            // int_ior bk7 over air by default
            r#"<bsdf type="dielectric"/>"#.into(),
            format!(r#"{{"type": "dielectric", "ior": {}}}"#, 1.5046 / air),
        ),
        (
            r#"<bsdf type="dielectric"><string name="int_ior" value="water"/><float name="ext_ior" value="1"/>
               <rgb name="specular_transmittance" value="0.9, 0.8, 0.7"/></bsdf>"#.into(),
            r#"{"type": "dielectric", "ior": 1.333, "transmittance": [0.9, 0.8, 0.7]}"#.into(),
        ),
        (
            r#"<bsdf type="roughdielectric"><string name="distribution" value="ggx"/><float name="alpha" value="0.3"/>
               <float name="int_ior" value="1.5"/><string name="ext_ior" value="vacuum"/></bsdf>"#.into(),
            r#"{"type": "dielectric", "ior": 1.5, "alpha": 0.3}"#.into(),
        ),
        (
            r#"<bsdf type="thindielectric"><float name="int_ior" value="1.5"/><float name="ext_ior" value="1"/></bsdf>"#.into(),
            r#"{"type": "thin_dielectric", "ior": 1.5}"#.into(),
        ),
        (
            // material "none" by default: a perfect mirror
            r#"<bsdf type="conductor"/>"#.into(),
            r#"{"type": "conductor", "material": "none", "two_sided": false}"#.into(),
        ),
        (
            r#"<bsdf type="conductor"><rgb name="eta" value="0.2, 0.9, 1.1"/><rgb name="k" value="3.9, 2.4, 2.1"/>
               <rgb name="specular_reflectance" value="0.9"/></bsdf>"#.into(),
            r#"{"type": "conductor", "eta": [0.2, 0.9, 1.1], "k": [3.9, 2.4, 2.1], "reflectance": [0.9, 0.9, 0.9], "two_sided": false}"#.into(),
        ),
        (
            r#"<bsdf type="twosided"><bsdf type="roughconductor"><string name="distribution" value="ggx"/>
               <float name="alpha_u" value="0.05"/><float name="alpha_v" value="0.3"/></bsdf></bsdf>"#.into(),
            r#"{"type": "conductor", "material": "none", "alpha_u": 0.05, "alpha_v": 0.3}"#.into(),
        ),
        (
            // nonlinear = true is veach's plastic model as it is
            r#"<bsdf type="plastic"><rgb name="diffuse_reflectance" value="0.3, 0.5, 0.7"/><boolean name="nonlinear" value="true"/>
               <float name="int_ior" value="1.5"/><float name="ext_ior" value="1"/></bsdf>"#.into(),
            r#"{"type": "plastic", "diffuse": [0.3, 0.5, 0.7], "ior": 1.5, "two_sided": false}"#.into(),
        ),
        (
            r#"<bsdf type="mask"><float name="opacity" value="0.5"/><bsdf type="diffuse"/></bsdf>"#.into(),
            r#"{"type": "diffuse", "albedo": [0.5, 0.5, 0.5], "two_sided": false}"#.into(),
        ),
    ];
    for (x, j) in &cases {
        let a = xml_scene(&format!(
            r#"<shape type="rectangle">{x}<emitter type="area"><rgb name="radiance" value="1"/></emitter></shape>"#
        ));
        let b = json_scene(
            &format!(r#""m": {j}"#),
            &format!(r#"{{{QUAD}, "material": "m", "emission": [1, 1, 1]}}"#),
            "",
        );
        assert_same_scene(&a, &b, x);
    }
}

#[test]
fn a_shared_bsdf_is_one_material() {
    let s = xml_scene(
        r#"<bsdf type="diffuse" id="grey"/>
           <shape type="rectangle"><ref id="grey"/></shape>
           <shape type="sphere"><ref id="grey"/></shape>
           <shape type="cube"/>"#,
    );
    assert_eq!(s.shapes[0].material, s.shapes[1].material);
    // Mitsuba's default BSDF is a one-sided diffuse of reflectance 0.5
    let d = &s.materials[s.shapes[2].material as usize];
    assert!(!d.two_sided);
    assert!(
        matches!(d.kind, MaterialKind::Diffuse { albedo: Texture::Constant(c) } if c == Vec3::splat(0.5))
    );
}

#[test]
fn shapes_match_their_json_counterparts() {
    let m = r#""m": {"type": "diffuse", "albedo": [0.5, 0.5, 0.5], "two_sided": false}"#;
    let cases: Vec<(&str, String)> = vec![
        (
            // scale first, then translate: [-1, 1]³ → [0.5, 1.5] × [1, 3] × [1, 5]
            r#"<shape type="cube"><transform name="to_world"><scale value="0.5, 1, 2"/><translate value="1, 2, 3"/></transform></shape>"#,
            r#"{"type": "box", "min": [0.5, 1, 1], "max": [1.5, 3, 5], "material": "m"}"#.into(),
        ),
        (
            r#"<shape type="sphere"><point name="center" value="1, 2, 3"/><float name="radius" value="0.5"/></shape>"#,
            r#"{"type": "sphere", "center": [1, 2, 3], "radius": 0.5, "material": "m"}"#.into(),
        ),
        (
            // the unit sphere moved by to_world: centre (0, 0, 2), radius 3
            r#"<shape type="sphere"><transform name="to_world"><scale value="3"/><translate z="2"/></transform></shape>"#,
            r#"{"type": "sphere", "center": [0, 0, 0], "radius": 1, "material": "m", "transform": [{"scale": 3}, {"translate": [0, 0, 2]}]}"#.into(),
        ),
        (
            r#"<shape type="rectangle"><transform name="to_world"><rotate x="1" angle="-90"/><scale value="3"/></transform></shape>"#,
            format!(r#"{{{QUAD}, "material": "m", "transform": [{{"rotate": {{"axis": [1, 0, 0], "angle": -90}}}}, {{"scale": 3}}]}}"#),
        ),
        (
            r#"<shape type="obj"><string name="filename" value="cornell-box/light.obj"/>
               <transform name="to_world"><scale value="0.01"/></transform></shape>"#,
            r#"{"type": "obj", "file": "cornell-box/light.obj", "material": "m", "transform": [{"scale": 0.01}]}"#.into(),
        ),
    ];
    for (x, j) in &cases {
        let a = xml_scene(x);
        let b = json_scene(m, j, "");
        assert_same_scene(&a, &b, x);
    }
}

#[test]
fn flip_normals_and_face_normals() {
    let dir = tempfile::tempdir().unwrap();
    // a triangle in z = 0 wound counter-clockwise seen from +z, with vertex normals +z
    let obj = dir.path().join("tri.obj");
    std::fs::write(
        &obj,
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1\nvn 0 0 1\nvn 0 0 1\nf 1//1 2//2 3//3\n",
    )
    .unwrap();
    let scene = |extra: &str| {
        let text = format!(
            r#"<scene version="3.0.0">{SENSOR}<shape type="obj"><string name="filename" value="{}"/>{extra}
               <emitter type="area"/></shape></scene>"#,
            obj.display()
        );
        xml(&text).unwrap().0
    };
    let normal = |s: &Scene| light_normal(&s.lights[0]);
    assert!(close3(normal(&scene("")), Vec3::Z, 1e-6));
    let flipped = scene(r#"<boolean name="flip_normals" value="true"/>"#);
    assert!(close3(normal(&flipped), -Vec3::Z, 1e-6));
    assert_eq!(flipped.meshes[0].normals.as_ref().unwrap()[0], -Vec3::Z);
    assert!(scene("").meshes[0].normals.is_some());
    assert!(
        scene(r#"<boolean name="face_normals" value="true"/>"#).meshes[0]
            .normals
            .is_none()
    );
    // the rectangle's normal is +z, flipped −z
    let rect = |extra: &str| {
        xml_scene(&format!(
            r#"<shape type="rectangle">{extra}<emitter type="area"/></shape>"#
        ))
    };
    for l in &rect("").lights {
        assert!(close3(light_normal(l), Vec3::Z, 1e-6));
    }
    for l in &rect(r#"<boolean name="flip_normals" value="true"/>"#).lights {
        assert!(close3(light_normal(l), -Vec3::Z, 1e-6));
    }
}

#[test]
fn disk_is_the_unit_disk_with_area_pi() {
    let (s, w) = xml(&format!(
        r#"<scene version="3.0.0">{SENSOR}<shape type="disk"><emitter type="area"><rgb name="radiance" value="2"/></emitter></shape></scene>"#
    ))
    .unwrap();
    assert!(
        w.iter()
            .any(|w| w.contains("<shape type=\"disk\">") && w.contains("tessellated")),
        "{w:?}"
    );
    let m = &s.meshes[0];
    assert!((m.area() - PI).abs() < 1e-4, "area {}", m.area());
    let (lo, hi) = shape_bounds(&s, 0);
    assert!(lo.z == 0.0 && hi.z == 0.0 && (hi.x - 1.0).abs() < 1e-3 && (lo.x + 1.0).abs() < 1e-3);
    // a one-sided emitter of radiance L and area A has power π L A per channel
    let power: Vec3 = s.lights.iter().map(|l| l.power()).sum();
    assert!(close3(power, Vec3::splat(PI * 2.0 * PI), 1e-4), "{power}");
}

#[test]
fn emitters_match_their_json_counterparts() {
    let m = r#""m": {"type": "diffuse", "albedo": [0.5, 0.5, 0.5], "two_sided": false}"#;
    let ground = format!(r#"{{{QUAD}, "material": "m"}}"#);
    let ground_xml = r#"<shape type="rectangle"/>"#;
    let cases: Vec<(&str, &str)> = vec![
        (
            r#"<emitter type="point"><point name="position" value="1, 2, 3"/><rgb name="intensity" value="4, 5, 6"/></emitter>"#,
            r#"{"type": "point", "position": [1, 2, 3], "intensity": [4, 5, 6]}"#,
        ),
        (
            r#"<emitter type="point"><transform name="to_world"><translate value="1, 2, 3"/></transform></emitter>"#,
            r#"{"type": "point", "position": [1, 2, 3], "intensity": [1, 1, 1]}"#,
        ),
        (
            r#"<emitter type="directional"><vector name="direction" value="0, -1, -1"/><rgb name="irradiance" value="2"/></emitter>"#,
            r#"{"type": "directional", "direction": [0, -1, -1], "irradiance": [2, 2, 2]}"#,
        ),
        (
            r#"<emitter type="constant"><rgb name="radiance" value="0.1, 0.2, 0.3"/></emitter>"#,
            r#"{"type": "environment", "radiance": [0.1, 0.2, 0.3]}"#,
        ),
        (
            r#"<emitter type="envmap"><string name="filename" value="textures/checker.png"/><float name="scale" value="2"/></emitter>"#,
            r#"{"type": "environment", "file": "textures/checker.png", "scale": 2}"#,
        ),
    ];
    for (x, j) in &cases {
        let a = xml_scene(&format!("{ground_xml}{x}"));
        let b = json_scene(m, &ground, j);
        assert_same_scene(&a, &b, x);
    }
    // area emitters: radiance on the normal's side only, as JSON's default
    let a = xml_scene(
        r#"<shape type="sphere"><float name="radius" value="0.5"/><emitter type="area"><rgb name="radiance" value="1, 2, 3"/></emitter></shape>"#,
    );
    let b = json_scene(
        m,
        r#"{"type": "sphere", "center": [0, 0, 0], "radius": 0.5, "material": "m", "emission": [1, 2, 3]}"#,
        "",
    );
    assert_same_scene(&a, &b, "area emitter on a sphere");
}

#[test]
fn spot_lights_follow_mitsuba() {
    // points along local +z (here the lookat's target); cutoff 20° and beam ¾ of it by default
    let s = xml_scene(
        r#"<emitter type="spot"><transform name="to_world"><lookat origin="0, 3, 0" target="0, 0, 0"/></transform>
           <spectrum name="intensity" value="7"/></emitter>"#,
    );
    let Light::Spot(sp) = &s.lights[0] else {
        panic!()
    };
    assert!(
        close3(sp.position, Vec3::new(0.0, 3.0, 0.0), 1e-6) && close3(sp.frame.n, -Vec3::Y, 1e-6)
    );
    assert!((sp.cos_cutoff - 20f32.to_radians().cos()).abs() < 1e-6);
    assert!((sp.cos_falloff_start - 15f32.to_radians().cos()).abs() < 1e-6);
    assert_eq!(sp.intensity, Vec3::splat(7.0));
    // Mitsuba's profile is linear in the angle: with beam 20° and cutoff 40°, 25° gives (40 − 25) / 20
    // = 0.75 and 35° gives 0.25 (as Mitsuba 3.9 evaluates it)
    let s = xml_scene(
        r#"<emitter type="spot"><float name="cutoff_angle" value="40"/><float name="beam_width" value="20"/></emitter>"#,
    );
    let Light::Spot(sp) = &s.lights[0] else {
        panic!()
    };
    let at = |deg: f32| {
        sp.falloff(Vec3::new(
            deg.to_radians().sin(),
            0.0,
            deg.to_radians().cos(),
        ))
    };
    for (deg, f) in [
        (0.0, 1.0),
        (19.9, 1.0),
        (25.0, 0.75),
        (30.0, 0.5),
        (35.0, 0.25),
        (40.5, 0.0),
    ] {
        assert!((at(deg) - f).abs() < 1e-4, "{deg}°: {} vs {f}", at(deg));
    }
    // power: the closed form against a midpoint sum of 2π ∫ falloff(θ) sin θ dθ
    let n = 200_000;
    let mut sum = 0.0f64;
    for i in 0..n {
        let t = (i as f64 + 0.5) / n as f64 * 0.5 * std::f64::consts::PI;
        sum += at(t.to_degrees() as f32) as f64 * t.sin() * 0.5 * std::f64::consts::PI / n as f64;
    }
    let expect = 2.0 * std::f64::consts::PI * sum;
    assert!(
        ((sp.power().x as f64) - expect).abs() < 1e-4 * expect,
        "{} vs {expect}",
        sp.power().x
    );
}

#[test]
fn envmap_layout_and_rotation_follow_mitsuba() {
    // an 8 × 4 map whose red channel is the column number + 1: Mitsuba 3.9 (scalar_rgb) returns, toward
    // +x, 2.5 (u = 1/4: between columns 1 and 2), toward −x 6.5 (u = 3/4), and at the centre direction of
    // texel (x, y), (sin θ sin φ, cos θ, −sin θ cos φ) with φ = 2π (x + ½) / 8 and θ = π (y + ½) / 4, x + 1
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("env.exr");
    let pixels: Vec<Vec3> = (0..32)
        .map(|i| Vec3::new((i % 8 + 1) as f32, (i / 8 + 1) as f32, 0.0))
        .collect();
    veach::film::output::write_exr(
        &file,
        8,
        4,
        &[veach::film::output::ExrLayer {
            name: "",
            pixels: &pixels,
        }],
        &[],
    )
    .unwrap();
    let env = |rot: &str| {
        let s = xml_scene(&format!(
            r#"<emitter type="envmap"><string name="filename" value="{}"/><transform name="to_world">{rot}</transform></emitter>"#,
            file.display()
        ));
        move |d: Vec3| {
            s.lights[s.environment.unwrap() as usize]
                .radiance_from(d.normalize())
                .x
        }
    };
    let texel = |x: f32, y: f32| {
        let (phi, theta) = (2.0 * PI * (x + 0.5) / 8.0, PI * (y + 0.5) / 4.0);
        Vec3::new(
            theta.sin() * phi.sin(),
            theta.cos(),
            -theta.sin() * phi.cos(),
        )
    };
    let plain = env("");
    for (d, red) in [
        (Vec3::X, 2.5),
        (-Vec3::X, 6.5),
        (texel(0.0, 0.0), 1.0),
        (texel(3.0, 1.0), 4.0),
        (texel(5.0, 2.0), 6.0),
    ] {
        assert!((plain(d) - red).abs() < 1e-4, "{d}: {} vs {red}", plain(d));
    }
    // rotated by +90° about y, the map's +x (2.5) is seen toward R x = −z and its −x (6.5) toward +z
    let rotated = env(r#"<rotate y="1" angle="90"/>"#);
    assert!(
        (rotated(-Vec3::Z) - 2.5).abs() < 1e-4,
        "{}",
        rotated(-Vec3::Z)
    );
    assert!(
        (rotated(Vec3::Z) - 6.5).abs() < 1e-4,
        "{}",
        rotated(Vec3::Z)
    );
}

#[test]
fn sensors_match_their_json_counterparts() {
    let m = r#""m": {"type": "diffuse", "albedo": [0.5, 0.5, 0.5], "two_sided": false}"#;
    let ground = format!(r#"{{{QUAD}, "material": "m"}}"#);
    let a = xml(
        r#"<scene version="3.0.0"><sensor type="thinlens">
            <float name="fov" value="40"/><string name="fov_axis" value="y"/>
            <float name="aperture_radius" value="0.1"/><float name="focus_distance" value="4.5"/>
            <transform name="to_world"><lookat origin="1, 2, 5" target="0, 0.5, 0" up="0, 1, 0"/></transform>
            <film type="hdrfilm"><integer name="width" value="32"/><integer name="height" value="24"/></film>
        </sensor><shape type="rectangle"/></scene>"#,
    )
    .unwrap()
    .0;
    let b = load_json_str(
        &format!(
            r#"{{"camera": {{"type": "thin_lens", "position": [1, 2, 5], "look_at": [0, 0.5, 0], "fov": 40,
                 "resolution": [32, 24], "aperture_radius": 0.1, "focus_distance": 4.5}},
               "materials": {{{m}}}, "shapes": [{ground}]}}"#
        ),
        Path::new(ANCHOR_JSON),
    )
    .unwrap()
    .0;
    assert_same_scene(&a, &b, "thinlens");
}

/// Half the horizontal field of view, from the ray through the middle of the image's right edge.
fn half_x_fov_deg(s: &Scene) -> f32 {
    let c = &s.camera;
    let r = c.generate_ray(
        Vec2::new(c.width as f32, c.height as f32 / 2.0),
        Vec2::splat(0.5),
    );
    r.d.angle_between(c.frame.n).to_degrees()
}

#[test]
fn field_of_view_axes_follow_mitsuba() {
    // fov = 30°; x_fov by hand: x: 30; y: 2 atan(tan 15° · aspect); diagonal: the diagonal is
    // 2 tan 15° = 0.535898, the width 0.535898 / sqrt(1 + 1 / aspect²), x_fov = 2 atan(width / 2);
    // smaller / larger: y or x by aspect (values agree with Mitsuba 3.9's `x_fov` printout)
    let cases = [
        ("x", 300, 200, 30.0),
        ("x", 200, 300, 30.0),
        ("y", 300, 200, 43.7927),
        ("y", 200, 300, 20.2562),
        ("diagonal", 300, 200, 25.1368),
        ("diagonal", 200, 300, 16.9081),
        ("smaller", 300, 200, 43.7927),
        ("smaller", 200, 300, 30.0),
        ("larger", 300, 200, 30.0),
        ("larger", 200, 300, 20.2562),
    ];
    for (axis, w, h, x_fov) in cases {
        let (s, _) = xml(&format!(
            r#"<scene version="3.0.0"><sensor type="perspective"><float name="fov" value="30"/>
               <string name="fov_axis" value="{axis}"/>
               <film type="hdrfilm"><integer name="width" value="{w}"/><integer name="height" value="{h}"/></film>
               </sensor><shape type="rectangle"/></scene>"#
        ))
        .unwrap();
        let got = 2.0 * half_x_fov_deg(&s);
        assert!(
            (got - x_fov).abs() < 2e-3,
            "{axis} {w}x{h}: {got} vs {x_fov}"
        );
    }
}

#[test]
fn defaults_follow_mitsuba() {
    // no film, no sampler, no fov, no integrator
    let (s, _) =
        xml(r#"<scene version="3.0.0"><sensor type="perspective"/><shape type="sphere"/></scene>"#)
            .unwrap();
    // film 768 × 576; focal_length 50 mm on the 36 × 24 mm diagonal (43.2666 mm): diagonal fov
    // 2 atan(43.2666 / 100) = 46.793°; 4:3 makes the width 4/5 of the diagonal: x_fov =
    // 2 atan(0.8 · tan 23.3965°) = 2 atan(0.346133) = 38.185°
    assert_eq!((s.camera.width, s.camera.height), (768, 576));
    assert!((2.0 * half_x_fov_deg(&s) - 38.1848).abs() < 2e-3);
    // the camera at the origin looking along +z, up +y, with local +x to the image's left
    assert!(close3(s.camera.position, Vec3::ZERO, 1e-7));
    assert!(close3(s.camera.frame.n, Vec3::Z, 1e-6));
    assert!(close3(s.camera.frame.t, Vec3::Y, 1e-6));
    assert!(close3(s.camera.frame.s, -Vec3::X, 1e-6));
    // independent sampler: 4 spp; path with max_depth -1 (veach's largest, 1024), rr_depth 5
    let d = &s.defaults;
    assert_eq!(
        (d.integrator.as_str(), d.spp, d.max_depth, d.rr_depth),
        ("path", 4, 1024, 5)
    );
    assert!(!d.hide_emitters);

    let integ = |body: &str| {
        xml(&format!(r#"<scene version="3.0.0"><sensor type="perspective"/>{body}<shape type="sphere"/></scene>"#))
            .unwrap()
            .0
            .defaults
    };
    let d = integ(
        r#"<integrator type="bdpt"><integer name="max_depth" value="8"/><integer name="rr_depth" value="3"/><boolean name="hide_emitters" value="true"/></integrator>"#,
    );
    assert_eq!(
        (
            d.integrator.as_str(),
            d.max_depth,
            d.rr_depth,
            d.hide_emitters
        ),
        ("bdpt", 8, 3, true)
    );
    assert_eq!(integ(r#"<integrator type="ptracer"/>"#).integrator, "light");
    assert_eq!(integ(r#"<integrator type="direct"/>"#).max_depth, 2);
    assert_eq!(
        integ(r#"<integrator type="path"><integer name="max_depth" value="-1"/></integrator>"#)
            .max_depth,
        1024
    );

    // BSDF defaults on a sphere each
    let mat = |b: &str| {
        let s = xml_scene(&format!(r#"<shape type="sphere">{b}</shape>"#));
        s.materials[s.shapes[0].material as usize].kind.clone()
    };
    // dielectric: bk7 (1.5046) inside air (1.000277)
    let MaterialKind::Dielectric {
        eta,
        roughness: None,
        ..
    } = mat(r#"<bsdf type="dielectric"/>"#)
    else {
        panic!()
    };
    assert!((eta - 1.504_183).abs() < 1e-5, "{eta}");
    // roughdielectric and roughconductor: alpha 0.1 (Beckmann, approximated by GGX)
    let MaterialKind::Dielectric {
        roughness: Some((0.1, 0.1)),
        ..
    } = mat(r#"<bsdf type="roughdielectric"/>"#)
    else {
        panic!()
    };
    let MaterialKind::Conductor {
        fresnel: veach::bsdf::ConductorFresnel::None,
        roughness: Some((0.1, 0.1)),
        ..
    } = mat(r#"<bsdf type="roughconductor"/>"#)
    else {
        panic!()
    };
    // plastic: polypropylene (1.49) in air, diffuse 0.5, linear (nonlinear = false): Mitsuba's lobe
    // ρ / (1 − F_dr) with F_dr,int = 0.590479 (Mitsuba's printout) in veach's form ρ' / (1 − ρ' F):
    // k = 0.5 / 0.409521 = 1.220939, ρ' = k / (1 + k F) = 1.220939 / 1.720939 = 0.709461
    let MaterialKind::Plastic {
        diffuse: Texture::Constant(c),
        eta,
        fdr_int,
        ..
    } = mat(r#"<bsdf type="plastic"/>"#)
    else {
        panic!()
    };
    assert!((eta - 1.489_587).abs() < 1e-5, "{eta}");
    assert!((fdr_int - 0.590_479).abs() < 1e-3, "{fdr_int}");
    assert!((c.x - 0.709_461).abs() < 1e-3, "{c}");
    // conductor presets: Mitsuba's RGB values of its measured gold
    let MaterialKind::Conductor {
        fresnel: veach::bsdf::ConductorFresnel::Complex { eta, k },
        ..
    } = mat(r#"<bsdf type="conductor"><string name="material" value="Au"/></bsdf>"#)
    else {
        panic!()
    };
    assert!(
        close3(eta, Vec3::new(0.143036, 0.375307, 1.44205), 1e-5)
            && close3(k, Vec3::new(3.983, 2.38556, 1.60336), 1e-5)
    );
    // spot: cutoff 20°, beam 15°
    let s = xml_scene(r#"<emitter type="spot"/>"#);
    let Light::Spot(sp) = &s.lights[0] else {
        panic!()
    };
    assert!((sp.cos_cutoff - 20f32.to_radians().cos()).abs() < 1e-6);
    assert!((sp.cos_falloff_start - 15f32.to_radians().cos()).abs() < 1e-6);
    assert!(close3(sp.frame.n, Vec3::Z, 1e-6));
    assert_eq!(sp.falloff, veach::light::SpotFalloff::LinearAngle);
}

#[test]
fn transforms_compose_in_mitsuba_order() {
    // (operations, where they move the unit sphere's centre, its radius): worked out by hand;
    // each operation applies after the ones before it (M = op_n ⋯ op_1)
    let r2 = std::f32::consts::FRAC_1_SQRT_2;
    let cases: Vec<(&str, Vec3, f32)> = vec![
        (r#"<translate x="1"/>"#, Vec3::X, 1.0),
        (
            r#"<translate value="1 2 3"/>"#,
            Vec3::new(1.0, 2.0, 3.0),
            1.0,
        ),
        // translate, then rotate about +y by 90° (right-handed: +x → −z)
        (
            r#"<translate x="1"/><rotate y="1" angle="90"/>"#,
            -Vec3::Z,
            1.0,
        ),
        // rotate first: the centre stays at the origin, then moves by +x
        (
            r#"<rotate y="1" angle="90"/><translate x="1"/>"#,
            Vec3::X,
            1.0,
        ),
        // +z rotation by 90°: +x → +y; the axis need not be unit length
        (
            r#"<translate x="1"/><rotate value="0, 0, 5" angle="90"/>"#,
            Vec3::Y,
            1.0,
        ),
        // 45° about +x takes (0, 1, 0) to (0, cos 45°, sin 45°)
        (
            r#"<translate y="1"/><rotate x="1" angle="45"/>"#,
            Vec3::new(0.0, r2, r2),
            1.0,
        ),
        (r#"<scale value="2"/><translate z="1"/>"#, Vec3::Z, 2.0),
        (
            r#"<translate z="1"/><scale value="2"/>"#,
            Vec3::new(0.0, 0.0, 2.0),
            2.0,
        ),
        // row-major: the translation is the last column
        (
            r#"<matrix value="1 0 0 5  0 1 0 6  0 0 1 7  0 0 0 1"/>"#,
            Vec3::new(5.0, 6.0, 7.0),
            1.0,
        ),
        // a 3 × 3 matrix is the linear part: this one rotates +x to +y
        (
            r#"<translate x="1"/><matrix value="0 -1 0  1 0 0  0 0 1"/>"#,
            Vec3::Y,
            1.0,
        ),
        // lookat puts the origin at `origin`
        (
            r#"<lookat origin="1, 2, 3" target="1, 2, 4" up="0, 1, 0"/>"#,
            Vec3::new(1.0, 2.0, 3.0),
            1.0,
        ),
        // …and maps local +z to the viewing direction: from (1, 1, 1) toward (1, 1, 0), local z = −z
        (
            r#"<translate z="2"/><lookat origin="1, 1, 1" target="1, 1, 0"/>"#,
            Vec3::new(1.0, 1.0, -1.0),
            1.0,
        ),
    ];
    for (ops, center, radius) in cases {
        let s = xml_scene(&format!(
            r#"<shape type="sphere"><transform name="to_world">{ops}</transform></shape>"#
        ));
        let sp = &s.spheres[0];
        assert!(
            close3(sp.center, center, 1e-6) && (sp.radius - radius).abs() < 1e-6,
            "{ops}: centre {} radius {} (expected {center}, {radius})",
            sp.center,
            sp.radius
        );
    }
    // per-axis scale defaults to 1 on the axes not given: the rectangle becomes [-3, 3] × [-1, 1]
    let s = xml_scene(
        r#"<shape type="rectangle"><transform name="to_world"><scale x="3"/></transform></shape>"#,
    );
    let (lo, hi) = shape_bounds(&s, 0);
    assert!(
        close3(lo, Vec3::new(-3.0, -1.0, 0.0), 1e-6) && close3(hi, Vec3::new(3.0, 1.0, 0.0), 1e-6)
    );
}

#[test]
fn lookat_builds_the_camera_frame_and_mirrors_are_kept() {
    // looking from (0, 0, 5) toward the origin with up +y: the image's right is forward × up = +x
    let s = xml_scene("");
    let c = &s.camera;
    let right_edge = c.generate_ray(Vec2::new(32.0, 12.0), Vec2::splat(0.5));
    assert!(right_edge.d.x > 0.3 && right_edge.d.z < 0.0);
    assert!(!c.is_mirrored());
    // a sensor mirrored by <scale x="-1"/> before the lookat sees the image flipped left to right
    let (m, _) = xml(&format!(
        r#"<scene version="3.0.0">{}<shape type="rectangle"/></scene>"#,
        SENSOR.replace("<lookat", r#"<scale x="-1"/><lookat"#)
    ))
    .unwrap();
    assert!(m.camera.is_mirrored());
    let r = m
        .camera
        .generate_ray(Vec2::new(32.0, 12.0), Vec2::splat(0.5));
    assert!(
        close3(r.d, right_edge.d * Vec3::new(-1.0, 1.0, 1.0), 1e-5),
        "{}",
        r.d
    );
    // and the mirror survives a resolution change
    assert!(m.camera.with_resolution(16, 16).unwrap().is_mirrored());
    // a camera transform with a scale is refused, as Mitsuba does
    let e = xml(&format!(
        r#"<scene version="3.0.0">{}</scene>"#,
        SENSOR.replace("<lookat", r#"<scale value="2"/><lookat"#)
    ))
    .err()
    .unwrap();
    assert!(e.message.contains("scale"), "{e}");
}

#[test]
fn parameters_defaults_includes_and_references() {
    let body = r#"<scene version="3.0.0">
    <default name="r" value="2"/>
    <default name="m" value="grey"/>
    <sensor type="perspective"/>
    <bsdf type="diffuse" id="grey"/>
    <shape type="sphere"><float name="radius" value="$r"/><ref id="$m"/></shape>
</scene>"#;
    let (s, _) = xml(body).unwrap();
    assert_eq!(s.spheres[0].radius, 2.0);
    // -D overrides a <default>
    let (s, _) = xml_with(body, &[("r", "3.5")]).unwrap();
    assert_eq!(s.spheres[0].radius, 3.5);
    // an undefined parameter is an error at its element
    let e = xml(r#"<scene version="3.0.0">
<sensor type="perspective"/>
<shape type="sphere"><float name="radius" value="$size"/></shape></scene>"#)
    .err()
    .unwrap();
    assert_eq!(e.line, Some(3), "{e}");
    assert!(e.message.contains("$size"), "{e}");

    // <include>: a scene file's children are merged; a forward <ref> resolves
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("parts.xml"),
        r#"<scene version="3.0.0"><bsdf type="conductor" id="metal"/><shape type="sphere"><ref id="metal"/></shape></scene>"#,
    )
    .unwrap();
    let main = dir.path().join("main.xml");
    std::fs::write(
        &main,
        r#"<scene version="3.0.0"><sensor type="perspective"/>
           <shape type="rectangle"><ref id="metal"/></shape>
           <include filename="parts.xml"/></scene>"#,
    )
    .unwrap();
    let (s, _) = veach::scene_file::load(&main).unwrap();
    assert_eq!(s.shapes.len(), 2);
    assert_eq!(s.shapes[0].material, s.shapes[1].material);
    assert!(matches!(
        s.materials[s.shapes[0].material as usize].kind,
        MaterialKind::Conductor { .. }
    ));
    // an included file whose root is one object (with its own version attribute) becomes that child
    std::fs::write(
        dir.path().join("glass.xml"),
        r#"<bsdf version="3.0.0" type="dielectric"><float name="int_ior" value="1.7"/><float name="ext_ior" value="1"/></bsdf>"#,
    )
    .unwrap();
    let one = dir.path().join("one.xml");
    std::fs::write(
        &one,
        r#"<scene version="3.0.0"><sensor type="perspective"/>
           <shape type="sphere"><include filename="glass.xml"/></shape></scene>"#,
    )
    .unwrap();
    let (s, _) = veach::scene_file::load(&one).unwrap();
    let MaterialKind::Dielectric { eta, .. } = s.materials[s.shapes[0].material as usize].kind
    else {
        panic!("the included BSDF")
    };
    assert!((eta - 1.7).abs() < 1e-6);
    // the files a scene is made from, for its hash in reference files: includes (nested too), meshes and
    // textures, each once, in the order first read (the whole document with its includes is read before the
    // objects are built)
    std::fs::copy(
        "scenes/textures/checker.png",
        dir.path().join("checker.png"),
    )
    .unwrap();
    std::fs::write(
        dir.path().join("tri.obj"),
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
    )
    .unwrap();
    std::fs::write(
        dir.path().join("textured.xml"),
        r#"<scene version="3.0.0"><bsdf type="diffuse" id="tex"><texture name="reflectance" type="bitmap">
           <string name="filename" value="checker.png"/></texture></bsdf>
           <shape type="obj"><string name="filename" value="tri.obj"/><ref id="tex"/></shape>
           <shape type="obj"><string name="filename" value="tri.obj"/><ref id="tex"/></shape></scene>"#,
    )
    .unwrap();
    let all = dir.path().join("all.xml");
    std::fs::write(
        &all,
        r#"<scene version="3.0.0"><sensor type="perspective"/>
           <include filename="parts.xml"/><include filename="textured.xml"/>
           <shape type="sphere"><include filename="glass.xml"/></shape></scene>"#,
    )
    .unwrap();
    let (_, _, inputs) = veach::scene_file::load_with_inputs(&all, &[]).unwrap();
    let names: Vec<String> = inputs
        .iter()
        .map(|p| p.strip_prefix(dir.path()).unwrap().display().to_string())
        .collect();
    assert_eq!(
        names,
        [
            "parts.xml",
            "textured.xml",
            "glass.xml",
            "checker.png",
            "tri.obj"
        ]
    );
    // each load records its own files only
    let (_, _, again) = veach::scene_file::load_with_inputs(&one, &[]).unwrap();
    assert_eq!(again, [dir.path().join("glass.xml")]);
    // -D is refused for JSON scenes
    let e = veach::scene_file::load_with(
        Path::new("scenes/cornell-box.json"),
        &[("x".to_string(), "1".to_string())],
    )
    .err()
    .unwrap();
    assert!(e.message.contains("-D"), "{e}");
}

/// (scene body, line expected in the error, words the message must contain)
#[test]
fn malformed_files_fail_with_line_and_reason() {
    let cases: Vec<(&str, usize, &[&str])> = vec![
        ("<scene version=\"3.0.0\">\n<sensor type=\"perspective\">\n</scene>", 3, &["malformed XML"]),
        ("<scene>\n</scene>", 1, &["version"]),
        ("<scene version=\"3.0.0\">\n<sensor type=\"perspective\"/>\n<shape type=\"torus\"/></scene>", 3, &["<shape type=\"torus\">", "unknown shape"]),
        ("<scene version=\"3.0.0\">\n<sensor type=\"perspective\"/>\n<shape type=\"sphere\">\n<float name=\"radiuss\" value=\"1\"/></shape></scene>", 4, &["radiuss"]),
        ("<scene version=\"3.0.0\">\n<sensor type=\"perspective\"/>\n<shape type=\"sphere\">\n<float name=\"radius\" value=\"big\"/></shape></scene>", 4, &["not a number"]),
        ("<scene version=\"3.0.0\">\n<sensor type=\"perspective\"/>\n<shape type=\"sphere\">\n<string name=\"radius\" value=\"1\"/></shape></scene>", 4, &["radius", "<float>"]),
        ("<scene version=\"3.0.0\">\n<sensor type=\"perspective\"/>\n<shape type=\"sphere\">\n<ref id=\"nothing\"/></shape></scene>", 4, &["nothing"]),
        ("<scene version=\"3.0.0\">\n<sensor type=\"perspective\"/>\n<bsdf type=\"diffuse\" id=\"a\"/>\n<bsdf type=\"diffuse\" id=\"a\"/></scene>", 4, &["duplicate id"]),
        ("<scene version=\"3.0.0\">\n<shape type=\"sphere\"/></scene>", 1, &["no <sensor>"]),
        ("<scene version=\"3.0.0\">\n<sensor type=\"perspective\"/>\n<shape type=\"sphere\"><bsdf type=\"roughconductor\">\n<string name=\"distribution\" value=\"phong\"/></bsdf></shape></scene>", 3, &["phong"]),
        ("<scene version=\"3.0.0\">\n<sensor type=\"perspective\"/>\n<shape type=\"sphere\">\n<bsdf type=\"dielectric\"><string name=\"int_ior\" value=\"unobtainium\"/></bsdf></shape></scene>", 4, &["unobtainium", "bk7"]),
        ("<scene version=\"3.0.0\">\n<sensor type=\"perspective\"/>\n<shape type=\"obj\"><string name=\"filename\" value=\"nope.obj\"/></shape></scene>", 3, &["nope.obj", "no such file"]),
        ("<scene version=\"3.0.0\">\n<sensor type=\"perspective\"/>\n<medium type=\"homogeneous\"/></scene>", 3, &["media"]),
        ("<scene version=\"3.0.0\">\n<sensor type=\"perspective\"/>\n<shape type=\"sphere\"><translate x=\"1\"/></shape></scene>", 3, &["inside <transform>"]),
        ("<scene version=\"3.0.0\">\n<sensor type=\"perspective\"><spectrum name=\"x\" value=\"400:1, 700:2\"/></sensor></scene>", 2, &["constant spectrum"]),
        ("<scene version=\"3.0.0\">\n<sensor type=\"orthographic\"/></scene>", 2, &["orthographic"]),
        ("<scene version=\"3.0.0\">\n<sensor type=\"perspective\"/>\n<integrator type=\"photonmapper\"/></scene>", 3, &["photonmapper"]),
        // a declared BSDF is checked even when no shape uses it
        ("<scene version=\"3.0.0\">\n<sensor type=\"perspective\"/>\n<bsdf type=\"diffuse\" id=\"x\">\n<rgb name=\"reflectance\" value=\"2\"/></bsdf></scene>", 4, &["reflectance", "[0, 1]"]),
    ];
    for (body, line, words) in cases {
        let e = match xml(body) {
            Err(e) => e,
            Ok(_) => panic!("accepted:\n{body}"),
        };
        let text = e.to_string();
        assert_eq!(e.line, Some(line), "{text}\n{body}");
        assert!(text.starts_with(&format!("{ANCHOR_XML}:{line}:")), "{text}");
        for w in words {
            assert!(text.contains(w), "'{w}' missing from: {text}");
        }
    }
}

#[test]
fn approximations_warn_once_with_plugin_and_line() {
    let (_, w) = xml(
        r#"<scene version="3.0.0">
<sensor type="perspective"><film type="hdrfilm"><integer name="crop_width" value="10"/><rfilter type="gaussian"/></film></sensor>
<shape type="sphere"><bsdf type="roughconductor"/></shape>
<shape type="sphere"><bsdf type="roughconductor"/></shape>
<shape type="sphere"><bsdf type="roughplastic"/></shape>
</scene>"#,
    )
    .unwrap();
    let beck: Vec<&String> = w.iter().filter(|w| w.contains("Beckmann")).collect();
    assert_eq!(beck.len(), 1, "{w:?}");
    assert!(
        beck[0].contains(":3:")
            && beck[0].contains("<bsdf type=\"roughconductor\">")
            && beck[0].contains("1 more"),
        "{}",
        beck[0]
    );
    assert!(
        w.iter()
            .any(|w| w.contains("roughplastic") && w.contains("smooth plastic")),
        "{w:?}"
    );
    assert!(w.iter().any(|w| w.contains("crop_width")), "{w:?}");
    assert!(
        w.iter()
            .any(|w| w.contains("gaussian") && w.contains("box filter")),
        "{w:?}"
    );
}

#[test]
fn mitsuba_06_files_are_upgraded_like_mitsuba_3_does() {
    let (s, w) = xml(
        r#"<scene version="0.6.0"><sensor type="perspective"><float name="fov" value="40"/>
           <transform name="toWorld"><lookat origin="0, 0, 5" target="0, 0, 0" up="0, 1, 0"/></transform></sensor>
           <shape type="sphere"><bsdf type="dielectric"><float name="intIOR" value="1.33"/><float name="extIOR" value="1"/></bsdf></shape>
           <shape type="sphere"><bsdf type="diffuse"><rgb name="diffuseReflectance" value="0.25"/></bsdf></shape></scene>"#,
    )
    .unwrap();
    assert!(
        w.iter()
            .any(|w| w.contains("0.x") && w.contains("camelCase")),
        "{w:?}"
    );
    assert!(close3(s.camera.position, Vec3::new(0.0, 0.0, 5.0), 1e-6));
    let MaterialKind::Dielectric { eta, .. } = s.materials[0].kind else {
        panic!()
    };
    assert!((eta - 1.33).abs() < 1e-6);
    let MaterialKind::Diffuse {
        albedo: Texture::Constant(c),
    } = &s.materials[1].kind
    else {
        panic!()
    };
    assert_eq!(*c, Vec3::splat(0.25));
}

fn cornell(ext: &str, res: u32) -> Scene {
    let (mut s, _) =
        veach::scene_file::load(Path::new(&format!("scenes/cornell-box.{ext}"))).unwrap();
    s.camera = s.camera.with_resolution(res, res).unwrap();
    s
}

#[test]
fn cornell_box_renders_the_same_from_both_formats() {
    let (x, j) = (cornell("xml", 24), cornell("json", 24));
    assert_same_scene(&x, &j, "cornell box");
    assert_eq!(x.defaults.spp, j.defaults.spp);
    assert_eq!(x.defaults.max_depth, j.defaults.max_depth);
    assert_eq!(x.defaults.integrator, j.defaults.integrator);
    for kind in [
        IntegratorKind::Path,
        IntegratorKind::Light,
        IntegratorKind::Bdpt,
    ] {
        // one thread: the sums of splatted contributions are then in one order (with several threads the
        // splat buffers are merged in an order that can differ in the last bits from run to run)
        let mut st = settings(kind, 2, 6, 11);
        st.threads = 1;
        let (a, b) = (
            render(&x, &st).unwrap().film.image(),
            render(&j, &st).unwrap().film.image(),
        );
        assert!(a.iter().any(|p| p.max_element() > 0.0));
        assert_eq!(a, b, "{kind:?}: the images differ");
    }
}

/// A black lamp facing the camera under a constant sky, over a diffuse floor they light; `hide` sets
/// hide_emitters.
fn lamp_scene(hide: bool, floor: bool) -> Scene {
    let floor = if floor {
        r#"<shape type="rectangle"><transform name="to_world"><scale value="3"/><rotate x="1" angle="-90"/><translate y="-1"/></transform></shape>"#
    } else {
        ""
    };
    xml_scene(&format!(
        r#"<integrator type="path"><boolean name="hide_emitters" value="{hide}"/></integrator>
           <emitter type="constant"><rgb name="radiance" value="0.5"/></emitter>
           <shape type="rectangle"><transform name="to_world"><scale value="0.5"/></transform>
           <bsdf type="diffuse"><rgb name="reflectance" value="0"/></bsdf>
           <emitter type="area"><rgb name="radiance" value="4"/></emitter></shape>{floor}"#
    ))
}

fn hide_settings(
    s: &Scene,
    kind: IntegratorKind,
    spp: u32,
    seed: u64,
) -> veach::render::RenderSettings {
    let mut st = settings(kind, spp, 3, seed);
    st.integrator.hide_emitters = s.defaults.hide_emitters;
    st
}

#[test]
fn hide_emitters_drops_only_directly_seen_emitters() {
    assert!(lamp_scene(true, false).defaults.hide_emitters);
    // only the lamp and the sky: every path has one segment; hidden, the image is black in every integrator
    for kind in [
        IntegratorKind::Path,
        IntegratorKind::Light,
        IntegratorKind::Bdpt,
    ] {
        for hide in [false, true] {
            let s = lamp_scene(hide, false);
            let img = render(&s, &hide_settings(&s, kind, 4, 1))
                .unwrap()
                .film
                .image();
            let sum: f32 = img.iter().map(|p| p.x).sum();
            assert_eq!(sum == 0.0, hide, "{kind:?} hide={hide}: sum {sum}");
        }
    }
    // with the floor: the path tracer's hidden image is its full image minus the emitter seen directly
    // (the same random numbers: only the one-segment term is left out)
    let (shown, hidden) = (lamp_scene(false, true), lamp_scene(true, true));
    let full = render(&shown, &hide_settings(&shown, IntegratorKind::Path, 4, 3))
        .unwrap()
        .film
        .image();
    let hid = render(&hidden, &hide_settings(&hidden, IntegratorKind::Path, 4, 3))
        .unwrap()
        .film
        .image();
    let mut one = settings(IntegratorKind::Path, 4, 1, 3);
    one.integrator.hide_emitters = false;
    let direct = render(&shown, &one).unwrap().film.image();
    for i in 0..full.len() {
        assert!(
            close3(hid[i], full[i] - direct[i], 1e-5),
            "pixel {i}: {} vs {}",
            hid[i],
            full[i] - direct[i]
        );
    }
    assert!(hid.iter().any(|p| p.x > 0.0), "the lit floor stays");
    // BDPT and the light tracer agree with the path tracer on the hidden image
    // (the light tracer sees the sky's light on the floor through the lens only: it needs more samples)
    let images =
        |kind, spp| common::block_images(&hidden, &hide_settings(&hidden, kind, spp, 5), 8);
    let p = region_stats(&images(IntegratorKind::Path, 32), |_| true);
    for (kind, spp) in [(IntegratorKind::Bdpt, 32), (IntegratorKind::Light, 256)] {
        let o = region_stats(&images(kind, spp), |_| true);
        assert_agree_resolved(
            &o,
            &p,
            4.0,
            0.05,
            &format!("{kind:?} vs path, hide_emitters"),
        );
    }
}

/// Where a bitmap lands: probed with Mitsuba 3.9 on a 1 × 2 image (top row red, bottom green), a ray
/// down −z at (0.5, −0.5) hits the rectangle at Mitsuba uv (0.75, 0.25), the centre of the top row: red;
/// an OBJ quad over [-1, 1]² with vt = ((x + 1) / 2, (y + 1) / 2) there reads green (Mitsuba flips OBJ's
/// v), and red again with flip_tex_coords false.
#[test]
fn textures_land_where_mitsuba_puts_them() {
    use veach::texture::Image;
    let image = Image {
        width: 1,
        height: 2,
        pixels: vec![Vec3::X, Vec3::Y],
    };
    let dir = tempfile::tempdir().unwrap();
    let obj = dir.path().join("quad.obj");
    std::fs::write(
        &obj,
        "v -1 -1 0\nv 1 -1 0\nv 1 1 0\nv -1 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nf 1/1 2/2 3/3\nf 1/1 3/3 4/4\n",
    )
    .unwrap();
    let hit = |shape: &str| {
        let s = xml_scene(shape);
        let ray = veach::math::Ray::new(Vec3::new(0.5, -0.5, 5.0), -Vec3::Z, f32::INFINITY);
        let si = s.intersect(&ray).expect("a hit");
        (si.uv, image.lookup(si.uv))
    };
    let (uv, c) = hit(r#"<shape type="rectangle"/>"#);
    assert!((uv - Vec2::new(0.75, 0.75)).length() < 1e-5, "{uv}");
    assert!(c.x > 0.99 && c.y < 0.01, "rectangle: {c}");
    let (_, c) = hit(&format!(
        r#"<shape type="obj"><string name="filename" value="{}"/></shape>"#,
        obj.display()
    ));
    assert!(c.y > 0.99 && c.x < 0.01, "obj: {c}");
    // PLY: Mitsuba keeps the file's v (flip_tex_coords false), so the same quad reads red (the top row),
    // as Mitsuba 3.9 does on it
    let ply = dir.path().join("quad.ply");
    std::fs::write(
        &ply,
        "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\n\
         property float u\nproperty float v\nelement face 2\nproperty list uchar int vertex_indices\nend_header\n\
         -1 -1 0 0 0\n1 -1 0 1 0\n1 1 0 1 1\n-1 1 0 0 1\n3 0 1 2\n3 0 2 3\n",
    )
    .unwrap();
    let (_, c) = hit(&format!(
        r#"<shape type="ply"><string name="filename" value="{}"/></shape>"#,
        ply.display()
    ));
    assert!(c.x > 0.99 && c.y < 0.01, "ply: {c}");
    let (_, c) = hit(&format!(
        r#"<shape type="ply"><string name="filename" value="{}"/><boolean name="flip_tex_coords" value="true"/></shape>"#,
        ply.display()
    ));
    assert!(c.y > 0.99 && c.x < 0.01, "ply with flip: {c}");
    // without Mitsuba's flip the OBJ's v is read top-down
    let (_, c) = hit(&format!(
        r#"<shape type="obj"><string name="filename" value="{}"/><boolean name="flip_tex_coords" value="false"/></shape>"#,
        obj.display()
    ));
    assert!(c.x > 0.99 && c.y < 0.01, "obj without flip: {c}");
}

#[test]
fn ply_shapes_match_the_json_ply_shape() {
    let dir = tempfile::tempdir().unwrap();
    let ply = dir.path().join("tet.ply");
    // a binary little-endian tetrahedron with normals
    let mut data = b"ply\nformat binary_little_endian 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\nproperty float nx\nproperty float ny\nproperty float nz\nelement face 4\nproperty list uchar int vertex_indices\nend_header\n".to_vec();
    let verts = [
        [0.0f32, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, 0.0, 1.0],
    ];
    for v in verts {
        let n = (Vec3::from(v) - Vec3::splat(0.25)).normalize();
        for x in v.iter().chain(n.to_array().iter()) {
            data.extend_from_slice(&x.to_le_bytes());
        }
    }
    for f in [[0i32, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]] {
        data.push(3);
        for i in f {
            data.extend_from_slice(&i.to_le_bytes());
        }
    }
    std::fs::write(&ply, data).unwrap();
    let m = r#""m": {"type": "diffuse", "albedo": [0.5, 0.5, 0.5], "two_sided": false}"#;
    let a = xml_scene(&format!(
        r#"<shape type="ply"><string name="filename" value="{}"/>
           <transform name="to_world"><scale value="2"/><translate x="1"/></transform>
           <emitter type="area"/></shape>"#,
        ply.display()
    ));
    let b = json_scene(
        m,
        &format!(
            r#"{{"type": "ply", "file": "{}", "material": "m", "emission": [1, 1, 1],
                 "transform": [{{"scale": 2}}, {{"translate": [1, 0, 0]}}]}}"#,
            ply.display()
        ),
        "",
    );
    assert_same_scene(&a, &b, "ply");
    assert!(a.meshes[0].normals.is_some());
}

/// A gallery scene's XML or JSON file at `res` × `res`.
fn gallery(name: &str, ext: &str, res: u32) -> Scene {
    let (mut s, _) = veach::scene_file::load(Path::new(&format!("scenes/{name}.{ext}"))).unwrap();
    s.camera = s.camera.with_resolution(res, res).unwrap();
    s
}

/// The unit geometric normal (p1 − p0) × (p2 − p0) of every triangle of mesh shape `i`.
fn triangle_normals(s: &Scene, i: usize) -> Vec<Vec3> {
    let ShapeGeometry::Mesh(m) = s.shapes[i].geometry else {
        panic!("shape {i} is not a mesh")
    };
    let m = &s.meshes[m as usize];
    m.indices
        .iter()
        .map(|t| {
            let p = t.map(|k| m.positions[k as usize]);
            (p[1] - p[0]).cross(p[2] - p[0]).normalize()
        })
        .collect()
}

#[test]
fn cornell_caustic_renders_the_same_from_both_formats() {
    let (x, j) = (
        gallery("cornell-caustic", "xml", 24),
        gallery("cornell-caustic", "json", 24),
    );
    assert_same_scene(&x, &j, "cornell caustic");
    assert_eq!(x.defaults.spp, j.defaults.spp);
    assert_eq!(x.defaults.max_depth, 16);
    assert_eq!(x.defaults.max_depth, j.defaults.max_depth);
    assert_eq!(x.defaults.rr_depth, j.defaults.rr_depth);
    assert_eq!(x.defaults.seed, j.defaults.seed);
    assert!(!x.defaults.hide_emitters && !j.defaults.hide_emitters);
    // the one documented difference: Mitsuba 3 has no BDPT, so the XML file's integrator is its path tracer
    assert_eq!(
        (
            x.defaults.integrator.as_str(),
            j.defaults.integrator.as_str()
        ),
        ("path", "bdpt")
    );

    // Orientation, worked out by hand from Mitsuba's rules: a `rectangle` has normal +z, and `to_world`
    // turns it by the inverse transpose of the matrix's linear part; every matrix in the file has
    // orthogonal columns (edge_u / 2, edge_v / 2, n), so its normal is the third column, n. The walls
    // face into the box [-1, 1]³ and the light faces down; the spheres' normals point outward.
    let inward = [
        ("floor", Vec3::Y),
        ("ceiling", Vec3::NEG_Y),
        ("back wall", Vec3::Z),
        ("left wall", Vec3::X),
        ("right wall", Vec3::NEG_X),
        ("ceiling light", Vec3::NEG_Y),
    ];
    for (i, (name, n)) in inward.iter().enumerate() {
        assert_eq!(x.shapes[i].name, *name);
        for (k, tn) in triangle_normals(&x, i).iter().enumerate() {
            assert!(
                close3(*tn, *n, 1e-6),
                "{name}: triangle {k} faces {tn}, not {n}"
            );
        }
    }
    // one rectangle light, one-sided (Mitsuba's area emitters emit on the side of the normal), facing down
    let emitting: Vec<usize> = (0..x.shapes.len())
        .filter(|&i| x.shapes[i].emission.is_some())
        .collect();
    assert_eq!(emitting, vec![5]);
    assert!(!x.shapes[5].emission.unwrap().two_sided);
    assert_eq!(x.lights.len(), 1);
    assert_eq!(light_kind(&x.lights[0]), "rectangle");
    assert!(close3(light_normal(&x.lights[0]), Vec3::NEG_Y, 1e-6));
    for (i, (c, r)) in [
        (6, (Vec3::new(0.45, -0.7, 0.35), 0.3)),
        (7, (Vec3::new(-0.42, -0.62, -0.35), 0.38)),
    ] {
        let ShapeGeometry::Sphere(k) = x.shapes[i].geometry else {
            panic!("shape {i} is not a sphere")
        };
        let sp = &x.spheres[k as usize];
        assert!(close3(sp.center, c, 1e-6) && close(sp.radius, r, 1e-6));
        assert!(!sp.flip, "shape {i}: a sphere's normals point outward");
    }

    for kind in [
        IntegratorKind::Path,
        IntegratorKind::Light,
        IntegratorKind::Bdpt,
    ] {
        // the scene's own depth and Russian roulette (refraction scales the throughput: the roulette's
        // random decisions must see the same numbers too); one thread, as for the Cornell box
        let mut st = settings(kind, 2, x.defaults.max_depth, 11);
        st.integrator.rr_depth = x.defaults.rr_depth;
        st.threads = 1;
        let (a, b) = (
            render(&x, &st).unwrap().film.image(),
            render(&j, &st).unwrap().film.image(),
        );
        assert!(a.iter().any(|p| p.max_element() > 0.0));
        assert_eq!(a, b, "{kind:?}: the images differ");
    }
}
