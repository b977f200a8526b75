mod common;
use veach::integrators::IntegratorKind;

#[test]
fn furnace_renders_with_every_integrator() {
    let scene = common::scenes::furnace(0.5, 1.0, 8);
    for kind in [
        IntegratorKind::Path,
        IntegratorKind::Light,
        IntegratorKind::Bdpt,
    ] {
        let img = veach::render::render_image(&scene, &common::settings(kind, 64, 40, 1)).unwrap();
        let m = common::image_mean(&img);
        assert!((m.x - 2.0).abs() < 0.1, "{kind:?}: {m}");
    }
}
