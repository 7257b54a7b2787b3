//! The tiles stage end to end on the Helsinki extract with a handful of
//! hand-made locations: rows, resumability, and the contact sheet.

use std::path::{Path, PathBuf};

use arrow::array::{Array, BinaryArray, Float32Array, StringArray, UInt32Array};
use yah::graph::{Bsd, Location, write_locations};
use yah::osm::RoadClass;
use yah::render::cmd::{TilesArgs, run_tiles};
use yah::shards::read_batches;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn location(id: u32, lat: f64, lon: f64, heading_deg: f32) -> Location {
    Location {
        id,
        lat,
        lon,
        x: 0.0,
        y: 0.0,
        heading_deg,
        road_class: RoadClass::Residential,
        is_tunnel: false,
        is_bridge: false,
        is_motorway: false,
        junction_ahead_m: None,
        junction_behind_m: None,
        bsd: [Bsd::default(); 2],
        area: None,
    }
}

fn setup(dir: &Path) -> Option<PathBuf> {
    let pbf = root().join("data/Helsinki.osm.pbf");
    if !pbf.exists() {
        assert!(
            std::env::var("CI").as_deref() != Ok("true"),
            "{} missing",
            pbf.display()
        );
        eprintln!("WARNING: {} missing; skipping", pbf.display());
        return None;
    }
    let locs: Vec<Location> = (0..5)
        .map(|i| location(i, 60.1680 + 0.0005 * i as f64, 24.9450, 45.0 * i as f32))
        .collect();
    write_locations(&dir.join("locations.parquet"), &locs, &[]).unwrap();
    let pipeline = dir.join("p.toml");
    std::fs::write(
        &pipeline,
        format!(
            "[dataset]\nname = \"t\"\nosm = \"{}\"\nout = \"{}\"\nshard_size = 2\n\n[tiles]\nstyle = \"{}\"\n",
            pbf.display(),
            dir.display(),
            root().join("styles/carto.toml").display()
        ),
    )
    .unwrap();
    Some(pipeline)
}

#[test]
fn tiles_stage_writes_every_location_at_both_scales_and_resumes() {
    let dir = tempfile::tempdir().unwrap();
    let Some(pipeline) = setup(dir.path()) else {
        return;
    };
    let args = || TilesArgs {
        pipeline: pipeline.clone(),
        shard: None,
        preview: None,
    };
    run_tiles(args()).unwrap();
    let batches = read_batches(dir.path(), "tiles").unwrap();
    assert_eq!(batches.len(), 3, "5 locations in shards of 2");
    let mut rows = Vec::new();
    for b in &batches {
        let col = |n: &str| b.column_by_name(n).unwrap().clone();
        let ids = col("location_id");
        let ids = ids.as_any().downcast_ref::<UInt32Array>().unwrap();
        let scale = col("scale");
        let scale = scale.as_any().downcast_ref::<StringArray>().unwrap();
        let m = col("metres_across");
        let m = m.as_any().downcast_ref::<Float32Array>().unwrap();
        let h = col("heading_deg");
        let h = h.as_any().downcast_ref::<Float32Array>().unwrap();
        let png = col("png");
        let png = png.as_any().downcast_ref::<BinaryArray>().unwrap();
        for i in 0..b.num_rows() {
            let img = yah::render::encode::decode_png(png.value(i)).unwrap();
            assert_eq!(img.dimensions(), (256, 256));
            rows.push((
                ids.value(i),
                scale.value(i).to_string(),
                m.value(i),
                h.value(i),
            ));
        }
    }
    assert_eq!(rows.len(), 10);
    for (k, (id, scale, m, h)) in rows.iter().enumerate() {
        assert_eq!(*id, k as u32 / 2);
        let (name, metres) = if k % 2 == 0 {
            ("s1", 152.87)
        } else {
            ("s2", 76.44)
        };
        assert_eq!((scale.as_str(), *m), (name, metres));
        assert_eq!(*h, 45.0 * *id as f32);
    }
    // A rerun reuses every shard and leaves the bytes alone.
    let first = std::fs::read(dir.path().join("tiles-00001.parquet")).unwrap();
    let t = std::fs::metadata(dir.path().join("tiles-00001.parquet"))
        .unwrap()
        .modified()
        .unwrap();
    run_tiles(args()).unwrap();
    let p = dir.path().join("tiles-00001.parquet");
    assert_eq!(std::fs::metadata(&p).unwrap().modified().unwrap(), t);
    // A deleted shard is rebuilt identically.
    std::fs::remove_file(&p).unwrap();
    run_tiles(args()).unwrap();
    assert_eq!(std::fs::read(&p).unwrap(), first);
}

#[test]
fn preview_writes_a_contact_sheet() {
    let dir = tempfile::tempdir().unwrap();
    let Some(pipeline) = setup(dir.path()) else {
        return;
    };
    run_tiles(TilesArgs {
        pipeline,
        shard: None,
        preview: Some(3),
    })
    .unwrap();
    let sheet = image::open(dir.path().join("tiles-preview.png")).unwrap();
    // 3 rows × 3 columns of 256 px tiles with 4 px gaps.
    assert_eq!((sheet.width(), sheet.height()), (3 * 256 + 16, 3 * 260 + 4));
}
