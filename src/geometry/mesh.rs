use crate::math::Transform;
use glam::{Mat3A, Vec2, Vec3, Vec3A, Vec3Swizzles};

/// A triangle mesh in world space. `normals` and `uvs`, when present, are per vertex and indexed like
/// `positions` (OBJ files are loaded with a single index per vertex).
#[derive(Clone, Debug, Default)]
pub struct Mesh {
    pub positions: Vec<Vec3>,
    pub normals: Option<Vec<Vec3>>,
    pub uvs: Option<Vec<Vec2>>,
    pub indices: Vec<[u32; 3]>,
}

/// What one triangle needs for intersection, laid out contiguously for the BVH's inner loop (36 bytes). The
/// vertices are stored as they are in the mesh, not as edges: two triangles sharing an edge then see
/// bitwise the same edge, which the watertight test ([`intersect_triangle`]) needs.
#[derive(Clone, Copy, Debug)]
pub struct TriangleData {
    pub v0: Vec3,
    pub v1: Vec3,
    pub v2: Vec3,
}

/// The per-ray constants of the watertight ray/triangle test (Woop, Benthin and Wald, "Watertight
/// Ray/Triangle Intersection", JCGT 2(1), 2013, §3; pbrt-v4 §6.5.3): the axis permutation that makes the
/// direction's largest component z, and the shear (Sx, Sy, Sz) that maps the direction to (0, 0, 1).
#[derive(Clone, Copy, Debug)]
pub struct WatertightRay {
    o: Vec3,
    /// kx, ky, kz of the paper: the permuted axes; kz is the direction's largest |component|.
    axes: Axes,
    /// Sx = dx/dz, Sy = dy/dz, Sz = 1/dz in the permuted axes.
    s: [f32; 3],
}

/// The six orders (kx, ky, kz) of the axes the watertight test can use, chosen once per ray: the triangle
/// test is compiled once for each ([`watertight`]), so it reads the permuted vertex components from
/// registers, without indexing the vertices at run time.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Axes {
    Yzx,
    Zyx,
    Zxy,
    Xzy,
    Xyz,
    Yxz,
}

impl Axes {
    /// (kx, ky, kz).
    const fn k(self) -> [usize; 3] {
        match self {
            Axes::Yzx => [1, 2, 0],
            Axes::Zyx => [2, 1, 0],
            Axes::Zxy => [2, 0, 1],
            Axes::Xzy => [0, 2, 1],
            Axes::Xyz => [0, 1, 2],
            Axes::Yxz => [1, 0, 2],
        }
    }
}

impl WatertightRay {
    #[inline(always)]
    pub fn new(o: Vec3, d: Vec3) -> Self {
        let a = d.abs();
        // kz, then (kx, ky) = (kz + 1, kz + 2) mod 3, swapped if d[kz] < 0 to keep the winding (paper,
        // Fig. 1); the test is two-sided, but this keeps U, V, W's signs meaningful
        let axes = if a.x > a.y {
            if a.x > a.z {
                [Axes::Yzx, Axes::Zyx][(d.x < 0.0) as usize]
            } else {
                [Axes::Xyz, Axes::Yxz][(d.z < 0.0) as usize]
            }
        } else if a.y > a.z {
            [Axes::Zxy, Axes::Xzy][(d.y < 0.0) as usize]
        } else {
            [Axes::Xyz, Axes::Yxz][(d.z < 0.0) as usize]
        };
        let [kx, ky, kz] = axes.k();
        let dz = d[kz];
        WatertightRay {
            o,
            axes,
            s: [d[kx] / dz, d[ky] / dz, 1.0 / dz],
        }
    }
}

