//! veach: a physically based renderer built around a bidirectional path tracer with multiple importance
//! sampling (Veach 1997). Layers, bottom to top: `math`, `sampling` → `geometry` → `bsdf`, `light`, `camera`,
//! `film` → `scene` → `integrators` → `render` → `scene_file` (and the CLI in `main.rs`).

pub mod bsdf;
pub mod camera;
pub mod cli;
pub mod film;
pub mod geometry;
pub mod integrators;
pub mod light;
pub mod material;
pub mod math;
pub mod metrics;
pub mod plot;
pub mod reference;
pub mod render;
pub mod sampling;
pub mod scene;
pub mod scene_file;
pub mod stats;
pub mod texture;
