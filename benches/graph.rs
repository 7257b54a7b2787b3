//! Graph-stage benchmarks on every extract in `$YAH_SHARED/osm` (default
//! `../shared/osm`) and the embedded default `data/Helsinki.osm.pbf`:
//!
//! - `graph_build/<file>`: `LocationGraph::build` (with the pipeline's
//!   default settings and one 5,000-location test area at the centre) from
//!   an extract already in memory, in locations/s;
//! - `graph_end_to_end/<file>`: `read_extract` + build + writing the three
//!   files, in MB/s of PBF. The target is under 1 s per shared extract on
//!   2 cores (`RAYON_NUM_THREADS=2`).

use std::path::PathBuf;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use yah::graph::{GraphConfig, LocationGraph, write_graph};
use yah::pipeline::TestAreaSpec;

fn extracts() -> Vec<PathBuf> {
    let shared = std::env::var_os("YAH_SHARED")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared"))
        .join("osm");
    let mut v: Vec<PathBuf> = std::fs::read_dir(&shared)
        .map(|d| {
            d.filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| p.to_string_lossy().ends_with(".osm.pbf"))
                .collect()
        })
        .unwrap_or_default();
    if v.is_empty() {
        eprintln!(
            "\n*** WARNING: no extracts in {}: benchmarking Helsinki only ***\n",
            shared.display()
        );
    }
    v.sort();
    let helsinki = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("data/Helsinki.osm.pbf");
    if helsinki.exists() {
        v.push(helsinki);
    }
    v
}

/// One test area of 5,000 locations at the extract's centre.
fn centre_area(e: &yah::osm::Extract) -> Vec<TestAreaSpec> {
    vec![TestAreaSpec {
        name: "centre".into(),
        lat: e.frame.lat0,
        lon: e.frame.lon0,
        size: 5000,
    }]
}

fn bench(c: &mut Criterion) {
    let cfg = GraphConfig::default();
    for path in extracts() {
        let name = path
            .file_name()
            .unwrap()
            .to_string_lossy()
            .replace(".osm.pbf", "");
        let bytes = std::fs::metadata(&path).unwrap().len();
        let extract = yah::osm::read_extract(&path).unwrap();
        let areas = centre_area(&extract);
        let n = LocationGraph::build(&extract, &cfg, &areas)
            .unwrap()
            .locations
            .len();
        let mut g = c.benchmark_group("graph_build");
        g.sample_size(10).throughput(Throughput::Elements(n as u64));
        g.bench_function(&name, |b| {
            b.iter(|| LocationGraph::build(&extract, &cfg, &areas).unwrap())
        });
        g.finish();
        let out = tempfile::tempdir().unwrap();
        let mut g = c.benchmark_group("graph_end_to_end");
        g.sample_size(10).throughput(Throughput::Bytes(bytes));
        g.bench_function(&name, |b| {
            b.iter(|| {
                let e = yah::osm::read_extract(&path).unwrap();
                let graph = LocationGraph::build(&e, &cfg, &centre_area(&e)).unwrap();
                write_graph(out.path(), &graph, &[], &cfg, &[]).unwrap();
            })
        });
        g.finish();
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