/// Watertight ray/triangle intersection (Woop, Benthin and Wald 2013; pbrt-v4 §6.5.3) for the ray `r`
/// (see [`WatertightRay`]), two-sided. Returns (t, b1, b2) with t in (0, t_max): the hit point is
/// (1 − b1 − b2) v0 + b1 v1 + b2 v2.
///
/// The vertices are translated to the ray origin, permuted and sheared so the ray is the +z axis; the 2D edge
/// functions U, V, W (the paper's eq. 3) are then the signed areas the origin spans with each edge. An edge
/// shared by two triangles gives bitwise opposite values in both, so a ray crossing it is inside one, the
/// other, or both (on the edge): never neither. When one of them is exactly 0, all three are recomputed in
/// f64 (the paper's fallback, §3.3), where the products of f32 values are exact, so a ray through an edge
/// or a vertex is decided the same way for every triangle there. The ray hits if U, V, W all have the same
/// sign (or are 0) and their sum, the determinant, is not 0. The distance t = T / det (T the determinant-scaled
/// z of the hit, eq. 5) is only divided out once the sign tests pass (§3.4); the range test is on the final
/// t, so it agrees with the distance returned.
///
/// A zero, infinite or NaN determinant needs no test of its own beyond `det == 0`: infinite or NaN vertex
/// coordinates make t NaN or infinite, which fails `0 < t < t_max`.
#[inline(always)]
pub fn intersect_triangle_watertight(
    tri: &TriangleData,
    r: &WatertightRay,
    t_max: f32,
) -> Option<(f32, f32, f32)> {
    // One branch per triangle on the ray's axis order (the same for every triangle of a ray, so predicted).
    match r.axes {
        Axes::Yzx => watertight::<1, 2, 0>(tri, r, t_max),
        Axes::Zyx => watertight::<2, 1, 0>(tri, r, t_max),
        Axes::Zxy => watertight::<2, 0, 1>(tri, r, t_max),
        Axes::Xzy => watertight::<0, 2, 1>(tri, r, t_max),
        Axes::Xyz => watertight::<0, 1, 2>(tri, r, t_max),
        Axes::Yxz => watertight::<1, 0, 2>(tri, r, t_max),
    }
}

