//! `Scene::flat_frames`: the shading frames of triangles without vertex normals, made once at build, must
//! be what `Scene::interaction` computes at the hit (bit for bit, so images do not change), must follow a
//! quad's edges as derived by hand, and must not be used for a mesh whose normals changed after the build.
//! (Also here: a sphere's surface coordinates reach a textured material, which `Scene::interaction` computes
//! only where the material reads them.)
//!
//! Checked by breaking the cache on purpose: reading the frames of the next mesh fails
//! `cached_frames_equal_the_frames_computed_at_the_hit`, and building them from the geometric normal with
//! `Frame::from_normal` alone (no tangent) fails it and `a_quad_frame_follows_its_edges`.
use glam::{Vec2, Vec3};
use veach::camera::Camera;
use veach::geometry::{Mesh, SurfaceInteraction};
use veach::material::Material;
use veach::math::Ray;
use veach::sampling::Sampler;
use veach::scene::{Scene, SceneBuilder};

fn camera() -> Camera {
    Camera::new(
        Vec3::new(0.0, 5.0, 0.0),
        Vec3::ZERO,
        Vec3::Z,
        60.0,
        8,
        8,
        0.0,
        1.0,
    )
    .unwrap()
}

/// Every field of two interactions, compared bit for bit.
fn same(a: &SurfaceInteraction, b: &SurfaceInteraction) -> bool {
    let v = |x: Vec3| x.to_array().map(f32::to_bits);
    v(a.p) == v(b.p)
        && v(a.ng) == v(b.ng)
        && v(a.shading.s) == v(b.shading.s)
        && v(a.shading.t) == v(b.shading.t)
        && v(a.shading.n) == v(b.shading.n)
        && a.uv.to_array().map(f32::to_bits) == b.uv.to_array().map(f32::to_bits)
        && a.shape == b.shape
        && a.light == b.light
        && a.t.to_bits() == b.t.to_bits()
}

/// Random rays from inside the scene's bounds in random directions.
fn rays(scene: &Scene, n: u64) -> impl Iterator<Item = Ray> + '_ {
    let b = scene.bounds();
    (0..n).map(move |k| {
        let mut s = Sampler::new(5, k, 0, 0);
        let o = b.min + (b.max - b.min) * Vec3::new(s.next_1d(), s.next_1d(), s.next_1d());
        let d = veach::sampling::warp::square_to_uniform_sphere(s.next_2d());
        Ray::new(o, d, f32::INFINITY)
    })
}

#[test]
fn cached_frames_equal_the_frames_computed_at_the_hit() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
    let mut flat_hits = 0;
    for name in [
        "cornell-caustic",
        "cornell-box",
        "veach-bidir",
        "veach-mis",
        "example",
    ] {
        let (mut scene, _) = veach::scene_file::load(&dir.join(format!("{name}.json"))).unwrap();
        assert!(
            scene.flat_frames.iter().any(|f| !f.is_empty()),
            "{name}: no flat mesh"
        );
        let cached: Vec<Option<SurfaceInteraction>> =
            rays(&scene, 4000).map(|r| scene.intersect(&r)).collect();
        for si in cached.iter().flatten() {
            let mesh = scene
                .mesh_shape
                .iter()
                .position(|&s| s == si.shape)
                .map(|m| &scene.meshes[m]);
            if mesh.is_some_and(|m| m.normals.is_none()) {
                flat_hits += 1;
            }
        }
        // without the cache every frame is computed at the hit
        scene.flat_frames.clear();
        for (k, (r, c)) in rays(&scene, 4000).zip(&cached).enumerate() {
            let computed = scene.intersect(&r);
            match (c, &computed) {
                (Some(a), Some(b)) => assert!(same(a, b), "{name}, ray {k}: {a:?} vs {b:?}"),
                (None, None) => {}
                _ => panic!(
                    "{name}, ray {k}: hit {} vs {}",
                    c.is_some(),
                    computed.is_some()
                ),
            }
        }
    }
    assert!(flat_hits > 1000, "only {flat_hits} hits on flat meshes");
}

#[test]
fn a_quad_frame_follows_its_edges() {
    // corner 0, edges u = (1, 0, −1) and v = (−1, 0, −1) (perpendicular): triangles (0, u, u+v) and
    // (0, u+v, v) wind to the normal u × v = (0, 2, 0); the quad's uvs put u along the first edge, so
    // ∂p/∂u = u and the frame is s = u / |u| = (1, 0, −1)/√2, n = y, t = n × s = (−1, 0, −1)/√2 (a frame
    // built from the normal alone would have s = x)
    let mut b = SceneBuilder::new();
    let m = b.material(Material::diffuse("white", Vec3::splat(0.5)));
    let (u, v) = (Vec3::new(1.0, 0.0, -1.0), Vec3::new(-1.0, 0.0, -1.0));
    let quad = Mesh::quad(Vec3::ZERO, u, v);
    assert!(quad.normals.is_none() && quad.uvs.is_some());
    b.mesh("quad", quad, m, None);
    b.camera(camera());
    let scene = b.build().unwrap();
    assert_eq!(scene.flat_frames[0].len(), 2);
    let r = std::f32::consts::FRAC_1_SQRT_2;
    // the point a·u + b·v with uv (a, b), one in each triangle
    for (a, b) in [(0.75f32, 0.25f32), (0.25, 0.75)] {
        let p = a * u + b * v;
        let ray = Ray::new(p + 5.0 * Vec3::Y, -Vec3::Y, f32::INFINITY);
        let si = scene.intersect(&ray).expect("a hit");
        assert!((si.p - p).length() < 1e-5, "{}", si.p);
        assert!((si.ng - Vec3::Y).length() < 1e-6, "{}", si.ng);
        assert!((si.shading.n - Vec3::Y).length() < 1e-6);
        assert!(
            (si.shading.s - Vec3::new(r, 0.0, -r)).length() < 1e-6,
            "{}",
            si.shading.s
        );
        assert!(
            (si.shading.t - Vec3::new(-r, 0.0, -r)).length() < 1e-6,
            "{}",
            si.shading.t
        );
        assert!((si.uv - Vec2::new(a, b)).length() < 1e-5, "{}", si.uv);
    }
}

