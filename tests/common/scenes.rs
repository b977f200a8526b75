//! Tiny scenes for tests, built in code.
use glam::Vec3;
use veach::camera::Camera;
use veach::geometry::{Mesh, Sphere};
use veach::light::AreaEmission;
use veach::material::Material;
use veach::scene::{Scene, SceneBuilder};

pub fn emission(r: f32) -> Option<AreaEmission> {
    Some(AreaEmission {
        radiance: Vec3::splat(r),
        two_sided: false,
    })
}

/// White furnace: a pinhole camera at the centre of a closed analytic sphere (normals inward) of albedo `rho`
/// that emits `le` everywhere inward. Every pixel sees L = le · Σ_{k<D} ρ^k (→ le / (1 − ρ)).
pub fn furnace(rho: f32, le: f32, res: u32) -> Scene {
    let mut b = SceneBuilder::new();
    let m = b.material(Material::diffuse("grey", Vec3::splat(rho)));
    b.sphere(
        "enclosure",
        Sphere {
            center: Vec3::new(0.3, -0.2, 0.1),
            radius: 2.0,
            flip: true,
        },
        m,
        emission(le),
    );
    furnace_camera(b, res)
}

/// The furnaces' pinhole camera at the origin (inside the enclosure, off its centre), looking down −z.
fn furnace_camera(mut b: SceneBuilder, res: u32) -> Scene {
    b.camera(
        Camera::new(
            Vec3::ZERO,
            Vec3::new(0.0, 0.0, -1.0),
            Vec3::Y,
            60.0,
            res,
            res,
            0.0,
            1.0,
        )
        .unwrap(),
    );
    b.build().unwrap()
}

/// The same furnace made of a triangle mesh (smooth normals), to exercise mesh lights and shading normals.
pub fn furnace_mesh(rho: f32, le: f32, res: u32) -> Scene {
    let mut b = SceneBuilder::new();
    let m = b.material(Material::diffuse("grey", Vec3::splat(rho)));
    let mut mesh = Mesh::uv_sphere(Vec3::new(0.3, -0.2, 0.1), 2.0, 24, 48);
    // inward-facing: reverse winding and normals
    for t in &mut mesh.indices {
        t.swap(1, 2);
    }
    for n in mesh.normals.as_mut().unwrap() {
        *n = -*n;
    }
    b.mesh("enclosure", mesh, m, emission(le));
    furnace_camera(b, res)
}

/// A diffuse plane z = 0 of albedo `rho` (a large quad) under a point light of intensity `intensity` at
/// height `h`, seen by a camera looking straight down from height `cam_h`.
pub fn point_over_plane(rho: f32, intensity: f32, h: f32, cam_h: f32, res: u32, fov: f32) -> Scene {
    let mut b = SceneBuilder::new();
    let m = b.material(Material::diffuse("plane", Vec3::splat(rho)));
    b.mesh(
        "plane",
        Mesh::quad(
            Vec3::new(-50.0, -50.0, 0.0),
            Vec3::new(100.0, 0.0, 0.0),
            Vec3::new(0.0, 100.0, 0.0),
        ),
        m,
        None,
    );
    b.point_light(Vec3::new(0.0, 0.0, h), Vec3::splat(intensity));
    b.camera(
        Camera::new(
            Vec3::new(0.0, 0.0, cam_h),
            Vec3::ZERO,
            Vec3::Y,
            fov,
            res,
            res,
            0.0,
            1.0,
        )
        .unwrap(),
    );
    b.build().unwrap()
}

