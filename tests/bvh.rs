//! The acceleration structure against brute force: `Accel::closest_hit` and `Accel::any_hit` must give what
//! testing every primitive gives, with the same intersection routines (`intersect_triangle`,
//! `Sphere::intersect`), for random rays (uniform, aimed at primitives from outside and inside, axis-aligned
//! and nearly so, spawned off surfaces, with finite t_max below, at and beyond the closest hit) on random
//! triangle soups, meshes, spheres (below and above the 8 spheres where a BVH replaces the linear loop) and
//! mixtures, near and far from the origin; and on surfaces closer together than obvhs's traversal epsilon,
//! and for directions with negative zeros (two bugs these tests found). The distance must be bitwise equal
//! (the routines are the same), the primitive one of those at that distance. Every check runs on every
//! traversal kernel this CPU has (`Kernel::available`: the SSE2 baseline, and AVX2 where present).

use glam::{Mat4, Vec2, Vec3};
use veach::geometry::{
    intersect_triangle, Accel, Hit, Kernel, Mesh, PrimitiveRef, Sphere, TriangleData,
};
use veach::math::{offset_ray_origin, Ray, Transform};
use veach::sampling::Sampler;

struct Scene {
    meshes: Vec<Mesh>,
    spheres: Vec<Sphere>,
}

/// One primitive hit by a ray: t, the primitive, barycentrics (b1, b2) for triangles, and whether the ray
/// lies in a face plane of the primitive's bounding box with a zero direction component along that axis.
/// obvhs replaces the infinite inverse of a zero component by 2²³, which turns "in the face plane" into
/// "leaves the box at t = 0", so it may skip such a primitive; at the same time the (watertight) triangle test
/// lets a ray exactly along a shared edge hit one triangle, the other, or both, by rounding (never neither). On the coarse float grid
/// far from the origin an axis-aligned ray meets a coordinate of a mesh edge often enough to matter (edges of
/// rings of a UV sphere have one coordinate constant); in rendering it has probability zero.
#[derive(Clone, Copy, Debug)]
struct BruteHit {
    t: f32,
    prim: PrimitiveRef,
    b1: f32,
    b2: f32,
    in_face_plane: bool,
}

fn in_face_plane(ray: &Ray, lo: Vec3, hi: Vec3) -> bool {
    (0..3).any(|a| ray.d[a] == 0.0 && (ray.o[a] == lo[a] || ray.o[a] == hi[a]))
}

/// Every primitive hit on (0, t_max).
fn brute_hits(s: &Scene, ray: &Ray) -> Vec<BruteHit> {
    let mut hits = Vec::new();
    for (mi, m) in s.meshes.iter().enumerate() {
        for ti in 0..m.indices.len() {
            let [a, b, c] = m.triangle(ti);
            let tri = TriangleData {
                v0: a,
                v1: b,
                v2: c,
            };
            if let Some((t, b1, b2)) = intersect_triangle(&tri, ray.o, ray.d, ray.t_max) {
                hits.push(BruteHit {
                    t,
                    prim: PrimitiveRef::Triangle {
                        mesh: mi as u32,
                        tri: ti as u32,
                    },
                    b1,
                    b2,
                    in_face_plane: in_face_plane(ray, a.min(b).min(c), a.max(b).max(c)),
                });
            }
        }
    }
    for (i, sp) in s.spheres.iter().enumerate() {
        if let Some(t) = sp.intersect(ray.o, ray.d, ray.t_max) {
            let r = Vec3::splat(sp.radius);
            hits.push(BruteHit {
                t,
                prim: PrimitiveRef::Sphere(i as u32),
                b1: 0.0,
                b2: 0.0,
                in_face_plane: in_face_plane(ray, sp.center - r, sp.center + r),
            });
        }
    }
    hits
}

fn closest(hits: &[BruteHit]) -> Option<f32> {
    hits.iter().map(|h| h.t).min_by(|a, b| a.total_cmp(b))
}

/// The structure over `s` once per kernel this CPU can run.
fn accels(s: &Scene) -> Vec<Accel> {
    let kernels = Kernel::available();
    assert!(kernels.contains(&Kernel::Baseline));
    kernels
        .into_iter()
        .map(|k| Accel::with_kernel(&s.meshes, &s.spheres, k))
        .collect()
}

/// [`check_one`] for every structure of `accels` (one per kernel); returns whether the ray hit.
fn check_ray(s: &Scene, accels: &[Accel], ray: &Ray, what: &str) -> bool {
    let hits = brute_hits(s, ray);
    for accel in accels {
        check_one(
            &hits,
            accel,
            ray,
            &format!("{what} ({:?} kernel)", accel.kernel()),
        );
    }
    !hits.is_empty()
}

