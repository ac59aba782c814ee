//! One module per command: each reads like the pipeline it runs, over the shared parts
//! (`inputs`, `lighting`, `outputs`, `stages`, `report`).

pub mod asset;
pub mod balls;
pub mod delight;
pub mod hdr;
pub mod prefilter;
pub mod probe;
pub mod raster;
pub mod relight;
pub mod render;
pub mod visibility;