/// [`intersect_triangle_watertight`] for the axis order (KX, KY, KZ) of `r.axes`. The three vertices are
/// transposed into one vector per axis, (a, b, c)ₓ, (a, b, c)ᵧ, (a, b, c)_z, so the shear, the three edge
/// functions and the scaled distance are each one vector operation per step (U, V, W in the lanes of one
/// vector: the 2D cross products of rotated lanes). Every lane does the scalar formulas' operations in
/// their order (no fused multiply-add), and the sums of lanes are taken in that order too, so the results
/// are bitwise those of the scalar formulas written in the comments.
#[inline(always)]
fn watertight<const KX: usize, const KY: usize, const KZ: usize>(
    tri: &TriangleData,
    r: &WatertightRay,
    t_max: f32,
) -> Option<(f32, f32, f32)> {
    debug_assert_eq!(r.axes.k(), [KX, KY, KZ]);
    let [sx, sy, sz] = r.s;
    let o = Vec3A::from(r.o);
    // columns a = v0 − o, b = v1 − o, c = v2 − o; rows: one axis of all three
    let m = Mat3A::from_cols(
        Vec3A::from(tri.v0) - o,
        Vec3A::from(tri.v1) - o,
        Vec3A::from(tri.v2) - o,
    )
    .transpose();
    let axis = [m.x_axis, m.y_axis, m.z_axis];
    let z = axis[KZ];
    // (ax, bx, cx) with ax = a[kx] − Sx a[kz], and (ay, by, cy) with ay = a[ky] − Sy a[kz]
    let x = axis[KX] - Vec3A::splat(sx) * z;
    let y = axis[KY] - Vec3A::splat(sy) * z;
    // (u, v, w) = (cx by − cy bx, ax cy − ay cx, bx ay − by ax)
    let mut uvw = x.zxy() * y.yzx() - y.zxy() * x.yzx();
    if uvw.cmpeq(Vec3A::ZERO).any() {
        let f = |p: f32, q: f32, r: f32, s: f32| (p as f64 * q as f64 - r as f64 * s as f64) as f32;
        let ([ax, bx, cx], [ay, by, cy]) = (x.to_array(), y.to_array());
        uvw = Vec3A::new(f(cx, by, cy, bx), f(ax, cy, ay, cx), f(bx, ay, by, ax));
    }
    if uvw.cmplt(Vec3A::ZERO).any() && uvw.cmpgt(Vec3A::ZERO).any() {
        return None;
    }
    let [u, v, w] = uvw.to_array();
    let det = u + v + w;
    if det == 0.0 {
        return None;
    }
    // T = u (Sz a[kz]) + v (Sz b[kz]) + w (Sz c[kz])
    let [tu, tv, tw] = (uvw * (Vec3A::splat(sz) * z)).to_array();
    let t_scaled = tu + tv + tw;
    // t = T / det must be positive: T and det of one sign (the paper's deferred test, without the division)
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

/// [`intersect_triangle_watertight`] for a single ray `o + t d` (the per-ray constants computed here).
#[inline(always)]
pub fn intersect_triangle(
    tri: &TriangleData,
    o: Vec3,
    d: Vec3,
    t_max: f32,
) -> Option<(f32, f32, f32)> {
    intersect_triangle_watertight(tri, &WatertightRay::new(o, d), t_max)
}

impl Mesh {
    /// Applies a transform to positions and normals; reverses winding if it flips handedness so the
    /// geometric normal (from the winding) keeps pointing the same way relative to the surface.
    pub fn transform(&mut self, xf: &Transform) {
        for p in &mut self.positions {
            *p = xf.point(*p);
        }
        if let Some(ns) = &mut self.normals {
            for n in ns {
                *n = xf.normal(*n);
            }
        }
        if xf.flips_handedness() {
            for t in &mut self.indices {
                t.swap(1, 2);
            }
        }
    }

    /// Removes triangles with zero area, non-finite vertices or out-of-range indices; returns how many it removed.
    pub fn drop_degenerate(&mut self) -> usize {
        let before = self.indices.len();
        let n = self.positions.len() as u32;
        let pos = &self.positions;
        self.indices.retain(|t| {
            if t.iter().any(|&i| i >= n) {
                return false;
            }
            let (a, b, c) = (pos[t[0] as usize], pos[t[1] as usize], pos[t[2] as usize]);
            let cr = (b - a).cross(c - a);
            crate::math::is_finite3(a)
                && crate::math::is_finite3(b)
                && crate::math::is_finite3(c)
                && cr.length_squared() > 0.0
                && cr.length_squared().is_finite()
        });
        if let Some(ns) = &mut self.normals {
            for n in ns.iter_mut() {
                if !crate::math::is_finite3(*n) || n.length_squared() == 0.0 {
                    *n = Vec3::ZERO; // replaced by the geometric normal at shading time
                } else {
                    *n = n.normalize();
                }
            }
        }
        before - self.indices.len()
    }

    pub fn triangle(&self, i: usize) -> [Vec3; 3] {
        let t = self.indices[i];
        [
            self.positions[t[0] as usize],
            self.positions[t[1] as usize],
            self.positions[t[2] as usize],
        ]
    }

    /// An axis-aligned quad `corner + s·edge_u + t·edge_v`, s, t ∈ [0, 1], normal along edge_u × edge_v.
    pub fn quad(corner: Vec3, edge_u: Vec3, edge_v: Vec3) -> Mesh {
        Mesh {
            positions: vec![
                corner,
                corner + edge_u,
                corner + edge_u + edge_v,
                corner + edge_v,
            ],
            normals: None,
            uvs: Some(vec![
                Vec2::new(0.0, 0.0),
                Vec2::new(1.0, 0.0),
                Vec2::new(1.0, 1.0),
                Vec2::new(0.0, 1.0),
            ]),
            indices: vec![[0, 1, 2], [0, 2, 3]],
        }
    }

    /// The unit cube [-1, 1]³ with outward-facing normals (12 triangles, flat shaded).
    pub fn cube() -> Mesh {
        let mut m = Mesh::default();
        let faces: [(Vec3, Vec3, Vec3); 6] = [
            (
                Vec3::new(1.0, -1.0, 1.0),
                Vec3::new(0.0, 0.0, -2.0),
                Vec3::new(0.0, 2.0, 0.0),
            ), // +x
            (
                Vec3::new(-1.0, -1.0, -1.0),
                Vec3::new(0.0, 0.0, 2.0),
                Vec3::new(0.0, 2.0, 0.0),
            ), // -x
            (
                Vec3::new(-1.0, 1.0, 1.0),
                Vec3::new(2.0, 0.0, 0.0),
                Vec3::new(0.0, 0.0, -2.0),
            ), // +y
            (
                Vec3::new(-1.0, -1.0, -1.0),
                Vec3::new(2.0, 0.0, 0.0),
                Vec3::new(0.0, 0.0, 2.0),
            ), // -y
            (
                Vec3::new(-1.0, -1.0, 1.0),
                Vec3::new(2.0, 0.0, 0.0),
                Vec3::new(0.0, 2.0, 0.0),
            ), // +z
            (
                Vec3::new(1.0, -1.0, -1.0),
                Vec3::new(-2.0, 0.0, 0.0),
                Vec3::new(0.0, 2.0, 0.0),
            ), // -z
        ];
        for (c, u, v) in faces {
            m.append(&Mesh::quad(c, u, v));
        }
        m
    }

    /// A UV sphere of `n_theta` × `n_phi` quads with smooth per-vertex normals (for tests and scenes).
    pub fn uv_sphere(center: Vec3, radius: f32, n_theta: u32, n_phi: u32) -> Mesh {
        let mut m = Mesh {
            normals: Some(Vec::new()),
            uvs: Some(Vec::new()),
            ..Default::default()
        };
        for i in 0..=n_theta {
            let theta = std::f32::consts::PI * i as f32 / n_theta as f32;
            for j in 0..=n_phi {
                let phi = 2.0 * std::f32::consts::PI * j as f32 / n_phi as f32;
                let n = Vec3::new(
                    theta.sin() * phi.cos(),
                    theta.cos(),
                    theta.sin() * phi.sin(),
                );
                m.positions.push(center + radius * n);
                m.normals.as_mut().unwrap().push(n);
                m.uvs.as_mut().unwrap().push(Vec2::new(
                    j as f32 / n_phi as f32,
                    i as f32 / n_theta as f32,
                ));
            }
        }
        let row = n_phi + 1;
        for i in 0..n_theta {
            for j in 0..n_phi {
                let a = i * row + j;
                let b = a + row;
                // outward winding: (a, a+1, b) has normal along +radial
                if i != 0 {
                    m.indices.push([a, a + 1, b]);
                }
                if i != n_theta - 1 {
                    m.indices.push([a + 1, b + 1, b]);
                }
            }
        }
        m
    }

    /// Appends another mesh (attributes dropped if either lacks them).
    pub fn append(&mut self, other: &Mesh) {
        let base = self.positions.len() as u32;
        let was_empty = self.positions.is_empty();
        self.positions.extend_from_slice(&other.positions);
        self.indices.extend(
            other
                .indices
                .iter()
                .map(|t| [t[0] + base, t[1] + base, t[2] + base]),
        );
        match (&mut self.normals, &other.normals) {
            (Some(a), Some(b)) => a.extend_from_slice(b),
            (None, Some(b)) if was_empty => self.normals = Some(b.clone()),
            _ => self.normals = None,
        }
        match (&mut self.uvs, &other.uvs) {
            (Some(a), Some(b)) => a.extend_from_slice(b),
            (None, Some(b)) if was_empty => self.uvs = Some(b.clone()),
            _ => self.uvs = None,
        }
    }

    pub fn area(&self) -> f32 {
        (0..self.indices.len())
            .map(|i| {
                let [a, b, c] = self.triangle(i);
                0.5 * (b - a).cross(c - a).length()
            })
            .sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cube_normals_point_outward() {
        let m = Mesh::cube();
        assert_eq!(m.indices.len(), 12);
        for i in 0..12 {
            let [a, b, c] = m.triangle(i);
            let n = (b - a).cross(c - a);
            let centroid = (a + b + c) / 3.0;
            assert!(n.dot(centroid) > 0.0, "face {i} points inward");
        }
        assert!((m.area() - 24.0).abs() < 1e-4);
    }

    #[test]
    fn uv_sphere_winding_is_outward() {
        let m = Mesh::uv_sphere(Vec3::ZERO, 1.0, 8, 16);
        for i in 0..m.indices.len() {
            let [a, b, c] = m.triangle(i);
            assert!((b - a).cross(c - a).dot(a + b + c) > 0.0);
        }
    }

    #[test]
    fn triangle_hit_and_miss() {
        let tri = TriangleData {
            v0: Vec3::ZERO,
            v1: Vec3::X,
            v2: Vec3::Y,
        };
        let (t, b1, b2) =
            intersect_triangle(&tri, Vec3::new(0.25, 0.25, 1.0), -Vec3::Z, 10.0).unwrap();
        assert!((t - 1.0).abs() < 1e-6 && (b1 - 0.25).abs() < 1e-6 && (b2 - 0.25).abs() < 1e-6);
        assert!(intersect_triangle(&tri, Vec3::new(0.75, 0.75, 1.0), -Vec3::Z, 10.0).is_none());
        assert!(intersect_triangle(&tri, Vec3::new(0.25, 0.25, 1.0), -Vec3::Z, 0.5).is_none());
    }

    #[test]
    fn barycentrics_and_distance_give_the_hit_point() {
        // hand-derived: the plane z = 0 at (0.6, 0.2) is 0.2 v0 + 0.6 v1 + 0.2 v2 of (0, x, y), from z = 2
        let tri = TriangleData {
            v0: Vec3::ZERO,
            v1: Vec3::X,
            v2: Vec3::Y,
        };
        let p = Vec3::new(0.6, 0.2, 0.0);
        for d in [-Vec3::Z, Vec3::new(0.3, -0.2, -1.0).normalize()] {
            let s = 2.0 / d.z.abs();
            // from above along d, and from below along -d (the test is two-sided): the same answer
            for (o, d) in [(p - s * d, d), (p + s * d, -d)] {
                let (t, b1, b2) = intersect_triangle(&tri, o, d, 10.0).unwrap();
                assert!(
                    (b1 - 0.6).abs() < 1e-6 && (b2 - 0.2).abs() < 1e-6,
                    "{d}: {b1} {b2}"
                );
                assert!((t - s).abs() < 1e-5, "{d}: t = {t}, not {s}");
            }
        }
    }

    #[test]
    fn rays_exactly_through_a_shared_edge_or_vertex_hit_both_triangles() {
        // (0, x, x+y) and (0, x+y, y) share the diagonal: there an edge function is exactly 0 (the f64
        // fallback) and the ray is on the boundary of both triangles, so both report it
        let a = TriangleData {
            v0: Vec3::ZERO,
            v1: Vec3::X,
            v2: Vec3::ONE.with_z(0.0),
        };
        let b = TriangleData {
            v0: Vec3::ZERO,
            v1: Vec3::ONE.with_z(0.0),
            v2: Vec3::Y,
        };
        for o in [
            Vec3::new(0.5, 0.5, 1.0),
            Vec3::new(0.0, 0.0, 1.0),
            Vec3::new(1.0, 1.0, 1.0),
        ] {
            for tri in [a, b] {
                let (t, _, _) = intersect_triangle(&tri, o, -Vec3::Z, 10.0).unwrap();
                assert_eq!(t, 1.0);
            }
        }
        // just outside the quad's corner, neither
        let o = Vec3::new(1.0 + 1e-6, 1.0, 1.0);
        assert!(intersect_triangle(&a, o, -Vec3::Z, 10.0).is_none());
        assert!(intersect_triangle(&b, o, -Vec3::Z, 10.0).is_none());
    }

    #[test]
    fn zero_infinite_and_nan_determinants_miss() {
        let tri = TriangleData {
            v0: Vec3::ZERO,
            v1: Vec3::X,
            v2: Vec3::Y,
        };
        // a ray in the triangle's plane (det = 0), through the triangle and from its vertex
        for o in [
            Vec3::new(-1.0, 0.25, 0.0),
            Vec3::ZERO,
            Vec3::new(0.2, 0.2, 0.0),
        ] {
            assert!(intersect_triangle(&tri, o, Vec3::X, f32::INFINITY).is_none());
        }
        // an infinite edge makes det infinite; NaN coordinates make it NaN
        let inf = TriangleData {
            v1: Vec3::new(f32::INFINITY, 0.0, 0.0),
            ..tri
        };
        let nan = TriangleData {
            v0: Vec3::new(f32::NAN, 0.0, 0.0),
            v2: Vec3::new(0.0, f32::NAN, 0.0),
            ..tri
        };
        for t in [inf, nan] {
            for o in [Vec3::new(0.25, 0.25, 1.0), Vec3::new(0.0, 0.0, 1.0)] {
                assert!(intersect_triangle(&t, o, -Vec3::Z, f32::INFINITY).is_none());
            }
        }
    }
}