/// Compares the accelerated queries with brute force's `hits` for one ray. closest_hit must
/// return a primitive that brute force hits at exactly that t, with no closer hit (ties on exactly equal t
/// may name any primitive there); only hits in a face plane of their box (see [`BruteHit`]) may be skipped.
fn check_one(hits: &[BruteHit], accel: &Accel, ray: &Ray, what: &str) {
    let firm: Vec<BruteHit> = hits.iter().copied().filter(|h| !h.in_face_plane).collect();
    let list = || {
        hits.iter()
            .map(|x| (x.t, x.prim, x.in_face_plane))
            .collect::<Vec<_>>()
    };
    let got: Option<Hit> = accel.closest_hit(ray);
    match got {
        None => assert!(
            firm.is_empty(),
            "{what}: ray {ray:?}: closest_hit None, brute force {:?} (hits {:?})",
            closest(&firm),
            list()
        ),
        Some(h) => {
            let same = hits
                .iter()
                .find(|x| x.prim == h.prim && x.t.to_bits() == h.t.to_bits())
                .unwrap_or_else(|| {
                    panic!(
                        "{what}: ray {ray:?}: closest_hit {:?} at t = {}, which brute force does not hit                          there (hits {:?})",
                        h.prim,
                        h.t,
                        list()
                    )
                });
            if let Some(t) = closest(&firm) {
                assert!(
                    h.t <= t,
                    "{what}: ray {ray:?}: closest_hit at t = {} ({:?}), brute force at t = {t} (hits {:?})",
                    h.t,
                    h.prim,
                    list()
                );
            }
            assert!(
                same.b1 == h.b1 && same.b2 == h.b2,
                "{what}: barycentrics ({}, {}) vs ({}, {})",
                h.b1,
                h.b2,
                same.b1,
                same.b2
            );
        }
    }
    let any = accel.any_hit(ray);
    assert!(
        (any || firm.is_empty()) && (!any || !hits.is_empty()),
        "{what}: ray {ray:?}: any_hit {any} but brute force has hits {:?}",
        list()
    );
}

fn rand_in(r: &mut Sampler, lo: Vec3, hi: Vec3) -> Vec3 {
    lo + (hi - lo) * Vec3::new(r.next_1d(), r.next_1d(), r.next_1d())
}

fn rand_dir(r: &mut Sampler) -> Vec3 {
    veach::sampling::warp::square_to_uniform_sphere(r.next_2d())
}

/// A random point on a random primitive, with the primitive's geometric normal there. Points on triangles
/// keep every barycentric coordinate above 1%: a ray through an edge or a vertex exactly lies in the faces of
/// the bounding boxes there, where obvhs's slab test (unpadded boxes) decides by rounding whether a triangle
/// is tested, so the BVH and brute force may then name neighbours a few ulps apart, or the BVH none at a
/// silhouette vertex: a measure-zero set that this test leaves out.
fn rand_target(s: &Scene, r: &mut Sampler) -> (Vec3, Vec3) {
    let ntri: usize = s.meshes.iter().map(|m| m.indices.len()).sum();
    let total = ntri + s.spheres.len();
    let mut k = ((r.next_1d() * total as f32) as usize).min(total - 1);
    if k >= ntri {
        let sp = &s.spheres[k - ntri];
        let n = rand_dir(r);
        return (sp.center + sp.radius * n, n);
    }
    for m in &s.meshes {
        if k < m.indices.len() {
            let v = m.triangle(k);
            let n = (v[1] - v[0]).cross(v[2] - v[0]).normalize();
            let b = veach::sampling::warp::square_to_uniform_triangle(r.next_2d()) * 0.97
                + Vec2::splat(0.01);
            return ((1.0 - b.x - b.y) * v[0] + b.x * v[1] + b.y * v[2], n);
        }
        k -= m.indices.len();
    }
    unreachable!()
}

const AXES: [Vec3; 6] = [
    Vec3::X,
    Vec3::NEG_X,
    Vec3::Y,
    Vec3::NEG_Y,
    Vec3::Z,
    Vec3::NEG_Z,
];

