//! Unidirectional path tracing (Kajiya 1986) with next-event estimation; the two ways of reaching an emitter
//! at each vertex (BSDF sampling, light sampling) are combined by MIS (Veach 1997, §9.2). In BDPT terms it
//! uses the strategies s = 0 and s = 1 only.
use super::roulette::{self, EtaScale};
use super::{direct, IntegratorSettings, ThreadState};
use crate::bsdf::TransportMode;
use crate::math::{Ray, Rgb};
use crate::sampling::{MisHeuristic, Sampler};
use crate::scene::Scene;
use crate::stats::Estimator;
use glam::{Vec2, Vec3};

/// One camera sample of pixel (px, py).
pub fn sample(
    scene: &Scene,
    settings: &IntegratorSettings,
    px: u32,
    py: u32,
    sampler: &mut Sampler,
    ts: &mut ThreadState,
) -> Rgb {
    let raster = Vec2::new(px as f32, py as f32) + sampler.next_2d();
    let ray = scene.camera.generate_ray(raster, sampler.next_2d());
    let pixel = (py * scene.camera.width + px) as usize;
    li(scene, settings, ray, sampler, ts, pixel)
}

/// Radiance arriving along `ray` (camera rays carry weight 1), estimated with at most `max_depth` segments.
/// MIS uses `settings.mis`; the CLI defaults the path tracer to [`DEFAULT_MIS`], the power heuristic
/// (Veach's recommendation for combining two strategies).
pub fn li(
    scene: &Scene,
    settings: &IntegratorSettings,
    mut ray: Ray,
    sampler: &mut Sampler,
    ts: &mut ThreadState,
    pixel: usize,
) -> Rgb {
    let mis = settings.mis;
    let mut l = Rgb::ZERO;
    let mut beta = Rgb::ONE;
    // η² of the refractions so far, for the roulette (see [`roulette`])
    let mut eta_scale = EtaScale::ONE;
    // density (solid angle) of the last BSDF sample and whether it was a delta lobe; the camera ray counts as
    // delta: only BSDF sampling can see an emitter directly.
    let mut prev_pdf = 0.0f32;
    let mut prev_delta = true;
    let mut prev_p = ray.o;
    let record = ts.aux.enabled();
    // Trace lines are built only when tracing, by `move` closures holding copies of what they print: a
    // closure borrowing a record (the light sample, the BSDF sample) would take its address, which keeps
    // the record in memory and copies it there with loads wider than its stores (store-to-load forwarding
    // stalls; benches/README.md, branch `path4`).
    let tracing = ts.trace.is_some();
    for segments in 1..=settings.max_depth {
        ts.rays += 1;
        // borrowed where `intersect` wrote it, not moved out of the Option (a copy, and a stall on its loads)
        let hit = scene.intersect(&ray);
        let Some(si) = &hit else {
            // escaped: the environment's radiance, MIS-weighted against next-event estimation
            let hidden = segments == 1 && settings.hide_emitters;
            if let (Some(env), false) = (scene.environment, hidden) {
                let le = scene.lights[env as usize].radiance_from(ray.d);
                if le != Rgb::ZERO {
                    let w = if prev_delta {
                        1.0
                    } else {
                        let p_light =
                            direct::pdf_light(scene, env, prev_p, prev_p + ray.d, Vec3::ZERO);
                        mis.weight2(prev_pdf, p_light)
                    };
                    if let Some(c) = ts.admit(Estimator::PathEnvironment, beta * le * w) {
                        l += c;
                        if record {
                            ts.aux.record_depth(segments, pixel, c);
                        }
                    }
                }
            }
            break;
        };
        let wo = -ray.d;
        if tracing {
            ts.trace(move || {
                format!(
                    "segment {segments}: hit shape {} at p={:.5} ng={:.4} ns={:.4} t={:.5}, beta={:.5}",
                    scene.shapes[si.shape as usize].name, si.p, si.ng, si.shading.n, si.t, beta
                )
            });
        }
        let hidden = segments == 1 && settings.hide_emitters;
        if let (Some(light), false) = (si.light, hidden) {
            let le = scene.lights[light as usize].le(si.ng, wo);
            if le != Rgb::ZERO {
                let w = if prev_delta {
                    1.0
                } else {
                    let p_light = direct::pdf_light(scene, light, prev_p, si.p, si.ng);
                    mis.weight2(prev_pdf, p_light)
                };
                let c = beta * le * w;
                if tracing {
                    ts.trace(move || format!("  emission Le={le:.5} MIS weight {w:.5} (bsdf pdf {prev_pdf:.5e}, delta {prev_delta}) -> {c:.5}"));
                }
                if let Some(c) = ts.admit(Estimator::PathEmission, c) {
                    l += c;
                    if record {
                        ts.aux.record_depth(segments, pixel, c);
                    }
                }
            }
        }
        if segments == settings.max_depth {
            break;
        }
        let bsdf = scene.bsdf(si, wo);
        // next-event estimation: a path of segments + 1 segments
        if !bsdf.is_delta() {
            if let Some(ds) = direct::sample_light(scene, si.p, sampler) {
                // f, and the BSDF density once the light point is known to be visible, share one change of
                // frame; a pair that would leak light has f = 0
                let pair = bsdf.pair(wo, ds.ls.wi);
                let f = pair.map_or(Rgb::ZERO, |p| bsdf.eval_pair(&p, TransportMode::Radiance));
                if let (Some(pair), true) = (pair, f != Rgb::ZERO) {
                    ts.rays += 1;
                    if direct::unoccluded(scene, si.p, si.ng, &ds) {
                        let p_light = ds.pdf();
                        let w = if ds.ls.delta {
                            1.0
                        } else {
                            let p_bsdf = bsdf.pdf_pair(&pair, TransportMode::Radiance);
                            mis.weight2(p_light, p_bsdf)
                        };
                        let c = beta * f * bsdf.abs_cos(ds.ls.wi) * ds.ls.li * (w / p_light);
                        if tracing {
                            ts.trace(move || {
                                format!(
                                    "  next event: light {} at {:.5}, pdf {:.5e} (solid angle, incl. choice {:.4}), f={:.5}, MIS weight {w:.5} -> {c:.5}",
                                    ds.light, ds.ls.p, p_light, ds.pmf, f
                                )
                            });
                        }
                        if let Some(c) = ts.admit(Estimator::PathNextEvent, c) {
                            l += c;
                            if record {
                                ts.aux.record_depth(segments + 1, pixel, c);
                            }
                        }
                    }
                }
            }
        }
        let u_lobe = sampler.next_1d();
        let Some(bs) = bsdf.sample_forward(wo, u_lobe, sampler.next_2d(), TransportMode::Radiance)
        else {
            break;
        };
        beta *= bs.weight;
        eta_scale = eta_scale.after(bs.eta, TransportMode::Radiance);
        if tracing {
            ts.trace(move || {
                format!(
                    "  bsdf sample wi={:.4} pdf {:.5e} delta {} weight {:.5}",
                    bs.wi, bs.pdf, bs.delta, bs.weight
                )
            });
        }
        prev_pdf = bs.pdf;
        prev_delta = bs.delta;
        prev_p = si.p;
        if segments >= settings.rr_depth {
            let q = roulette::survival_probability(beta, eta_scale);
            if sampler.next_1d() >= q {
                break;
            }
            beta /= q;
        }
        if beta == Rgb::ZERO {
            break;
        }
        ray = Ray::new(si.spawn_origin(bs.wi), bs.wi, f32::INFINITY);
    }
    l
}

/// The heuristic the path tracer uses unless told otherwise.
pub const DEFAULT_MIS: MisHeuristic = MisHeuristic::Power;
