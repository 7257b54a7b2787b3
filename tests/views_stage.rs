//! The views stage end to end on fixtures: synthetic shards (determinism,
//! resume), StreetLearn ingest and its bad-input errors, and the preview.

use std::path::Path;
use std::sync::Arc;

use arrow::array::{ArrayRef, BinaryArray, Float32Array, StringArray, UInt32Array};
use arrow::datatypes::{DataType, Field, Schema};
use arrow::record_batch::RecordBatch;
use image::{Rgb, RgbImage};
use indicatif::ProgressBar;
use yah::graph::{Direction, Location};
use yah::shards::{ShardPlan, write_shards};
use yah::views::fixture::{location, street_extract, street_locations};
use yah::views::preview::write_preview;
use yah::views::stage::{PanoSource, ViewsRun, fingerprint, write_views};
use yah::views::streetlearn::{PANOS_FILE, read_pano_ids};
use yah::views::synth::scene_for;
use yah::views::table::encode_jpeg;
use yah::views::{CropSpec, Jitter, View, ViewConfig, read_records};

fn files(dir: &Path, prefix: &str) -> Vec<(String, Vec<u8>)> {
    let mut v: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.file_name().unwrap().to_string_lossy().starts_with(prefix))
        .map(|p| {
            (
                p.file_name().unwrap().to_string_lossy().into_owned(),
                std::fs::read(&p).unwrap(),
            )
        })
        .collect();
    v.sort();
    v
}

fn synthetic_run<'a>(
    dir: &Path,
    locs: &'a [Location],
    scene: &'a yah::views::synth::Scene,
    cfg: &'a ViewConfig,
) -> ViewsRun<'a> {
    ViewsRun {
        dir: dir.to_path_buf(),
        locations: locs,
        source: PanoSource::Synthetic(scene),
        cfg,
        seed: 11,
        shard_size: 4,
        fingerprint: fingerprint(&["fixture".into()], cfg, 11),
        part: None,
    }
}

#[test]
fn synthetic_shards_are_byte_identical_with_a_seed_and_resume() {
    let cfg = ViewConfig::default();
    let scene = scene_for(&street_extract(), &cfg, 11);
    let locs = street_locations(10);
    let pb = ProgressBar::hidden();
    let (a, b) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let (m, reused) = write_views(&synthetic_run(a.path(), &locs, &scene, &cfg), &pb).unwrap();
    assert_eq!((m.shards.len(), reused), (3, 0));
    write_views(&synthetic_run(b.path(), &locs, &scene, &cfg), &pb).unwrap();
    assert_eq!(files(a.path(), "views"), files(b.path(), "views"));
    let (_, reused) = write_views(&synthetic_run(a.path(), &locs, &scene, &cfg), &pb).unwrap();
    assert_eq!(reused, 3, "a rerun keeps every complete shard");
    let recs = read_records(a.path(), &[0, 5, 9]).unwrap();
    assert_eq!(
        recs.iter().map(|r| r.location_id).collect::<Vec<_>>(),
        [0, 5, 9]
    );
    for r in &recs {
        assert_eq!(
            (r.source.as_str(), r.width, r.height, r.pano_id.as_deref()),
            ("synthetic", 512, 256, None)
        );
        let four = r
            .four_image(CropSpec::default(), Direction::Backward, Jitter::NONE)
            .unwrap();
        assert_eq!(four.view(View::Left).dimensions(), (128, 128));
    }
}

/// A StreetLearn folder: `panos` JPEGs (416×208, the centre column red)
/// and the graph stage's outputs for them.
fn streetlearn_fixture(dir: &Path, panos: &[&str], write_jpeg: &[bool]) -> Vec<Location> {
    let locs: Vec<Location> = (0..panos.len() as u32)
        .map(|i| location(i, 0.0, i as f64 * 10.0, (i * 70) as f32))
        .collect();
    yah::graph::write_locations(&dir.join("locations.parquet"), &locs, &[]).unwrap();
    write_pano_table(
        &dir.join(PANOS_FILE),
        &(0..panos.len() as u32).collect::<Vec<_>>(),
        panos,
    );
    let mut img = RgbImage::from_pixel(416, 208, Rgb([30, 30, 30]));
    for y in 0..208 {
        for x in 206..210 {
            img.put_pixel(x, y, Rgb([250, 0, 0]));
        }
    }
    let jpeg = encode_jpeg(&img, 95);
    for (p, &write) in panos.iter().zip(write_jpeg) {
        if write {
            std::fs::write(dir.join(format!("{p}.jpg")), &jpeg).unwrap();
        }
    }
    locs
}