/// Tests `n` rays of each kind on a scene; asserts a good share of them hit, so the test means something.
fn check_scene(s: &Scene, n: usize, seed: u64, what: &str) {
    let accel = accels(s);
    let ntri: usize = s.meshes.iter().map(|m| m.indices.len()).sum();
    assert_eq!(accel[0].triangle_count(), ntri);
    let b = accel[0].bounds();
    let (c, rad) = b.bounding_sphere();
    let pad = Vec3::splat(0.25 * rad);
    let mut r = Sampler::new(seed, 0, 0, 0);
    let mut hits = [0usize; 5];
    for i in 0..n {
        // 1: uniform origins in and around the bounds, uniform directions
        let o = rand_in(&mut r, b.min - pad, b.max + pad);
        let ray = Ray::new(o, rand_dir(&mut r), f32::INFINITY);
        hits[0] += check_ray(s, &accel, &ray, &format!("{what}, uniform ray {i}")) as usize;
        // 2: aimed at a point of a primitive, from outside or inside
        let (target, _) = rand_target(s, &mut r);
        let o = if i % 2 == 0 {
            c + 1.5 * rad * rand_dir(&mut r)
        } else {
            rand_in(&mut r, b.min, b.max)
        };
        let d = (target - o).normalize_or_zero();
        if d != Vec3::ZERO {
            let ray = Ray::new(o, d, f32::INFINITY);
            hits[1] += check_ray(s, &accel, &ray, &format!("{what}, aimed ray {i}")) as usize;
            // 3: the same ray with finite t_max: below, at, and beyond the closest hit, and random
            let t_hit = closest(&brute_hits(s, &ray));
            let t_max = match (t_hit, i % 4) {
                (Some(t), 0) => t,
                (Some(t), 1) => t * 0.999,
                (Some(t), 2) => t * 1.001 + 1e-3,
                _ => (target - o).length() * (0.5 + r.next_1d()),
            };
            let ray = Ray::new(o, d, t_max);
            hits[2] += check_ray(s, &accel, &ray, &format!("{what}, bounded ray {i}")) as usize;
        }
        // 4: axis-aligned directions (zero components: obvhs replaces their inverse by 2²³) and nearly
        // axis-aligned ones (components below 1.2e-7, which obvhs also replaces by ±1.2e-7)
        let (target, _) = rand_target(s, &mut r);
        let d = if i % 2 == 0 {
            AXES[(i / 2) % 6]
        } else {
            let tiny = 1e-9 * (1.0 + 50.0 * r.next_1d());
            let e = AXES[(i / 2) % 6];
            (e + Vec3::new(e.y.abs(), e.z.abs(), e.x.abs()) * tiny
                - Vec3::new(e.z.abs(), e.x.abs(), e.y.abs()) * (0.7 * tiny))
                .normalize()
        };
        let ray = Ray::new(target - d * (2.0 * rad), d, f32::INFINITY);
        hits[3] += check_ray(s, &accel, &ray, &format!("{what}, axis ray {i}")) as usize;
        // 5: from a point on a surface, offset off it as the renderer spawns secondary rays (a ray from the
        // point itself may "hit" its own surface at t ~ 1e-8, by rounding alone, and whether a box test
        // agrees with such a hit is rounding too)
        let (p, n) = rand_target(s, &mut r);
        let d = rand_dir(&mut r);
        let o = offset_ray_origin(p, if d.dot(n) >= 0.0 { n } else { -n });
        let ray = Ray::new(o, d, f32::INFINITY);
        hits[4] += check_ray(s, &accel, &ray, &format!("{what}, surface ray {i}")) as usize;
    }
    // aimed and axis rays should mostly hit; if not, the generator is broken and the test says little
    assert!(
        hits[1] > n / 2 && hits[3] > n / 2,
        "{what}: too few hits {hits:?} of {n}"
    );
}

/// `n` random triangles in a cube of half-size `extent` around `offset`, of sizes from 0.3 extent down to
/// `decades` decades below, log-uniform; every 7th a sliver.
fn random_soup(r: &mut Sampler, n: usize, extent: f32, decades: f32, offset: Vec3) -> Mesh {
    let mut m = Mesh::default();
    for i in 0..n {
        let c = offset + rand_in(r, Vec3::splat(-extent), Vec3::splat(extent));
        let size = extent * 0.3 * 10f32.powf(-decades * r.next_1d());
        let a = c + size * rand_dir(r);
        let b = c + size * rand_dir(r);
        let cc = if i % 7 == 0 {
            a + (b - a) * 0.5 + size * 1e-3 * rand_dir(r) // nearly degenerate
        } else {
            c + size * rand_dir(r)
        };
        let base = m.positions.len() as u32;
        m.positions.extend([a, b, cc]);
        m.indices.push([base, base + 1, base + 2]);
    }
    m
}

fn random_spheres(r: &mut Sampler, n: usize, extent: f32, offset: Vec3) -> Vec<Sphere> {
    (0..n)
        .map(|i| Sphere {
            center: offset + rand_in(r, Vec3::splat(-extent), Vec3::splat(extent)),
            radius: extent * 0.2 * 10f32.powf(-2.0 * r.next_1d()),
            flip: i % 3 == 0,
        })
        .collect()
}

fn random_meshes(r: &mut Sampler, offset: Vec3) -> Vec<Mesh> {
    let mut out = Vec::new();
    for k in 0..4 {
        let c = offset + rand_in(r, Vec3::splat(-4.0), Vec3::splat(4.0));
        out.push(Mesh::uv_sphere(
            c,
            0.5 + 2.0 * r.next_1d(),
            6 + 8 * k,
            12 + 16 * k,
        ));
        let mut cube = Mesh::cube();
        let xf = Mat4::from_translation(offset + rand_in(r, Vec3::splat(-4.0), Vec3::splat(4.0)))
            * Mat4::from_axis_angle(rand_dir(r), 3.0 * r.next_1d())
            * Mat4::from_scale(Vec3::new(0.3, 1.0, 2.0) * (0.2 + r.next_1d()));
        cube.transform(&Transform::new(xf).unwrap());
        out.push(cube);
        let corner = offset + rand_in(r, Vec3::splat(-4.0), Vec3::splat(4.0));
        out.push(Mesh::quad(corner, 3.0 * rand_dir(r), 2.0 * rand_dir(r)));
    }
    out
}

#[test]
fn triangle_soup_matches_brute_force() {
    let mut r = Sampler::new(1, 0, 0, 0);
    let s = Scene {
        meshes: vec![random_soup(&mut r, 2000, 10.0, 3.0, Vec3::ZERO)],
        spheres: vec![],
    };
    check_scene(&s, 1500, 2, "soup");
}