/// A small diffuse Cornell box [-1, 1]³ (open toward +z) with a square ceiling light, two boxes, a pinhole
/// camera in front. `smooth_sphere` adds a coarse sphere mesh with interpolated normals; `point` adds a
/// point light.
pub fn small_cornell(res: u32, smooth_sphere: bool, point: bool) -> Scene {
    let mut b = SceneBuilder::new();
    let white = b.material(Material::diffuse("white", Vec3::splat(0.7)));
    let red = b.material(Material::diffuse("red", Vec3::new(0.65, 0.1, 0.08)));
    let green = b.material(Material::diffuse("green", Vec3::new(0.12, 0.55, 0.1)));
    let q = |c: [f32; 3], u: [f32; 3], v: [f32; 3]| {
        Mesh::quad(Vec3::from(c), Vec3::from(u), Vec3::from(v))
    };
    // normals point into the box
    b.mesh(
        "floor",
        q([-1.0, -1.0, 1.0], [2.0, 0.0, 0.0], [0.0, 0.0, -2.0]),
        white,
        None,
    );
    b.mesh(
        "ceiling",
        q([-1.0, 1.0, -1.0], [2.0, 0.0, 0.0], [0.0, 0.0, 2.0]),
        white,
        None,
    );
    b.mesh(
        "back",
        q([-1.0, -1.0, -1.0], [2.0, 0.0, 0.0], [0.0, 2.0, 0.0]),
        white,
        None,
    );
    b.mesh(
        "left",
        q([-1.0, -1.0, 1.0], [0.0, 0.0, -2.0], [0.0, 2.0, 0.0]),
        red,
        None,
    );
    b.mesh(
        "right",
        q([1.0, -1.0, -1.0], [0.0, 0.0, 2.0], [0.0, 2.0, 0.0]),
        green,
        None,
    );
    let mut cube = Mesh::cube();
    cube.transform(
        &veach::math::Transform::new(
            glam::Mat4::from_translation(Vec3::new(0.35, -0.7, 0.2))
                * glam::Mat4::from_rotation_y(0.3)
                * glam::Mat4::from_scale(Vec3::splat(0.3)),
        )
        .unwrap(),
    );
    b.mesh("short box", cube, white, None);
    if smooth_sphere {
        b.mesh(
            "smooth sphere",
            Mesh::uv_sphere(Vec3::new(-0.4, -0.55, -0.3), 0.45, 6, 10),
            white,
            None,
        );
    }
    // light facing down, slightly below the ceiling
    b.mesh(
        "light",
        q([-0.3, 0.99, -0.3], [0.6, 0.0, 0.0], [0.0, 0.0, 0.6]),
        white,
        emission(8.0),
    );
    if point {
        b.point_light(Vec3::new(0.5, 0.6, 0.4), Vec3::splat(1.5));
    }
    b.camera(box_camera(res));
    b.build().unwrap()
}

/// Gives the shape named `shape` a material of its own, after the scene is built (materials enter only at
/// shading time, so geometry, lights and the BVH are unaffected). Lets a test run one scene with several
/// materials on one object, e.g. `set_material(&mut s, "smooth sphere", m)`. Panics if no shape has that name.
/// The pinhole camera of the test boxes: 3.6 in front of the origin, looking at it, 40° vertical field.
fn box_camera(res: u32) -> Camera {
    Camera::new(
        Vec3::new(0.0, 0.0, 3.6),
        Vec3::ZERO,
        Vec3::Y,
        40.0,
        res,
        res,
        0.0,
        1.0,
    )
    .unwrap()
}

pub fn set_material(scene: &mut Scene, shape: &str, m: Material) {
    let id = scene.materials.len() as u32;
    scene.materials.push(m);
    let s = scene
        .shapes
        .iter_mut()
        .find(|s| s.name == shape)
        .unwrap_or_else(|| panic!("no shape named {shape:?}"));
    s.material = id;
    scene.refresh_specular_spheres();
}

/// A small procedural lat-long sky (Mitsuba's envmap layout: row 0 is the top, +y): a smooth, strictly
/// positive gradient (bluer and brighter toward the zenith, varying with azimuth) with a bright 2 × 2-texel
/// "sun" about 200 times the sky, so importance sampling by luminance matters. `width` ≥ 8, `height` ≥ 4.
pub fn procedural_sky(width: u32, height: u32) -> veach::texture::Image {
    let mut pixels = Vec::with_capacity((width * height) as usize);
    for y in 0..height {
        let v = (y as f32 + 0.5) / height as f32;
        for x in 0..width {
            let u = (x as f32 + 0.5) / width as f32;
            let phi = 2.0 * std::f32::consts::PI * u;
            let up = 1.0 - v; // 1 at the zenith, 0 at the nadir
            let base = 0.15 + 0.6 * up * up + 0.1 * (phi.cos() * 0.5 + 0.5);
            pixels.push(Vec3::new(0.8 * base, 0.9 * base, 0.6 + base) * 0.5);
        }
    }
    // the sun: texels (3w/5 .. 3w/5 + 2, h/4 .. h/4 + 2), about 40° above the horizon for h = 16
    let (sx, sy) = (3 * width / 5, height / 4);
    for y in sy..sy + 2 {
        for x in sx..sx + 2 {
            pixels[(y * width + x) as usize] = Vec3::new(60.0, 50.0, 35.0);
        }
    }
    veach::texture::Image {
        width,
        height,
        pixels,
    }
}

/// A diffuse ground quad y = 0 (normal +y) of albedo `rho` and half-size `half`, and optionally a diffuse
/// sphere of albedo `rho` (centre `sphere.0`, radius `sphere.1`), seen by a pinhole camera straight down
/// from (0, `cam_h`, 0) with vertical field of view `fov` (image up = −z). No lights: the caller adds them
/// (environment, directional, …) and builds. Nothing above the ground but the optional sphere, so a point
/// of the ground sees the whole upper hemisphere of whatever lights it from infinity.
pub fn ground_and_sphere(
    rho: f32,
    half: f32,
    sphere: Option<(Vec3, f32)>,
    cam_h: f32,
    fov: f32,
    res: u32,
) -> SceneBuilder {
    let mut b = SceneBuilder::new();
    let m = b.material(Material::diffuse("diffuse", Vec3::splat(rho)));
    if half > 0.0 {
        b.mesh(
            "ground",
            Mesh::quad(
                Vec3::new(-half, 0.0, half),
                Vec3::new(2.0 * half, 0.0, 0.0),
                Vec3::new(0.0, 0.0, -2.0 * half),
            ),
            m,
            None,
        );
    }
    if let Some((center, radius)) = sphere {
        b.sphere(
            "sphere",
            Sphere {
                center,
                radius,
                flip: false,
            },
            m,
            None,
        );
    }
    b.camera(
        Camera::new(
            Vec3::new(0.0, cam_h, 0.0),
            Vec3::ZERO,
            Vec3::new(0.0, 0.0, -1.0),
            fov,
            res,
            res,
            0.0,
            1.0,
        )
        .unwrap(),
    );
    b
}