fn write_pano_table(path: &Path, ids: &[u32], panos: &[&str]) {
    let schema = Arc::new(Schema::new(vec![
        Field::new("location_id", DataType::UInt32, false),
        Field::new("pano_id", DataType::Utf8, false),
    ]));
    let cols: Vec<ArrayRef> = vec![
        Arc::new(UInt32Array::from_iter_values(ids.iter().copied())),
        Arc::new(StringArray::from_iter_values(panos.iter().copied())),
    ];
    let batch = RecordBatch::try_new(schema.clone(), cols).unwrap();
    yah::store::write_parquet(path, schema, &[batch]).unwrap();
}

fn streetlearn_run<'a>(
    dir: &'a Path,
    locs: &'a [Location],
    ids: &'a [String],
    cfg: &'a ViewConfig,
) -> ViewsRun<'a> {
    ViewsRun {
        dir: dir.to_path_buf(),
        locations: locs,
        source: PanoSource::StreetLearn { dir, pano_ids: ids },
        cfg,
        seed: 1,
        shard_size: 2,
        fingerprint: fingerprint(&[], cfg, 1),
        part: None,
    }
}

#[test]
fn streetlearn_panoramas_are_ingested_unrotated() {
    let d = tempfile::tempdir().unwrap();
    let locs = streetlearn_fixture(d.path(), &["aaa", "bbb", "ccc"], &[true; 3]);
    let ids = read_pano_ids(&d.path().join(PANOS_FILE), locs.len()).unwrap();
    assert_eq!(ids, ["aaa", "bbb", "ccc"]);
    for width in [0, 256] {
        let cfg = ViewConfig {
            streetlearn_width: width,
            ..ViewConfig::default()
        };
        write_views(
            &streetlearn_run(d.path(), &locs, &ids, &cfg),
            &ProgressBar::hidden(),
        )
        .unwrap();
        let recs = read_records(d.path(), &[0, 1, 2]).unwrap();
        for r in &recs {
            assert_eq!(r.source, "streetlearn");
            assert_eq!(
                r.pano_id.as_deref(),
                Some(ids[r.location_id as usize].as_str())
            );
            assert_eq!(r.heading_deg, locs[r.location_id as usize].heading_deg);
            assert_eq!(r.width, if width == 0 { 416 } else { 256 });
            // Whatever the location's yaw, the marked centre is in F.
            let four = r
                .four_image(CropSpec::default(), Direction::Forward, Jitter::NONE)
                .unwrap();
            assert!(
                four.view(View::Front).get_pixel(64, 64)[0] > 150,
                "yaw {}",
                r.heading_deg
            );
            assert!(four.view(View::Left).get_pixel(64, 64)[0] < 80);
        }
        if width == 0 {
            let original = std::fs::read(d.path().join("aaa.jpg")).unwrap();
            assert_eq!(recs[0].jpeg, original, "width 0 keeps the original bytes");
        }
    }
}

#[test]
fn a_missing_jpeg_is_an_error_naming_the_file_and_location() {
    let d = tempfile::tempdir().unwrap();
    let locs = streetlearn_fixture(d.path(), &["aaa", "bbb", "ccc"], &[true, false, true]);
    let ids = read_pano_ids(&d.path().join(PANOS_FILE), locs.len()).unwrap();
    let cfg = ViewConfig::default();
    let e = write_views(
        &streetlearn_run(d.path(), &locs, &ids, &cfg),
        &ProgressBar::hidden(),
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("bbb.jpg") && e.contains("location 1") && e.contains("--streetlearn"),
        "{e}"
    );
}

#[test]
fn unreadable_or_non_equirectangular_jpegs_are_errors() {
    let d = tempfile::tempdir().unwrap();
    let locs = streetlearn_fixture(d.path(), &["aaa", "bbb"], &[true, true]);
    let ids = read_pano_ids(&d.path().join(PANOS_FILE), locs.len()).unwrap();
    let cfg = ViewConfig::default();
    std::fs::write(d.path().join("bbb.jpg"), b"not a jpeg").unwrap();
    let run = streetlearn_run(d.path(), &locs, &ids, &cfg);
    let e = write_views(&run, &ProgressBar::hidden())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("bbb.jpg") && e.contains("location 1") && e.contains("not a readable JPEG"),
        "{e}"
    );
    std::fs::write(
        d.path().join("bbb.jpg"),
        encode_jpeg(&RgbImage::new(300, 200), 90),
    )
    .unwrap();
    let e = write_views(&run, &ProgressBar::hidden())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("bbb.jpg") && e.contains("300×200") && e.contains("twice the height"),
        "{e}"
    );
}

