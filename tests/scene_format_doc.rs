//! docs/scene-format.md stays true: its complete example is scenes/example.json, which loads with the
//! values the document describes and renders.
use std::path::Path;
use veach::integrators::IntegratorKind;
use veach::render::{render_image, RenderSettings};

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn the_documented_example_is_the_example_scene_and_it_loads() {
    let doc = std::fs::read_to_string(root().join("docs/scene-format.md")).unwrap();
    let start = doc.find("```json\n").expect("a json block") + "```json\n".len();
    let len = doc[start..].find("```").expect("end of the json block");
    let block = &doc[start..start + len];
    let file = std::fs::read_to_string(root().join("scenes/example.json")).unwrap();
    assert_eq!(
        block.trim(),
        file.trim(),
        "docs/scene-format.md and scenes/example.json differ"
    );

    let (scene, warnings) = veach::scene_file::load(&root().join("scenes/example.json")).unwrap();
    assert!(warnings.is_empty(), "{warnings:?}");
    assert_eq!((scene.camera.width, scene.camera.height), (320, 240));
    assert!(!scene.camera.is_pinhole());
    assert_eq!(scene.defaults.integrator, "bdpt");
    assert_eq!(
        (
            scene.defaults.spp,
            scene.defaults.max_depth,
            scene.defaults.seed
        ),
        (32, 8, 7)
    );
    assert_eq!(scene.materials.len(), 10);
    assert_eq!(scene.shapes.len(), 11);
    assert_eq!(scene.spheres.len(), 4);
    assert!((scene.spheres[0].radius - 0.6).abs() < 1e-6);
    // floor 2 + wall 2 + box 12 + mirror 2 + lamp 2 + panel 2 + pane 2
    assert_eq!(scene.triangle_count(), 24);
    // the lamp (an OBJ rectangle) and the panel (a quad) are one rectangle light each, sampled by solid
    // angle; then point, spot, directional, environment
    assert_eq!(scene.lights.len(), 6);
    assert_eq!(
        scene
            .lights
            .iter()
            .filter(|l| matches!(l, veach::light::Light::Rectangle(_)))
            .count(),
        2
    );

    let mut scene = scene;
    scene.camera = scene.camera.with_resolution(16, 12).unwrap();
    let mut settings = RenderSettings {
        spp: 2,
        threads: 1,
        ..Default::default()
    };
    settings.integrator.kind = IntegratorKind::Bdpt;
    let img = render_image(&scene, &settings).unwrap();
    assert!(img.iter().all(|p| p.is_finite()));
    assert!(img.iter().map(|p| p.x + p.y + p.z).sum::<f32>() > 0.0);
}