/// An open box [-1, 1]³ without its front wall (+z): white floor, ceiling and back wall, a red left and a
/// green right wall (diffuse, normals into the box), a square light of half-size `light_half` just below
/// the ceiling facing down with radiance `le`, and a pinhole camera at (0, 0, 3.6) looking at the centre
/// (vertical field of view 40°, `res` × `res`). Returns the builder, for tests to add objects.
pub fn open_box(res: u32, light_half: f32, le: f32) -> SceneBuilder {
    let mut b = SceneBuilder::new();
    let white = b.material(Material::diffuse("white", Vec3::splat(0.7)));
    let red = b.material(Material::diffuse("red", Vec3::new(0.65, 0.1, 0.08)));
    let green = b.material(Material::diffuse("green", Vec3::new(0.12, 0.55, 0.1)));
    let walls = [
        (
            "floor",
            [-1.0, -1.0, 1.0],
            [2.0, 0.0, 0.0],
            [0.0, 0.0, -2.0],
            white,
        ),
        (
            "ceiling",
            [-1.0, 1.0, -1.0],
            [2.0, 0.0, 0.0],
            [0.0, 0.0, 2.0],
            white,
        ),
        (
            "back",
            [-1.0, -1.0, -1.0],
            [2.0, 0.0, 0.0],
            [0.0, 2.0, 0.0],
            white,
        ),
        (
            "left",
            [-1.0, -1.0, 1.0],
            [0.0, 0.0, -2.0],
            [0.0, 2.0, 0.0],
            red,
        ),
        (
            "right",
            [1.0, -1.0, -1.0],
            [0.0, 0.0, 2.0],
            [0.0, 2.0, 0.0],
            green,
        ),
    ];
    for (name, c, u, v, m) in walls {
        b.mesh(
            name,
            Mesh::quad(Vec3::from(c), Vec3::from(u), Vec3::from(v)),
            m,
            None,
        );
    }
    let l = light_half;
    b.mesh(
        "light",
        Mesh::quad(
            Vec3::new(-l, 0.99, -l),
            Vec3::new(2.0 * l, 0.0, 0.0),
            Vec3::new(0.0, 0.0, 2.0 * l),
        ),
        white,
        emission(le),
    );
    b.camera(box_camera(res));
    b
}

/// A flat square grid of `n` × `n` quads at height `y` (half-size `half`, geometric normal +y) whose vertex
/// normals are tilted away from +y by a smooth deterministic pattern of strength `tilt` (0: flat): shading
/// normals that disagree with the geometry everywhere, as a bump-mapped floor does.
pub fn bumpy_grid(y: f32, half: f32, n: u32, tilt: f32) -> Mesh {
    let mut m = Mesh {
        normals: Some(Vec::new()),
        ..Default::default()
    };
    for j in 0..=n {
        for i in 0..=n {
            let x = -half + 2.0 * half * i as f32 / n as f32;
            let z = -half + 2.0 * half * j as f32 / n as f32;
            m.positions.push(Vec3::new(x, y, z));
            let t = Vec3::new((2.3 * x + 1.1 * z).sin(), 0.0, (1.7 * x - 2.9 * z).cos());
            m.normals
                .as_mut()
                .unwrap()
                .push((Vec3::Y + tilt * t).normalize());
        }
    }
    let row = n + 1;
    for j in 0..n {
        for i in 0..n {
            let a = j * row + i;
            // (a, a + row, a + 1) winds counter-clockwise seen from +y
            m.indices.push([a, a + row, a + 1]);
            m.indices.push([a + 1, a + row, a + row + 1]);
        }
    }
    m
}

/// `scene`'s camera replaced by a 4 × 4 pinhole at the same place with a 120° field of view: every pixel is
/// still tested, and light tracing lands ~3× more of its connections on the film than at 60°.
pub fn small_wide(mut scene: Scene) -> Scene {
    let c = &scene.camera;
    scene.camera = Camera::new(
        c.position,
        c.position + c.frame.n,
        c.frame.t,
        120.0,
        4,
        4,
        0.0,
        1.0,
    )
    .expect("camera");
    scene
}
