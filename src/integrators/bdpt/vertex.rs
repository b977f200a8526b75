//! Subpath vertices (Veach 1997, §10.2; pbrt-v3 §16.3.1). Each keeps its position, normals, what sits there,
//! the throughput of its subpath prefix, and the densities with which it is generated from either side, in
//! **area measure**: `pdf_fwd` along the direction its own subpath was built, `pdf_rev` from the other side.
//! A density that passes through a specular vertex is a Dirac delta on both strategies it appears in; it is
//! stored as [`DELTA_DENSITY`] so such factors cancel in the ratios of the MIS walk.
use crate::bsdf::{SurfaceBsdf, TransportMode};
use crate::geometry::SurfaceInteraction;
use crate::math::Rgb;
use crate::sampling::solid_angle_to_area;
use crate::scene::Scene;
use glam::Vec3;

/// Stand-in for a density through a specular vertex: the same delta factor appears in every strategy that
/// samples through that vertex, so it cancels (pbrt-v3's `remap0`, made explicit).
pub const DELTA_DENSITY: f32 = 1.0;

#[derive(Clone, Copy, Debug)]
pub enum VertexKind {
    /// A point on the lens; `ng` is the viewing direction.
    Camera,
    /// A point on a light (area or point), index into `scene.lights`.
    Light { light: u32 },
    /// A scattering point: its BSDF, the shape hit, and `light` if the surface also emits. Only what the
    /// connections and weights read is kept of the hit record (position and geometric normal are the
    /// vertex's own `p` and `ng`), so that a vertex stays small to copy.
    Surface {
        bsdf: SurfaceBsdf,
        shape: u32,
        light: Option<u32>,
    },
}

#[derive(Clone, Copy, Debug)]
pub struct Vertex {
    pub kind: VertexKind,
    pub p: Vec3,
    /// Geometric normal (zero for a point light): used for density conversions and ray offsets.
    pub ng: Vec3,
    /// Direction toward the previous vertex of its own subpath (zero for endpoints).
    pub wo: Vec3,
    /// Throughput of the subpath prefix ending here (for endpoints: 1 / their position density).
    pub beta: Rgb,
    /// (For the light point that next-event estimation resamples for s = 1, `connect` stores p_D(z_0), the
    /// density with which it was picked from the camera vertex, in area measure; 0 for a point light or
    /// a light at infinity.)
    pub pdf_fwd: f32,
    pub pdf_rev: f32,
    /// A light at infinity (environment, directional): `ng` is minus the direction toward the light, and
    /// densities of reaching it are solid-angle densities (Veach 1997, §10.3.5's directional endpoint).
    pub infinite: bool,
    /// The walk scattered through a Dirac-delta lobe here (a mirror, smooth glass, or the specular coat of a
    /// plastic). Set per sample, so a BSDF with both kinds of lobes is delta on some paths and not others;
    /// strategies connecting at a delta vertex cannot build the path.
    pub delta: bool,
    /// For a vertex made by the random walk: the geometry of the segment from the previous vertex of its
    /// subpath, measured once when the walk made it (see [`Vertex::convert_density_to_prev`]): the squared
    /// distance, and |cos| at the previous vertex toward this one (1 at a point light). 0 on endpoints.
    pub prev_dist2: f32,
    pub prev_cos: f32,
}

impl Vertex {
    pub fn camera(p: Vec3, forward: Vec3, beta: Rgb, pdf_pos: f32) -> Self {
        Vertex {
            kind: VertexKind::Camera,
            p,
            ng: forward,
            wo: Vec3::ZERO,
            beta,
            pdf_fwd: pdf_pos,
            pdf_rev: 0.0,
            infinite: false,
            delta: false,
            prev_dist2: 0.0,
            prev_cos: 0.0,
        }
    }

    pub fn light(light: u32, p: Vec3, n: Vec3, beta: Rgb, pdf_pos: f32) -> Self {
        Vertex {
            kind: VertexKind::Light { light },
            p,
            ng: n,
            wo: Vec3::ZERO,
            beta,
            pdf_fwd: pdf_pos,
            pdf_rev: 0.0,
            infinite: false,
            delta: false,
            prev_dist2: 0.0,
            prev_cos: 0.0,
        }
    }