#[test]
fn meshes_match_brute_force() {
    let mut r = Sampler::new(3, 0, 0, 0);
    let s = Scene {
        meshes: random_meshes(&mut r, Vec3::ZERO),
        spheres: vec![],
    };
    check_scene(&s, 2000, 4, "meshes");
}

#[test]
fn spheres_match_brute_force_with_and_without_their_bvh() {
    // 3 and 7 spheres: the linear loop; 8 (the threshold) and 40: the sphere BVH
    for (k, n) in [3usize, 7, 8, 40].into_iter().enumerate() {
        let mut r = Sampler::new(5, k as u64, 0, 0);
        let s = Scene {
            meshes: vec![],
            spheres: random_spheres(&mut r, n, 5.0, Vec3::ZERO),
        };
        check_scene(&s, 2000, 6 + k as u64, &format!("{n} spheres"));
    }
}

#[test]
fn mixed_scenes_match_brute_force() {
    for (k, n_spheres) in [4usize, 16].into_iter().enumerate() {
        let mut r = Sampler::new(7, k as u64, 0, 0);
        let mut meshes = random_meshes(&mut r, Vec3::ZERO);
        meshes.push(random_soup(&mut r, 500, 5.0, 3.0, Vec3::ZERO));
        let s = Scene {
            meshes,
            spheres: random_spheres(&mut r, n_spheres, 5.0, Vec3::ZERO),
        };
        check_scene(
            &s,
            1500,
            8 + k as u64,
            &format!("mixed, {n_spheres} spheres"),
        );
    }
}

#[test]
fn scenes_far_from_the_origin_match_brute_force() {
    // coordinates around 3e4: a float's spacing there is 0.002-0.004, so box tests and intersections round
    // coarsely; triangles stay above 0.6 (a few hundred ulps), or the points "inside" them that the rays aim
    // at would round onto their edges
    let offset = Vec3::new(3.0e4, -2.0e4, 1.5e4);
    for (k, n_spheres) in [5usize, 12].into_iter().enumerate() {
        let mut r = Sampler::new(9, k as u64, 0, 0);
        let mut meshes = random_meshes(&mut r, offset);
        meshes.push(random_soup(&mut r, 500, 5.0, 0.4, offset));
        let s = Scene {
            meshes,
            spheres: random_spheres(&mut r, n_spheres, 5.0, offset),
        };
        check_scene(
            &s,
            1500,
            10 + k as u64,
            &format!("far, {n_spheres} spheres"),
        );
    }
}

#[test]
fn surfaces_closer_than_obvhs_epsilon_are_found() {
    // Two parallel plates 5e-5 apart (a thin slab, or a millimetre-scale scene): rays between them must see
    // both. obvhs's CWBVH node test clamps the entry distance to 1e-4 and used to skip both plates.
    let plate = |z: f32| {
        Mesh::quad(
            Vec3::new(-1.0, -1.0, z),
            Vec3::new(2.0, 0.0, 0.0),
            Vec3::new(0.0, 2.0, 0.0),
        )
    };
    let s = Scene {
        meshes: vec![plate(0.0), plate(5e-5)],
        spheres: vec![],
    };
    let accel = accels(&s);
    let mut r = Sampler::new(20, 0, 0, 0);
    for i in 0..2000 {
        let o = Vec3::new(
            1.8 * r.next_1d() - 0.9,
            1.8 * r.next_1d() - 0.9,
            5e-5 * (0.05 + 0.9 * r.next_1d()),
        );
        let d = rand_dir(&mut r);
        let ray = Ray::new(o, d, f32::INFINITY);
        let hit = check_ray(&s, &accel, &ray, &format!("thin slab, ray {i}"));
        assert!(
            hit || d.z.abs() < 1e-3,
            "thin slab ray {i} {ray:?} missed both plates"
        );
    }
    // the same geometry scaled to millimetres: a 2 mm cube seen from inside
    let mut cube = Mesh::cube();
    cube.transform(&Transform::new(Mat4::from_scale(Vec3::splat(1e-3))).unwrap());
    let s = Scene {
        meshes: vec![cube],
        spheres: vec![],
    };
    let accel = accels(&s);
    for i in 0..2000 {
        let o = rand_in(&mut r, Vec3::splat(-9e-4), Vec3::splat(9e-4));
        let ray = Ray::new(o, rand_dir(&mut r), f32::INFINITY);
        assert!(
            check_ray(&s, &accel, &ray, &format!("millimetre cube, ray {i}")),
            "a ray from inside a closed cube must hit it"
        );
    }
}

