//! Ingest throughput: `read_extract` on every extract of `$YAH_SHARED/osm`
//! (and the embedded Helsinki default), in MB/s and in elements/s.
//! The large-file comparison with osmium-tool and pyosmium is
//! `scripts/bench_ingest.sh`.

use std::path::PathBuf;
use std::time::Duration;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use yah::osm::read_extract;

fn extracts() -> Vec<PathBuf> {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let shared = std::env::var_os("YAH_SHARED")
        .map(PathBuf::from)
        .unwrap_or_else(|| root.join("../shared"))
        .join("osm");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&shared)
        .map(|d| {
            d.filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| p.to_string_lossy().ends_with(".osm.pbf"))
                .collect()
        })
        .unwrap_or_else(|_| {
            eprintln!(
                "\n*** WARNING: {} missing: benchmarking Helsinki only ***\n",
                shared.display()
            );
            Vec::new()
        });
    files.sort();
    let helsinki = root.join("data/Helsinki.osm.pbf");
    if helsinki.exists() {
        files.push(helsinki);
    }
    files
}

fn ingest(c: &mut Criterion) {
    for (unit, group_name) in [("bytes", "ingest_MB"), ("elements", "ingest_elements")] {
        let mut g = c.benchmark_group(group_name);
        g.sample_size(10)
            .warm_up_time(Duration::from_secs(1))
            .measurement_time(Duration::from_secs(3));
        for path in extracts() {
            let name = path.file_name().unwrap().to_string_lossy().into_owned();
            let stats = read_extract(&path).expect("readable extract").stats;
            g.throughput(if unit == "bytes" {
                Throughput::Bytes(stats.bytes)
            } else {
                Throughput::Elements(stats.elements_decoded)
            });
            g.bench_function(&name, |b| b.iter(|| read_extract(&path).unwrap()));
        }
        g.finish();
    }
}

criterion_group!(benches, ingest);
criterion_main!(benches);
