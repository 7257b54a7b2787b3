//! Cropping geometry and the StreetLearn heading convention.

use image::{Rgb, RgbImage};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use yah::graph::Direction;
use yah::views::table::{ViewRecord, encode_jpeg};
use yah::views::{CropSpec, Cropper, Jitter, View, four_image};

const W: u32 = 1024;
const H: u32 = 512;

/// A black panorama with a white dot (3×3) at `azimuth_deg` right of the
/// centre column, on the horizon.
fn dot_at(azimuth_deg: f64) -> RgbImage {
    let mut p = RgbImage::new(W, H);
    let u = ((azimuth_deg / 360.0 + 0.5) * W as f64 - 0.5).round() as i64;
    for du in -1..=1 {
        for dv in -1..=1 {
            let x = (u + du).rem_euclid(W as i64) as u32;
            p.put_pixel(x, (H as i64 / 2 - 1 + dv) as u32, Rgb([255, 255, 255]));
        }
    }
    p
}

/// The (column, row) of the brightest pixel of a view and its value.
fn brightest(v: &RgbImage) -> ((u32, u32), u8) {
    let (mut best, mut at) = (0u8, (0, 0));
    for (x, y, p) in v.enumerate_pixels() {
        if p[0] > best {
            best = p[0];
            at = (x, y);
        }
    }
    (at, best)
}

/// Where a ray at `az` degrees right of a view's centre lands: column
/// 63.5 + f·tan(az), with f = 64 / tan(50°).
fn expected_column(az: f64) -> f64 {
    let f = 64.0 / 50f64.to_radians().tan();
    63.5 + f * az.to_radians().tan()
}

#[test]
fn a_marker_at_a_known_yaw_lands_in_the_expected_view_and_pixel() {
    let spec = CropSpec::default();
    // (marker azimuth, view it must land in, azimuth within that view)
    let cases = [
        (30.0, View::Front, 30.0),
        (-70.0, View::Left, 20.0),
        (100.0, View::Right, 10.0),
        (-150.0, View::Back, 30.0),
        (180.0, View::Back, 0.0),
    ];
    for (az, view, within) in cases {
        let four = four_image(&dot_at(az), spec, Direction::Forward, Jitter::NONE);
        for v in View::ALL {
            let ((x, y), b) = brightest(four.view(v));
            if v == view {
                assert!(b > 100, "marker at {az}° missing from {v:?}");
                assert!(
                    (x as f64 - expected_column(within)).abs() <= 1.0,
                    "marker at {az}°: column {x} in {v:?}, expected {:.1}",
                    expected_column(within)
                );
                assert!((63..=64).contains(&y), "marker on the horizon, row {y}");
            } else {
                assert!(b < 20, "marker at {az}° leaked into {v:?} ({b} at {x},{y})");
            }
        }
    }
}

#[test]
fn travelling_backward_is_the_panorama_cropped_180_degrees_further_round() {
    let spec = CropSpec::default();
    let pano = dot_at(25.0);
    let fwd = four_image(&pano, spec, Direction::Forward, Jitter::NONE);
    let bwd = four_image(&pano, spec, Direction::Backward, Jitter::NONE);
    assert_eq!(bwd.view(View::Front), fwd.view(View::Back));
    assert_eq!(bwd.view(View::Back), fwd.view(View::Front));
    assert_eq!(bwd.view(View::Left), fwd.view(View::Right));
    assert_eq!(bwd.view(View::Right), fwd.view(View::Left));
}

#[test]
fn yaw_jitter_turns_the_rig_and_is_seeded() {
    let spec = CropSpec::default();
    let j = Jitter {
        yaw_deg: 10.0,
        ..Jitter::NONE
    };
    // Turning the rig 10° right moves a marker at 30° to 20° in the view.
    let four = four_image(&dot_at(30.0), spec, Direction::Forward, j);
    let ((x, _), _) = brightest(four.view(View::Front));
    assert!(
        (x as f64 - expected_column(20.0)).abs() <= 1.0,
        "column {x}"
    );
    let a = Jitter::sample(&mut ChaCha8Rng::seed_from_u64(3), 10.0);
    let b = Jitter::sample(&mut ChaCha8Rng::seed_from_u64(3), 10.0);
    let c = Jitter::sample(&mut ChaCha8Rng::seed_from_u64(4), 10.0);
    assert_eq!(a, b);
    assert_ne!(a, c);
    // Pitching up moves a horizon marker down the view.
    let up = Jitter {
        pitch_deg: 15.0,
        ..Jitter::NONE
    };
    let four = four_image(&dot_at(0.0), spec, Direction::Forward, up);
    let ((_, y), _) = brightest(four.view(View::Front));
    let f = 64.0 / 50f64.to_radians().tan();
    let want = 63.5 + f * 15f64.to_radians().tan();
    assert!(
        (y as f64 - want).abs() <= 1.0,
        "row {y}, expected {want:.1}"
    );
}

#[test]
fn a_marked_centre_column_gives_a_marked_front_view_whatever_the_yaw() {
    // StreetLearn's convention: the centre column faces the pano's own yaw,
    // so F is cropped at the centre and never rotated by the yaw.
    let (w, h) = (416u32, 208u32);
    let mut pano = RgbImage::from_pixel(w, h, Rgb([20, 20, 20]));
    for y in 0..h {
        for x in (w / 2 - 2)..(w / 2 + 2) {
            pano.put_pixel(x, y, Rgb([250, 0, 0]));
        }
    }
    let jpeg = encode_jpeg(&pano, 95);
    for yaw in [0.0f32, 73.5, 180.0, 251.0, 359.0] {
        let rec = ViewRecord {
            location_id: 0,
            source: "streetlearn".into(),
            pano_id: Some("p".into()),
            heading_deg: yaw,
            width: w,
            height: h,
            jpeg: jpeg.clone(),
        };
        let four = rec
            .four_image(CropSpec::default(), Direction::Forward, Jitter::NONE)
            .unwrap();
        let red = |v: &RgbImage, x: u32| v.get_pixel(x, 64)[0] > 150;
        assert!(
            red(four.view(View::Front), 63) && red(four.view(View::Front), 64),
            "yaw {yaw}"
        );
        for v in [View::Left, View::Right, View::Back] {
            assert!(
                (0..128).all(|x| !red(four.view(v), x)),
                "yaw {yaw}: the centre stripe leaked into {v:?}"
            );
        }
    }
}

#[test]
fn one_cropper_serves_many_panoramas_of_its_size() {
    let c = Cropper::new(CropSpec::default(), W, H, Direction::Forward, Jitter::NONE);
    assert_eq!(c.panorama_size(), (W, H));
    let a = c.crop(&dot_at(0.0));
    let b = four_image(
        &dot_at(0.0),
        CropSpec::default(),
        Direction::Forward,
        Jitter::NONE,
    );
    assert_eq!(a, b);
}
