//! Valid scenes that are probably not what was meant: no lights, lights of zero power, the camera inside an
//! object, every light hidden behind geometry. Each loads with a warning that says so, and each renders with
//! all three integrators to a finite image (black where no light can reach the camera: exactly zero, since
//! no path can carry light there) without rejected samples. The bundled scenes, caustic-only light paths
//! included, raise none of these warnings.
use std::path::Path;
use veach::integrators::{IntegratorKind, IntegratorSettings};
use veach::render::{render, RenderSettings};
use veach::scene::Scene;

const CAMERA: &str = r#""camera": {"position": [0, 1, 4], "look_at": [0, 0.5, 0], "fov": 40, "resolution": [16, 12]}"#;
const MATERIALS: &str = r#""materials": {"white": {"type": "diffuse", "albedo": [0.7, 0.7, 0.7]},
  "glass": {"type": "dielectric", "ior": 1.5}}"#;
const FLOOR: &str = r#"{"type": "quad", "name": "floor", "corner": [-5, 0, 5], "edge_u": [10, 0, 0], "edge_v": [0, 0, -10], "material": "white"}"#;

fn scene(camera: &str, shapes: &[&str], lights: &[&str]) -> String {
    format!(
        "{{ {camera},\n {MATERIALS},\n \"shapes\": [{}],\n \"lights\": [{}] }}",
        shapes.join(", "),
        lights.join(", ")
    )
}

fn load(text: &str) -> (Scene, Vec<String>) {
    veach::scene_file::load_json_str(text, Path::new("degenerate.json"))
        .unwrap_or_else(|e| panic!("{e}"))
}

/// Renders with each integrator; returns the largest pixel value, after checking every pixel is finite and
/// non-negative and nothing was rejected.
fn render_all(scene: &Scene, what: &str) -> [f32; 3] {
    let mut max = [0.0; 3];
    for (i, kind) in [
        IntegratorKind::Path,
        IntegratorKind::Light,
        IntegratorKind::Bdpt,
    ]
    .into_iter()
    .enumerate()
    {
        let settings = RenderSettings {
            integrator: IntegratorSettings {
                kind,
                max_depth: 8,
                ..Default::default()
            },
            spp: 8,
            threads: 2,
            ..Default::default()
        };
        let out = render(scene, &settings).unwrap();
        assert_eq!(
            out.stats.bad.count,
            0,
            "{what}, {}: rejected samples",
            kind.name()
        );
        let img = out.film.image();
        assert!(
            img.iter().all(|p| p.is_finite() && p.min_element() >= 0.0),
            "{what}, {}: a pixel is not finite or negative",
            kind.name()
        );
        max[i] = img.iter().map(|p| p.max_element()).fold(0.0, f32::max);
    }
    max
}

fn has(warnings: &[String], text: &str) -> bool {
    warnings.iter().any(|w| w.contains(text))
}

const NO_LIGHT_REACHES: &str = "no light reached the camera in a probe of";

#[test]
fn a_scene_without_lights_warns_and_renders_black() {
    let (s, w) = load(&scene(CAMERA, &[FLOOR], &[]));
    assert!(
        has(
            &w,
            "degenerate.json: the scene has no lights: the image will be black"
        ),
        "{w:?}"
    );
    assert_eq!(w.len(), 1, "{w:?}");
    assert_eq!(render_all(&s, "no lights"), [0.0; 3]);
}

