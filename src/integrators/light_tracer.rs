//! Light tracing (particle tracing with camera connections; Arvo and Kirk 1990, Veach 1997 §10.2's t = 1):
//! each light subpath vertex is joined to a sampled lens point and splatted to the pixel it projects to.
//! Unweighted: the strategies (s, 1) alone estimate every path except those the camera sees through a
//! specular chain only.
use super::bdpt::vertex::Vertex;
use super::bdpt::{connect, subpath};
use super::{IntegratorSettings, ThreadState};
use crate::math::Rgb;
use crate::sampling::Sampler;
use crate::scene::Scene;
use crate::stats::Estimator;
use glam::Vec3;

/// Traces one light path and splats its camera connections.
pub fn sample(
    scene: &Scene,
    settings: &IntegratorSettings,
    sampler: &mut Sampler,
    ts: &mut ThreadState,
) {
    let mut buf = std::mem::take(&mut ts.bdpt);
    subpath::light_subpath(
        scene,
        settings.max_depth,
        settings.rr_depth,
        sampler,
        &mut buf.light,
        ts,
    );
    ts.light_paths += 1;
    let record = ts.aux.enabled();
    // s = 1 (t = 1) is the path of one segment, the emitter seen directly: left out by hide_emitters
    let s_min = if settings.hide_emitters { 2 } else { 1 };
    // the lens point each connection samples (not needed here: light tracing takes no MIS weight)
    let mut lens = Vertex::camera(Vec3::ZERO, Vec3::ZERO, Rgb::ZERO, 0.0);
    for s in s_min..=buf.light.len() {
        if let Some(conn) = connect::connect_into(
            scene,
            &buf.light,
            &buf.cam,
            s,
            1,
            sampler,
            &mut ts.rays,
            &mut lens,
        ) {
            let r = conn
                .raster
                .expect("t = 1 connections carry a raster position");
            if ts.splat(Estimator::Strategy { s: s as u32, t: 1 }, r, conn.c) && record {
                let i = ts.pixel_index(r);
                ts.aux.record_strategy(s as u32, 1, i, conn.c, 1.0);
            }
        }
    }
    ts.bdpt = buf;
}