#[test]
fn directions_with_negative_zero_components_are_traced() {
    // -Vec3::Z is (-0, -0, -1): obvhs picks the near box planes by `d < 0` (false for -0) but inverts
    // with signum (-1 for -0), which used to make every box look missed
    let s = Scene {
        meshes: vec![Mesh::quad(
            Vec3::new(-1.0, -1.0, 0.0),
            Vec3::new(2.0, 0.0, 0.0),
            Vec3::new(0.0, 2.0, 0.0),
        )],
        spheres: vec![],
    };
    let accel = accels(&s);
    for d in [
        -Vec3::Z,
        Vec3::new(-0.0, 0.6, -0.8),
        Vec3::new(0.6, -0.0, -0.8),
    ] {
        let ray = Ray::new(Vec3::new(0.1, 0.2, 1.0), d, f32::INFINITY);
        assert!(
            check_ray(&s, &accel, &ray, &format!("direction {d}")),
            "the ray along {d} must hit the plate"
        );
    }
}

#[test]
fn the_fastest_available_kernel_is_chosen() {
    // Accel::new takes Kernel::best: AVX2 where the CPU has it (unless VEACH_BVH_KERNEL=baseline)
    let s = Scene {
        meshes: vec![Mesh::cube()],
        spheres: vec![],
    };
    let forced = std::env::var_os("VEACH_BVH_KERNEL").is_some_and(|v| v == "baseline");
    let expected = if Kernel::Avx2.is_available() && !forced {
        Kernel::Avx2
    } else {
        Kernel::Baseline
    };
    assert_eq!(Accel::new(&s.meshes, &s.spheres).kernel(), expected);
    #[cfg(target_arch = "x86_64")]
    assert_eq!(
        Kernel::Avx2.is_available(),
        is_x86_feature_detected!("avx2")
            && is_x86_feature_detected!("fma")
            && is_x86_feature_detected!("bmi2")
            && is_x86_feature_detected!("lzcnt")
    );
}

/// Rays that must all hit `s`: counts, per query, those that miss (brute force over `intersect_triangle`,
/// and `closest_hit` / `any_hit` on every kernel), and asserts none do.
fn assert_all_hit(s: &Scene, rays: &[Ray], what: &str) {
    let accels = accels(s);
    let brute = rays.iter().filter(|r| brute_hits(s, r).is_empty()).count();
    let mut report = vec![format!("intersect_triangle: {brute}")];
    let mut total = brute;
    for a in &accels {
        let closest = rays.iter().filter(|r| a.closest_hit(r).is_none()).count();
        let any = rays.iter().filter(|r| !a.any_hit(r)).count();
        report.push(format!(
            "{:?} closest_hit: {closest}, any_hit: {any}",
            a.kernel()
        ));
        total += closest + any;
    }
    assert!(
        total == 0,
        "{what}: of {} rays, misses by {}",
        rays.len(),
        report.join(", ")
    );
}

#[test]
fn rays_across_a_shared_edge_hit_one_of_its_triangles() {
    // The quad's triangles (c, c+u, c+u+v) and (c, c+u+v, c+v) share the diagonal x = y; these rays cross it
    // within a few ulps of the point (0, 0, -1). Möller–Trumbore missed both triangles for 21 of the 2000.
    let s = Scene {
        meshes: vec![Mesh::quad(
            Vec3::new(-5.0, -5.0, -1.0),
            Vec3::new(10.0, 0.0, 0.0),
            Vec3::new(0.0, 10.0, 0.0),
        )],
        spheres: vec![],
    };
    let d = Vec3::new(-0.0048, -0.0042, -1.0).normalize();
    let rays: Vec<Ray> = (0..2000)
        .map(|i| {
            let off = (i - 1000) as f32 * 2e-8;
            Ray::new(
                Vec3::new(0.00242 + off, 0.00210 - off, -0.49999),
                d,
                f32::INFINITY,
            )
        })
        .collect();
    assert_all_hit(&s, &rays, "rays across the quad's diagonal");
}