    /// An endpoint on a light at infinity seen along `w_env` (from the scene toward the light); `p` is a
    /// point far along it (or on the emission disk).
    pub fn infinite_light(light: u32, p: Vec3, w_env: Vec3, beta: Rgb, pdf: f32) -> Self {
        Vertex {
            infinite: true,
            ..Vertex::light(light, p, -w_env, beta, pdf)
        }
    }

    /// For an infinite-light vertex: the direction from the scene toward the light.
    #[inline]
    pub fn w_env(&self) -> Vec3 {
        -self.ng
    }

    pub fn surface(si: &SurfaceInteraction, bsdf: SurfaceBsdf, wo: Vec3, beta: Rgb) -> Self {
        Vertex {
            kind: VertexKind::Surface {
                bsdf,
                shape: si.shape,
                light: si.light,
            },
            p: si.p,
            ng: si.ng,
            wo,
            beta,
            pdf_fwd: 0.0,
            pdf_rev: 0.0,
            infinite: false,
            delta: false,
            prev_dist2: 0.0,
            prev_cos: 0.0,
        }
    }

    /// The origin of a ray leaving this vertex in direction `d`, offset off the surface on `d`'s side
    /// (for a surface vertex, the same point as [`SurfaceInteraction::spawn_origin`] of its hit record).
    #[inline]
    pub fn spawn_origin(&self, d: Vec3) -> Vec3 {
        crate::math::offset_ray_origin(
            self.p,
            if d.dot(self.ng) >= 0.0 {
                self.ng
            } else {
                -self.ng
            },
        )
    }

    /// Converts a solid-angle density of leaving this vertex toward `next` into an area density at `next`:
    /// p_A = p_ω |cos θ_next| / d² (no cosine at a point that lies on no surface).
    ///
    /// Lights at infinity: reaching one is measured by direction, so a density toward it stays a solid-angle
    /// density; leaving one, `pdf_solid_angle` is the density of the emission disk and the next vertex's
    /// density is that, projected along the parallel beam: p · |cos θ_next| (pbrt-v3 §16.3.2).
    #[inline]
    pub fn convert_density(&self, pdf_solid_angle: f32, next: &Vertex) -> f32 {
        let d = next.p - self.p;
        let dist2 = d.length_squared();
        self.convert_density_along(pdf_solid_angle, next, d / dist2.sqrt(), dist2)
    }

    /// [`Self::convert_density`] across a segment already measured: `w` = d / |d| and `dist2` = |d|² for
    /// d = `next.p` − `self.p` (or −d / |d| and the same `dist2` for d = `self.p` − `next.p`: the same
    /// numbers, bit for bit, as negating a difference or a dot product is exact).
    #[inline]
    pub fn convert_density_along(
        &self,
        pdf_solid_angle: f32,
        next: &Vertex,
        w: Vec3,
        dist2: f32,
    ) -> f32 {
        if next.infinite {
            return pdf_solid_angle;
        }
        if self.infinite {
            return pdf_solid_angle * next.ng.dot(self.ng).abs();
        }
        if dist2 == 0.0 {
            return 0.0;
        }
        let cos = if next.ng == Vec3::ZERO {
            1.0
        } else {
            w.dot(next.ng).abs()
        };
        solid_angle_to_area(pdf_solid_angle, cos, dist2)
    }

    /// [`Self::convert_density`] toward `prev`, the vertex of its own subpath this one was reached from by the
    /// random walk, from the segment's geometry the walk stored here (`prev_dist2`, `prev_cos`): the same
    /// number without measuring the segment again.
    #[inline]
    pub fn convert_density_to_prev(&self, pdf_solid_angle: f32, prev: &Vertex) -> f32 {
        if prev.infinite {
            return pdf_solid_angle;
        }
        debug_assert!(
            !self.infinite,
            "the walk makes no vertex at infinity but a camera path's last"
        );
        if self.prev_dist2 == 0.0 {
            return 0.0;
        }
        solid_angle_to_area(pdf_solid_angle, self.prev_cos, self.prev_dist2)
    }