#[test]
fn lights_of_zero_power_warn_and_render_black() {
    let lamp = r#"{"type": "quad", "name": "lamp", "corner": [-0.5, 2, -0.5], "edge_u": [1, 0, 0], "edge_v": [0, 0, 1], "material": "white", "emission": [0, 0, 0]}"#;
    let (s, w) = load(&scene(
        CAMERA,
        &[FLOOR, lamp],
        &[r#"{"type": "point", "position": [0, 2, 1], "intensity": [0, 0, 0]}"#],
    ));
    for text in [
        "shapes[1].emission: zero emission: the shape is not a light",
        "lights[0].intensity: zero intensity: the light emits nothing",
        "every light has zero power: the image will be black",
    ] {
        assert!(has(&w, text), "no warning {text:?} in {w:?}");
    }
    // no probe warning on top: there is no light to probe
    assert!(!has(&w, NO_LIGHT_REACHES), "{w:?}");
    assert_eq!(render_all(&s, "zero power"), [0.0; 3]);
    // one zero light beside a bright one: warned, and the image is lit
    let (s, w) = load(&scene(
        CAMERA,
        &[FLOOR],
        &[
            r#"{"type": "point", "position": [0, 2, 1], "intensity": [0, 0, 0]}"#,
            r#"{"type": "point", "position": [0, 2, 1], "intensity": [5, 5, 5]}"#,
        ],
    ));
    assert!(has(&w, "lights[0].intensity: zero intensity"), "{w:?}");
    assert_eq!(w.len(), 1, "{w:?}");
    assert!(render_all(&s, "one zero light").iter().all(|&m| m > 0.0));
}

#[test]
fn a_camera_inside_a_shape_is_reported_with_the_shape_name() {
    let point = r#"{"type": "point", "position": [0, 3, 1], "intensity": [5, 5, 5]}"#;
    // inside an opaque ball (outward normals): black, and warned
    let ball = r#"{"type": "sphere", "name": "the ball", "center": [0, 1, 4], "radius": 0.5, "material": "white"}"#;
    let (s, w) = load(&scene(CAMERA, &[FLOOR, ball], &[point]));
    assert!(
        has(&w, "camera.position: the camera is inside the ball"),
        "{w:?}"
    );
    assert_eq!(render_all(&s, "inside a ball"), [0.0; 3]);
    // inside a closed box
    let cube = r#"{"type": "box", "name": "the crate", "min": [-1, 0.5, 3], "max": [1, 1.5, 5], "material": "white"}"#;
    let (s, w) = load(&scene(CAMERA, &[FLOOR, cube], &[point]));
    assert!(has(&w, "the camera is inside the crate"), "{w:?}");
    render_all(&s, "inside a box");
    // an enclosure whose normals face inward (a furnace) is what it looks like: no inside warning, and the
    // light inside it reaches the camera
    let dome = r#"{"type": "sphere", "name": "dome", "center": [0, 0, 0], "radius": 20, "flip_normals": true, "material": "white"}"#;
    let (s, w) = load(&scene(CAMERA, &[FLOOR, dome], &[point]));
    assert!(w.is_empty(), "{w:?}");
    assert!(render_all(&s, "inside a dome").iter().all(|&m| m > 0.0));
    // outside the ball: no warning
    let far = r#"{"type": "sphere", "name": "the ball", "center": [0, 0.5, 0], "radius": 0.5, "material": "white"}"#;
    let (_, w) = load(&scene(CAMERA, &[FLOOR, far], &[point]));
    assert!(w.is_empty(), "{w:?}");
}

/// A closed box around a light: two quads would leave gaps, so an (outward-facing) box of six faces.
fn crate_around(material: &str) -> String {
    format!(
        r#"{{"type": "box", "name": "crate", "min": [-0.6, 0.4, -0.6], "max": [0.6, 1.6, 0.6], "material": "{material}"}}"#
    )
}

#[test]
fn lights_hidden_behind_geometry_are_reported() {
    let bulb = r#"{"type": "sphere", "name": "bulb", "center": [0, 1, 0], "radius": 0.1, "material": "white", "emission": [50, 50, 50]}"#;
    let point = r#"{"type": "point", "position": [0, 1, 0], "intensity": [5, 5, 5]}"#;
    // an area light and a point light, each shut in an opaque crate: nothing reaches the camera
    for (shapes, lights, what) in [
        (
            vec![FLOOR.to_string(), crate_around("white"), bulb.to_string()],
            vec![],
            "an area light in a crate",
        ),
        (
            vec![FLOOR.to_string(), crate_around("white")],
            vec![point],
            "a point light in a crate",
        ),
    ] {
        let shapes: Vec<&str> = shapes.iter().map(|s| s.as_str()).collect();
        let (s, w) = load(&scene(CAMERA, &shapes, &lights));
        assert!(has(&w, NO_LIGHT_REACHES), "{what}: {w:?}");
        assert!(has(&w, "hidden behind geometry"), "{what}: {w:?}");
        assert_eq!(w.len(), 1, "{what}: {w:?}");
        assert_eq!(render_all(&s, what), [0.0; 3], "{what}");
    }
    // the same point light in a glass crate: it reaches the floor, and the camera, only through the glass
    // (shadow rays stop at glass, so next-event estimation sees nothing: a caustic-only scene). The probe's
    // light-tracing strategies find it: no warning. Light tracing and BDPT render it; the path tracer
    // cannot sample a point light through glass and stays black, but finite.
    let (s, w) = load(&scene(CAMERA, &[FLOOR, &crate_around("glass")], &[point]));
    assert!(w.is_empty(), "caustic only: {w:?}");
    let [path, light, bdpt] = render_all(&s, "a point light in a glass crate");
    assert_eq!(path, 0.0);
    assert!(light > 0.0 && bdpt > 0.0, "light {light}, bdpt {bdpt}");
}

#[test]
fn the_bundled_scenes_raise_no_warnings() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
    let mut n = 0;
    for e in std::fs::read_dir(&dir).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_some_and(|x| x == "json") {
            let (_, w) = veach::scene_file::load(&p).unwrap_or_else(|e| panic!("{e}"));
            assert!(w.is_empty(), "{}: {w:?}", p.display());
            n += 1;
        }
    }
    assert!(n >= 7, "{n} scenes");
}