#[test]
fn a_pano_table_that_disagrees_with_the_locations_is_an_error() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path().join(PANOS_FILE);
    write_pano_table(&p, &[0, 7], &["a", "b"]);
    let e = read_pano_ids(&p, 2).unwrap_err().to_string();
    assert!(
        e.contains(PANOS_FILE) && e.contains("location 7") && e.contains("yah graph"),
        "{e}"
    );
    write_pano_table(&p, &[0], &["a"]);
    let e = read_pano_ids(&p, 2).unwrap_err().to_string();
    assert!(e.contains("location 1 has no pano"), "{e}");
    write_pano_table(&p, &[0, 0], &["a", "b"]);
    assert!(
        read_pano_ids(&p, 2)
            .unwrap_err()
            .to_string()
            .contains("listed twice")
    );
}

/// A hand-made tiles set: every location's S1 tile blue, S2 tile yellow.
fn write_tiles(dir: &Path, n: u32) {
    let schema = Arc::new(Schema::new(vec![
        Field::new("location_id", DataType::UInt32, false),
        Field::new("scale", DataType::Utf8, false),
        Field::new("metres_across", DataType::Float32, false),
        Field::new("heading_deg", DataType::Float32, false),
        Field::new("png", DataType::Binary, false),
    ]));
    let png = |c: [u8; 3]| {
        let mut b = std::io::Cursor::new(Vec::new());
        RgbImage::from_pixel(256, 256, Rgb(c))
            .write_to(&mut b, image::ImageFormat::Png)
            .unwrap();
        b.into_inner()
    };
    let (s1, s2) = (png([0, 0, 255]), png([255, 255, 0]));
    let plan = ShardPlan {
        kind: "tiles".into(),
        dir: dir.to_path_buf(),
        n_locations: n,
        shard_size: 100,
        fingerprint: "t".into(),
        part: None,
    };
    write_shards(&plan, schema.clone(), &ProgressBar::hidden(), |ids, _| {
        let ids: Vec<u32> = ids.flat_map(|i| [i, i]).collect();
        let cols: Vec<ArrayRef> = vec![
            Arc::new(UInt32Array::from_iter_values(ids.iter().copied())),
            Arc::new(StringArray::from_iter_values(
                ids.iter()
                    .enumerate()
                    .map(|(k, _)| if k % 2 == 0 { "s1" } else { "s2" }),
            )),
            Arc::new(Float32Array::from_iter_values(
                ids.iter()
                    .enumerate()
                    .map(|(k, _)| if k % 2 == 0 { 152.87 } else { 76.44 }),
            )),
            Arc::new(Float32Array::from_iter_values(ids.iter().map(|_| 0.0))),
            Arc::new(BinaryArray::from_iter_values(ids.iter().enumerate().map(
                |(k, _)| {
                    if k % 2 == 0 {
                        s1.as_slice()
                    } else {
                        s2.as_slice()
                    }
                },
            ))),
        ];
        RecordBatch::try_new(schema.clone(), cols).map_err(|e| e.to_string())
    })
    .unwrap();
}

#[test]
fn the_preview_shows_four_images_beside_their_tiles_when_present() {
    let cfg = ViewConfig::default();
    let scene = scene_for(&street_extract(), &cfg, 11);
    let locs = street_locations(10);
    let d = tempfile::tempdir().unwrap();
    write_views(
        &synthetic_run(d.path(), &locs, &scene, &cfg),
        &ProgressBar::hidden(),
    )
    .unwrap();
    let png = d.path().join("views-preview.png");
    let pv = write_preview(d.path(), &locs, 3, 5, CropSpec::default(), &png).unwrap();
    assert_eq!((pv.location_ids.len(), pv.tiles), (3, false));
    let sheet = image::open(&png).unwrap().into_rgb8();
    assert_eq!(
        sheet.dimensions(),
        (6 + 4 * 128 + 6 + 2 * 128 + 12, 3 * 134 + 6)
    );
    write_tiles(d.path(), locs.len() as u32);
    let again = write_preview(d.path(), &locs, 3, 5, CropSpec::default(), &png).unwrap();
    assert_eq!(again, yah::views::preview::Preview { tiles: true, ..pv });
    let sheet = image::open(&png).unwrap().into_rgb8();
    let (s1_x, s2_x) = (6 + 4 * 128 + 6 + 64, 6 + 4 * 128 + 6 + 134 + 64);
    assert_eq!(sheet.get_pixel(s1_x, 6 + 64).0, [0, 0, 255]);
    assert_eq!(sheet.get_pixel(s2_x, 6 + 64).0, [255, 255, 0]);
}
