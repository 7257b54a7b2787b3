//! Stage 4: ground-level 4-images (front, left, right, back), from StreetLearn
//! panoramas or from the synthetic street-view renderer.
//!
//! - [`crop`]: equirectangular panorama → the four 128 px, 100° views, with
//!   the StreetLearn heading convention (the centre column faces the
//!   heading; never rotate by it again) and seeded jitter.
//! - [`synth`]: the synthetic street view, ray-cast from OSM. **A stand-in
//!   for testing and teaching, not a claim about real imagery** (see there).
//! - [`streetlearn`]: StreetLearn JPEGs for the locations `yah graph
//!   --streetlearn` imported.
//! - [`table`]: the `views` shard rows: one panorama JPEG per location, and
//!   why (forward and reverse 4-images and jitter from one row).
//! - [`stage`], [`cmd`] and [`preview`]: `yah views` and its contact sheet.

pub mod cmd;
pub mod config;
pub mod crop;
pub mod error;
pub mod fixture;
pub mod preview;
pub mod random;
pub mod stage;
pub mod streetlearn;
pub mod synth;
pub mod table;

pub use config::ViewConfig;
pub use crop::{CropSpec, Cropper, FourImage, Jitter, View, four_image};
pub use error::ViewsError;
pub use table::{ViewRecord, read_records};