#[test]
fn normals_changed_after_the_build_are_not_shaded_flat() {
    // a smooth sphere mesh gets no cached frames; with its normals dropped afterwards it is shaded flat,
    // from the winding (the normal of each triangle's own vertices)
    let mut b = SceneBuilder::new();
    let m = b.material(Material::diffuse("white", Vec3::splat(0.5)));
    b.mesh("ball", Mesh::uv_sphere(Vec3::ZERO, 1.0, 6, 8), m, None);
    b.camera(camera());
    let mut scene = b.build().unwrap();
    assert!(scene.flat_frames[0].is_empty());
    let ray = Ray::new(Vec3::new(0.1, 5.0, 0.2), -Vec3::Y, f32::INFINITY);
    let smooth = scene.intersect(&ray).unwrap();
    scene.meshes[0].normals = None;
    let flat = scene.intersect(&ray).unwrap();
    // the facet hit: the triangle whose plane holds the hit point, found independently
    let mesh = &scene.meshes[0];
    let facet = (0..mesh.indices.len())
        .map(|t| mesh.triangle(t))
        .find(|[a, b, c]| {
            let n = (*b - *a).cross(*c - *a).normalize();
            (flat.p - *a).dot(n).abs() < 1e-5 && n.dot(Vec3::Y) > 0.0
        })
        .expect("the facet under the ray");
    let n = (facet[1] - facet[0]).cross(facet[2] - facet[0]).normalize();
    assert!(
        (flat.shading.n - n).length() < 1e-6,
        "{} vs {n}",
        flat.shading.n
    );
    assert!((flat.ng - n).length() < 1e-6);
    // the interpolated normal differs from the facet's, so the smooth frame was not reused
    assert!((smooth.shading.n - n).length() > 1e-3);
}

/// A sphere's surface coordinates reach a material that reads them: `Scene::interaction` computes them only
/// for materials with an image texture (`Material::reads_uv`), so a textured sphere must get exactly
/// `Sphere::uv` at the hit, and its BSDF the texture there; an untextured one gets zero (documented on
/// `SurfaceInteraction::uv`). Fails if the sphere's uv is skipped for textured materials too.
#[test]
fn a_textured_sphere_gets_its_surface_coordinates() {
    let text = r#"{
 "camera": {"position": [0, 0, 4], "look_at": [0, 0, 0], "fov": 40, "resolution": [16, 16]},
 "materials": {"checker": {"type": "diffuse", "albedo": {"texture": "textures/checker.png"}},
               "plain": {"type": "diffuse", "albedo": [0.5, 0.5, 0.5]}},
 "shapes": [
  {"type": "sphere", "center": [-0.6, 0, 0], "radius": 0.5, "material": "checker"},
  {"type": "sphere", "center": [0.6, 0, 0], "radius": 0.5, "material": "plain"}
 ]
}"#;
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/uv-test.json");
    let (scene, _) = veach::scene_file::load_json_str(text, &path).unwrap();
    let mut sampler = Sampler::new(7, 0, 0, 0);
    let (mut textured, mut plain) = (Vec::new(), 0);
    for _ in 0..2000 {
        let raster = Vec2::new(16.0, 16.0) * sampler.next_2d();
        let ray = scene.camera.generate_ray(raster, Vec2::splat(0.5));
        let Some(si) = scene.intersect(&ray) else {
            continue;
        };
        // the left sphere is the textured one (the spheres are 0.2 apart, so x tells them apart)
        if si.p.x < 0.0 {
            let uv = scene.spheres[0].uv(si.p);
            assert_eq!(si.uv, uv, "at {}", si.p);
            textured.push(uv);
        } else {
            assert_eq!(si.uv, Vec2::ZERO, "at {}", si.p);
            plain += 1;
        }
    }
    assert!(
        textured.len() > 100 && plain > 100,
        "{} textured, {plain} plain hits",
        textured.len()
    );
    // the coordinates vary over the sphere (not a constant the material would read everywhere)
    let spread = textured
        .iter()
        .fold((Vec2::splat(1.0), Vec2::ZERO), |(lo, hi), &uv| {
            (lo.min(uv), hi.max(uv))
        });
    assert!(
        spread.1.x - spread.0.x > 0.2 && spread.1.y - spread.0.y > 0.2,
        "{spread:?}"
    );
}
