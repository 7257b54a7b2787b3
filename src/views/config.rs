//! The `[views]` section of a pipeline file.

use std::path::PathBuf;

use serde::{Deserialize, Serialize};

/// Where 4-images come from and how they are cropped.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct ViewConfig {
    /// `synthetic` (rendered from OSM) or `streetlearn` (imported panoramas).
    pub source: String,
    /// The StreetLearn folder, for `source = "streetlearn"`.
    pub streetlearn: Option<PathBuf>,
    /// Side of each cropped view, pixels (the authors use 128).
    pub view_px: u32,
    /// Horizontal field of view of each view, degrees (the authors use 100).
    pub fov_deg: f64,
    /// Width of the synthetic panoramas, pixels (height is half).
    pub pano_width: u32,
    /// Width StreetLearn panoramas are resampled to before storing, pixels
    /// (height is half); 0 stores the original JPEG bytes untouched.
    pub streetlearn_width: u32,
    /// JPEG quality of stored panoramas, 1–100.
    pub jpeg_quality: u8,
    /// Camera height above the road of the synthetic views, metres.
    pub camera_height_m: f64,
    /// Cell size of the synthetic scene grid, metres.
    pub grid_m: f64,
    /// Farthest distance the synthetic camera draws, metres.
    pub max_range_m: f64,
    /// Seeded domain randomisation of the synthetic views (lighting, colour
    /// jitter, noise, missing/shifted buildings, vehicles).
    pub randomise: bool,
    /// σ of the seeded yaw/pitch/FOV jitter of training crops, degrees
    /// (the authors use 10); read by the training stage.
    pub jitter_deg: f64,
}

impl Default for ViewConfig {
    fn default() -> Self {
        ViewConfig {
            source: "synthetic".into(),
            streetlearn: None,
            view_px: 128,
            fov_deg: 100.0,
            pano_width: 512,
            streetlearn_width: 832,
            jpeg_quality: 90,
            camera_height_m: 2.5,
            grid_m: 1.0,
            max_range_m: 150.0,
            randomise: true,
            jitter_deg: 10.0,
        }
    }
}

impl ViewConfig {
    /// The crop settings of this section.
    pub fn crop_spec(&self) -> crate::views::crop::CropSpec {
        crate::views::crop::CropSpec {
            view_px: self.view_px,
            fov_deg: self.fov_deg,
        }
    }
}