    /// Measures the segment from `prev` (the walk's previous vertex) to this vertex once: returns the area
    /// density at this vertex of `pdf_solid_angle` leaving `prev` (as `prev.convert_density(pdf, self)`)
    /// and stores what [`Self::convert_density_to_prev`] needs.
    #[inline]
    pub fn measure_from(&mut self, prev: &Vertex, pdf_solid_angle: f32) -> f32 {
        let d = self.p - prev.p;
        let dist2 = d.length_squared();
        let w = d / dist2.sqrt();
        self.prev_dist2 = dist2;
        // |cos| at prev seen from here: −w is this vertex's direction toward prev, |−w · n| = |w · n|
        self.prev_cos = if prev.ng == Vec3::ZERO {
            1.0
        } else {
            w.dot(prev.ng).abs()
        };
        prev.convert_density_along(pdf_solid_angle, self, w, dist2)
    }

    /// |cos| between `w` and the normal used in the geometry term: the shading normal on surfaces, the
    /// viewing direction at the lens, the light's normal; 1 at a point light.
    #[inline]
    pub fn abs_cos(&self, w: Vec3) -> f32 {
        match &self.kind {
            VertexKind::Surface { bsdf, .. } => bsdf.abs_cos(w),
            _ => {
                if self.ng == Vec3::ZERO {
                    1.0
                } else {
                    w.dot(self.ng).abs()
                }
            }
        }
    }

    /// The scattering (or emission, or importance) factor of this vertex for a path leaving toward `w`:
    /// f_s(wo, w) in `mode` on surfaces, L_e(p → w) on lights (intensity for point lights), W_e on the lens.
    #[inline]
    pub fn f(&self, scene: &Scene, w: Vec3, mode: TransportMode) -> Rgb {
        match &self.kind {
            VertexKind::Surface { bsdf, .. } => bsdf.eval(self.wo, w, mode),
            VertexKind::Light { light } => {
                let l = &scene.lights[*light as usize];
                if l.is_delta_position() {
                    l.intensity_toward(w)
                } else {
                    l.le(self.ng, w)
                }
            }
            VertexKind::Camera => Rgb::splat(scene.camera.importance(self.p, w).0),
        }
    }

    /// True if this vertex can be joined to another by a connection: its BSDF has a non-delta lobe
    /// (pbrt-v3's `IsConnectible`). Endpoints always can.
    #[inline]
    pub fn is_connectible(&self) -> bool {
        match &self.kind {
            VertexKind::Surface { bsdf, .. } => !bsdf.is_delta(),
            _ => !self.infinite,
        }
    }

    /// The light index if this vertex lies on an emitter.
    #[inline]
    pub fn light_index(&self) -> Option<u32> {
        match &self.kind {
            VertexKind::Light { light } => Some(*light),
            VertexKind::Surface { light, .. } => *light,
            VertexKind::Camera => None,
        }
    }
}

/// The density with which the light endpoint z0 generates z1 by emission, in area measure at z1 (for lights
/// at infinity: the emission disk's density projected along the beam).
#[inline]
pub fn light_emission_density(scene: &Scene, z0: &Vertex, z1: &Vertex) -> f32 {
    let Some(li) = z0.light_index() else {
        return 0.0;
    };
    let light = &scene.lights[li as usize];
    if z0.infinite {
        let (pdf_pos, _) = light.pdf_le(z0.ng, -z0.w_env());
        return z0.convert_density(pdf_pos, z1);
    }
    let w = (z1.p - z0.p).normalize();
    let (_, pdf_dir) = light.pdf_le(z0.ng, w);
    z0.convert_density(pdf_dir, z1)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Vertices are copied into subpath buffers on every sample: keep one within three 64-byte cache lines
    /// (168 bytes when written: a 108-byte kind holding the BSDF, the shape and the light index; 240 bytes
    /// while the kind held the whole hit record).
    #[test]
    fn vertex_fits_three_cache_lines() {
        let size = std::mem::size_of::<Vertex>();
        assert!(size <= 192, "Vertex grew to {size} bytes");
    }
}