/// An icosphere: the icosahedron's 20 faces, each edge split `levels` times at its midpoint projected to the
/// unit sphere, vertices shared between faces (a closed mesh: every edge belongs to exactly two triangles).
fn icosphere(levels: u32) -> Mesh {
    let p = (1.0 + 5f32.sqrt()) / 2.0;
    let mut pos: Vec<Vec3> = [
        (-1.0, p, 0.0),
        (1.0, p, 0.0),
        (-1.0, -p, 0.0),
        (1.0, -p, 0.0),
        (0.0, -1.0, p),
        (0.0, 1.0, p),
        (0.0, -1.0, -p),
        (0.0, 1.0, -p),
        (p, 0.0, -1.0),
        (p, 0.0, 1.0),
        (-p, 0.0, -1.0),
        (-p, 0.0, 1.0),
    ]
    .iter()
    .map(|&(x, y, z)| Vec3::new(x, y, z).normalize())
    .collect();
    let mut idx: Vec<[u32; 3]> = vec![
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    for _ in 0..levels {
        let mut mid = std::collections::HashMap::new();
        let mut next = Vec::new();
        for [a, b, c] in idx {
            let mut m = |i: u32, j: u32| {
                *mid.entry((i.min(j), i.max(j))).or_insert_with(|| {
                    pos.push(((pos[i as usize] + pos[j as usize]) * 0.5).normalize());
                    pos.len() as u32 - 1
                })
            };
            let (ab, bc, ca) = (m(a, b), m(b, c), m(c, a));
            next.extend([[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]);
        }
        idx = next;
    }
    Mesh {
        positions: pos,
        normals: None,
        uvs: None,
        indices: idx,
    }
}

#[test]
fn rays_through_shared_edges_of_closed_and_tessellated_meshes_hit() {
    let mut r = Sampler::new(29, 0, 0, 0);
    // A random point of a random edge of a random triangle: the edge is shared with a neighbour.
    let edge_point = |m: &Mesh, r: &mut Sampler| {
        let t = ((r.next_1d() * m.indices.len() as f32) as usize).min(m.indices.len() - 1);
        let v = m.triangle(t);
        let e = ((r.next_1d() * 3.0) as usize).min(2);
        v[e].lerp(v[(e + 1) % 3], r.next_1d())
    };
    // every ray from inside a closed mesh (an icosphere, moved off the origin and turned) must hit it
    for k in 0..3 {
        let mut m = icosphere(3);
        let centre = rand_in(&mut r, Vec3::splat(-20.0), Vec3::splat(20.0));
        let xf = Mat4::from_translation(centre)
            * Mat4::from_axis_angle(rand_dir(&mut r), 3.0 * r.next_1d())
            * Mat4::from_scale(Vec3::splat(0.5 + 3.0 * r.next_1d()));
        m.transform(&Transform::new(xf).unwrap());
        let rays: Vec<Ray> = (0..4000)
            .map(|_| {
                let o = xf.transform_point3(rand_in(&mut r, Vec3::splat(-0.5), Vec3::splat(0.5)));
                Ray::new(o, (edge_point(&m, &mut r) - o).normalize(), f32::INFINITY)
            })
            .collect();
        let s = Scene {
            meshes: vec![m],
            spheres: vec![],
        };
        assert_all_hit(&s, &rays, &format!("icosphere {k}, rays from inside"));
    }
    // a tessellated quad (an 8×8 grid of shared vertices, two triangles per cell, tilted), hit from above
    // through its inner edges
    let n = 8;
    let mut grid = Mesh::default();
    let xf = Mat4::from_axis_angle(Vec3::new(0.3, 1.0, 0.2).normalize(), 0.4);
    for i in 0..=n {
        for j in 0..=n {
            let p = Vec3::new(i as f32 / n as f32 - 0.5, j as f32 / n as f32 - 0.5, 0.0);
            grid.positions.push(xf.transform_point3(p * 3.0));
        }
    }
    for i in 0..n {
        for j in 0..n {
            let a = i * (n + 1) + j;
            let (b, c, d) = (a + n + 1, a + n + 2, a + 1);
            grid.indices.extend([[a, b, c], [a, c, d]]);
        }
    }
    let up = xf.transform_vector3(Vec3::Z);
    let rays: Vec<Ray> = (0..8000)
        .map(|_| {
            // an inner edge point: pick again if it lies on the grid's border
            let target = loop {
                let p = edge_point(&grid, &mut r);
                let q = xf.inverse().transform_point3(p) / 3.0;
                if q.x.abs() < 0.49 && q.y.abs() < 0.49 {
                    break p;
                }
            };
            let o = target + up * (0.2 + r.next_1d()) + rand_dir(&mut r) * 0.15;
            Ray::new(o, (target - o).normalize(), f32::INFINITY)
        })
        .collect();
    let s = Scene {
        meshes: vec![grid],
        spheres: vec![],
    };
    assert_all_hit(&s, &rays, "tessellated quad, rays through inner edges");
}

/// The watertight test as it was first written (branch `watertight`): the ray's axis permutation applied by
/// indexing the vertex components at run time, scalar arithmetic. The reference for
/// `intersect_triangle_matches_the_scalar_watertight_test_bitwise`.
fn watertight_reference(
    tri: &TriangleData,
    o: Vec3,
    d: Vec3,
    t_max: f32,
) -> Option<(f32, f32, f32)> {
    let a = d.abs();
    let kz = if a.x > a.y {
        if a.x > a.z {
            0
        } else {
            2
        }
    } else if a.y > a.z {
        1
    } else {
        2
    };
    let (mut kx, mut ky) = ((kz + 1) % 3, (kz + 2) % 3);
    if d[kz] < 0.0 {
        std::mem::swap(&mut kx, &mut ky);
    }
    let dz = d[kz];
    let (sx, sy, sz) = (d[kx] / dz, d[ky] / dz, 1.0 / dz);
    let a = (tri.v0 - o).to_array();
    let b = (tri.v1 - o).to_array();
    let c = (tri.v2 - o).to_array();
    let (ax, ay) = (a[kx] - sx * a[kz], a[ky] - sy * a[kz]);
    let (bx, by) = (b[kx] - sx * b[kz], b[ky] - sy * b[kz]);
    let (cx, cy) = (c[kx] - sx * c[kz], c[ky] - sy * c[kz]);
    let mut u = cx * by - cy * bx;
    let mut v = ax * cy - ay * cx;
    let mut w = bx * ay - by * ax;
    if u == 0.0 || v == 0.0 || w == 0.0 {
        let f = |p: f32, q: f32, r: f32, s: f32| (p as f64 * q as f64 - r as f64 * s as f64) as f32;
        u = f(cx, by, cy, bx);
        v = f(ax, cy, ay, cx);
        w = f(bx, ay, by, ax);
    }
    if (u < 0.0 || v < 0.0 || w < 0.0) && (u > 0.0 || v > 0.0 || w > 0.0) {
        return None;
    }
    let det = u + v + w;
    if det == 0.0 {
        return None;
    }
    let t_scaled = u * (sz * a[kz]) + v * (sz * b[kz]) + w * (sz * c[kz]);
    if (t_scaled <= 0.0 && det > 0.0) || (t_scaled >= 0.0 && det < 0.0) {
        return None;
    }
    let inv = 1.0 / det;
    let t = t_scaled * inv;
    if t > 0.0 && t < t_max {
        Some((t, v * inv, w * inv))
    } else {
        None
    }
}

#[test]
fn intersect_triangle_matches_the_scalar_watertight_test_bitwise() {
    // Random triangles; rays aimed at random points of them, at their vertices and edge midpoints (where
    // an edge function may be exactly 0: the f64 fallback), just outside, along all six axes and from random points in random directions: every axis
    // order of the test, hits and misses, and t_max below and above the hit.
    let mut r = Sampler::new(7, 0, 0, 0);
    let bits =
        |h: Option<(f32, f32, f32)>| h.map(|(t, b1, b2)| (t.to_bits(), b1.to_bits(), b2.to_bits()));
    let (mut hits, mut n) = (0, 0);
    for i in 0..20_000 {
        let c = rand_in(&mut r, Vec3::splat(-3.0), Vec3::splat(3.0));
        let tri = TriangleData {
            v0: c,
            v1: c + rand_dir(&mut r),
            v2: c + rand_dir(&mut r) * 0.5,
        };
        let (b1, b2) = match i % 6 {
            0 => (0.0, 0.0),
            1 => (0.5, 0.0),
            2 => (0.5, 0.5),
            3 => (1.0, 0.0),
            4 => (1.2 * r.next_1d(), 0.3 * r.next_1d()),
            _ => {
                let b = veach::sampling::warp::square_to_uniform_triangle(r.next_2d());
                (b.x, b.y)
            }
        };
        let p = (1.0 - b1 - b2) * tri.v0 + b1 * tri.v1 + b2 * tri.v2;
        let d = if i % 7 == 0 {
            AXES[i % 6]
        } else {
            rand_dir(&mut r)
        };
        let dist = 0.1 + 4.0 * r.next_1d();
        let o = if i % 11 == 0 {
            rand_in(&mut r, Vec3::splat(-4.0), Vec3::splat(4.0))
        } else {
            p - dist * d
        };
        for t_max in [f32::INFINITY, dist, 0.5 * dist] {
            let want = watertight_reference(&tri, o, d, t_max);
            let got = intersect_triangle(&tri, o, d, t_max);
            assert_eq!(
                bits(got),
                bits(want),
                "ray {o} + t {d}, t_max {t_max}, {tri:?}: {got:?}, reference {want:?}"
            );
            hits += want.is_some() as usize;
            n += 1;
        }
    }
    // t_max at half the distance misses by design, rays from random points (1 in 11) mostly miss, and
    // one in six is aimed at b1 up to 1.2, partly outside (24 % hit in all)
    assert!(hits > n / 6 && hits < n / 2, "{hits} of {n} hit");
}

// The tests below were added with veach's own wide BVH (src/geometry/wide.rs): its collapse puts up to 12
// triangles in a leaf and splits leaves to fill free child slots, and its traversal sorts children by
// entry distance and drops those beyond the closest hit, so they probe empty and one-triangle trees, exact
// ties (coincident triangles in one leaf and across leaves), degenerate triangles and grazing rays.

#[test]
fn an_empty_scene_has_no_hits() {
    for meshes in [vec![], vec![Mesh::default()]] {
        for k in Kernel::available() {
            let accel = Accel::with_kernel(&meshes, &[], k);
            assert_eq!(accel.triangle_count(), 0);
            let mut r = Sampler::new(11, 0, 0, 0);
            for _ in 0..100 {
                let ray = Ray::new(
                    rand_in(&mut r, Vec3::splat(-1.0), Vec3::splat(1.0)),
                    rand_dir(&mut r),
                    f32::INFINITY,
                );
                assert!(accel.closest_hit(&ray).is_none(), "{k:?}: {ray:?}");
                assert!(!accel.any_hit(&ray), "{k:?}: {ray:?}");
            }
        }
    }
}

#[test]
fn a_single_triangle_matches_brute_force() {
    let m = Mesh {
        positions: vec![
            Vec3::new(-1.0, -0.5, 0.3),
            Vec3::new(1.5, -0.2, -0.4),
            Vec3::new(0.1, 1.2, 0.2),
        ],
        indices: vec![[0, 1, 2]],
        ..Mesh::default()
    };
    let s = Scene {
        meshes: vec![m],
        spheres: vec![],
    };
    check_scene(&s, 400, 12, "single triangle");
}

#[test]
fn coincident_triangles_and_full_leaves_match_brute_force() {
    // Every triangle three times (exact ties, in one leaf or in neighbouring ones), densely packed so the
    // SAH makes leaves of many triangles.
    let mut r = Sampler::new(13, 0, 0, 0);
    let soup = random_soup(&mut r, 1500, 2.0, 1.0, Vec3::new(0.5, -0.25, 0.0));
    let mut m = soup.clone();
    for copy in 1..3 {
        let base = copy * soup.positions.len() as u32;
        m.positions.extend(&soup.positions);
        m.indices
            .extend(soup.indices.iter().map(|t| t.map(|i| i + base)));
    }
    let s = Scene {
        meshes: vec![m, icosphere(3)],
        spheres: vec![],
    };
    check_scene(&s, 600, 14, "coincident triangles");
}

#[test]
fn degenerate_triangles_are_never_hit_and_hide_nothing() {
    // Triangles of zero area (a repeated vertex, three collinear vertices, one point) among ordinary ones:
    // brute force never hits them, and the BVH must still find every ordinary triangle around them.
    let mut r = Sampler::new(15, 0, 0, 0);
    let mut m = random_soup(&mut r, 800, 5.0, 2.0, Vec3::ZERO);
    for i in 0..600 {
        let a = rand_in(&mut r, Vec3::splat(-5.0), Vec3::splat(5.0));
        let b = a + rand_dir(&mut r) * 0.5;
        let c = match i % 3 {
            0 => b,
            1 => a + (b - a) * 0.25,
            _ => a,
        };
        let base = m.positions.len() as u32;
        m.positions.extend([a, if i % 3 == 2 { a } else { b }, c]);
        m.indices.push([base, base + 1, base + 2]);
    }
    let s = Scene {
        meshes: vec![m],
        spheres: vec![],
    };
    let accel = accels(&s);
    let mut hits = 0;
    for i in 0..3000 {
        let o = rand_in(&mut r, Vec3::splat(-7.0), Vec3::splat(7.0));
        // aimed at a vertex or the middle of a random triangle (degenerate ones included), or random
        let tri = s.meshes[0].triangle((r.next_1d() * 1400.0) as usize % 1400);
        let target = if i % 3 == 0 {
            tri[0]
        } else {
            (tri[0] + tri[1] + tri[2]) / 3.0
        };
        let d = if i % 3 == 2 {
            rand_dir(&mut r)
        } else {
            (target - o).normalize_or_zero()
        };
        if d == Vec3::ZERO {
            continue;
        }
        let ray = Ray::new(o, d, f32::INFINITY);
        hits += check_ray(&s, &accel, &ray, &format!("degenerate soup, ray {i}")) as usize;
    }
    assert!(hits > 300, "{hits}");
}

#[test]
fn grazing_rays_over_a_tessellated_plane_match_brute_force() {
    // A 64×64 grid of quads in z = 0 (8,192 triangles sharing edges and vertices) and rays at angles down to
    // 1e-6 rad from its plane, aimed at points of it, along and across the grid lines: the slab test of the
    // flat boxes (zero extent in z) and the closest-hit order of the many leaves along such a ray.
    let n = 64;
    let mut m = Mesh::default();
    for y in 0..=n {
        for x in 0..=n {
            m.positions
                .push(Vec3::new(x as f32 / 8.0 - 4.0, y as f32 / 8.0 - 4.0, 0.0));
        }
    }
    for y in 0..n {
        for x in 0..n {
            let i = y * (n + 1) + x;
            m.indices.push([i, i + 1, i + n + 2]);
            m.indices.push([i, i + n + 2, i + n + 1]);
        }
    }
    let s = Scene {
        meshes: vec![m],
        spheres: vec![],
    };
    let accel = accels(&s);
    let mut r = Sampler::new(16, 0, 0, 0);
    let mut hits = 0;
    for i in 0..3000 {
        let target = rand_in(&mut r, Vec3::new(-3.9, -3.9, 0.0), Vec3::new(3.9, 3.9, 0.0));
        let target = if i % 4 == 0 {
            // on a grid line
            Vec3::new((target.x * 8.0).round() / 8.0, target.y, 0.0)
        } else {
            target
        };
        let angle = 10f32.powf(-1.0 - 5.0 * r.next_1d());
        let phi = if i % 3 == 0 {
            (i % 8) as f32 * std::f32::consts::FRAC_PI_4
        } else {
            std::f32::consts::TAU * r.next_1d()
        };
        let side = if i % 2 == 0 { 1.0 } else { -1.0 };
        let d = Vec3::new(
            phi.cos() * angle.cos(),
            phi.sin() * angle.cos(),
            -side * angle.sin(),
        );
        let o = target - d * (1.0 + 4.0 * r.next_1d());
        let t_max = if i % 5 == 0 {
            f32::INFINITY
        } else {
            (target - o).length() * (0.9 + 0.2 * r.next_1d())
        };
        let ray = Ray::new(o, d, t_max);
        hits += check_ray(&s, &accel, &ray, &format!("grazing ray {i}")) as usize;
    }
    assert!(hits > 1000, "{hits}");
}
