//! The whole evaluation on a small synthetic area exported in the golden
//! layout (graph, simulated routes, descriptors): it reads back, simulates
//! routes that obey the rules, writes every result, figure and the HTML
//! page, and the page renders in headless Chromium.

use std::path::Path;
use std::process::Command;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use yah::localise::golden::{AreaGraph, GoldenArea, Location, write_graph};
use yah::localise::npy::{encode_npy_f32, encode_npy_u8};
use yah::localise::simulate::{simulate_routes, write_routes};

/// A 10×10 block of two-way streets: one location per (node, heading), with
/// successors straight on and, at every fourth node, also right (sparse
/// branching, like real location graphs). Row 0 is highway.
fn grid_area() -> AreaGraph {
    let n = 10i32;
    let dirs = [(0, 1, 0), (1, 0, 90), (0, -1, 180), (-1, 0, 270)];
    let id = |x: i32, y: i32, d: usize| ((y * n + x) * 4 + d as i32) as u32;
    let mut locations = Vec::new();
    let mut succ = Vec::new();
    for y in 0..n {
        for x in 0..n {
            for (d, &(_, _, yaw)) in dirs.iter().enumerate() {
                locations.push(Location {
                    yaw_deg: yaw,
                    highway: y == 0 && d % 2 == 1,
                    lat_lon: None,
                });
                let (dx, dy, _) = dirs[d];
                let (nx, ny) = (x + dx, y + dy);
                let mut s = Vec::new();
                if (0..n).contains(&nx) && (0..n).contains(&ny) {
                    s.push(id(nx, ny, d));
                    if (nx + 2 * ny) % 4 == 0 {
                        s.push(id(nx, ny, (d + 1) % 4));
                    }
                }
                succ.push(s);
            }
        }
    }
    AreaGraph::new(locations, &succ)
}

fn write_area(dir: &Path) -> AreaGraph {
    let graph = grid_area();
    write_graph(dir, &graph).unwrap();
    let routes = simulate_routes(&graph, 40, 8, 7).unwrap();
    write_routes(dir, &graph, &routes).unwrap();
    let n = graph.len();
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    for scale in ["s1", "s2"] {
        let map: Vec<f32> = (0..n * 8).map(|_| rng.random_range(-1.0..1.0)).collect();
        let image: Vec<f32> = map
            .iter()
            .map(|v| v + rng.random_range(-0.6..0.6))
            .collect();
        std::fs::write(
            dir.join(format!("es_{scale}_map.npy")),
            encode_npy_f32(n, 8, &map),
        )
        .unwrap();
        std::fs::write(
            dir.join(format!("es_{scale}_image.npy")),
            encode_npy_f32(n, 8, &image),
        )
        .unwrap();
    }
    let bits: Vec<u8> = (0..n * 4).map(|_| rng.random_range(0..2)).collect();
    let noisy: Vec<u8> = bits
        .iter()
        .map(|&b| if rng.random_bool(0.1) { 1 - b } else { b })
        .collect();
    std::fs::write(dir.join("bsd_map.npy"), encode_npy_u8(n, 4, &bits)).unwrap();
    std::fs::write(
        dir.join("bsd_image_resnet18.npy"),
        encode_npy_u8(n, 4, &noisy),
    )
    .unwrap();
    graph
}

#[test]
fn simulated_routes_follow_the_rules_and_read_back() {
    let dir = tempfile::tempdir().unwrap();
    let graph = write_area(dir.path());
    let area = GoldenArea::read(dir.path()).unwrap();
    assert_eq!(area.graph, graph);
    assert_eq!(area.routes.routes.len(), 40);
    let mut seen = std::collections::HashSet::new();
    for r in &area.routes.routes {
        assert!(seen.insert(r.clone()), "duplicate route");
        let mut visited = std::collections::HashSet::new();
        for (i, &v) in r.iter().enumerate() {
            assert!(
                !graph.locations[v as usize].highway,
                "route enters a highway location"
            );
            assert!(visited.insert(v), "route revisits {v}");
            if i > 0 {
                assert!(graph.has_edge(r[i - 1], v));
            }
        }
    }
    // Turn files equal the README formula on the yaw.
    let t = area.turns(30).unwrap();
    for (r, bits) in area.routes.routes.iter().zip(&t.bits) {
        for (w, &b) in r.windows(2).zip(bits) {
            assert_eq!(b, graph.turn_bit(w[0], w[1], 30.0));
        }
    }
    // Same seed, same bytes.
    let again = tempfile::tempdir().unwrap();
    write_area(again.path());
    for f in [
        "test_routes.csv",
        "test_turns_30.csv",
        "metadata.csv",
        "edges.csv",
    ] {
        assert_eq!(
            std::fs::read(dir.path().join(f)).unwrap(),
            std::fs::read(again.path().join(f)).unwrap(),
            "{f} differs between runs"
        );
    }
}

#[test]
fn report_is_written_and_renders_in_chromium() {
    let area = tempfile::tempdir().unwrap();
    write_area(area.path());
    let out = tempfile::tempdir().unwrap();
    let page = yah::eval::report::evaluate_area(area.path(), out.path()).unwrap();
    let html = std::fs::read_to_string(&page).unwrap();
    for f in [
        "result_curves.csv",
        "summary.json",
        "difference_score.csv",
        "embedding_s1_recall.csv",
    ] {
        assert!(out.path().join(f).is_file(), "{f} missing");
    }
    for fig in [
        "recall_curves",
        "accuracy_top1",
        "accuracy_top5",
        "culling",
        "difference_score",
        "improved",
    ] {
        assert!(
            html.contains(&format!("{fig}.png")),
            "{fig} not on the page"
        );
        let png = image::open(out.path().join("report").join(format!("{fig}.png")))
            .unwrap()
            .to_rgb8();
        let first = *png.get_pixel(0, 0);
        assert!(
            png.pixels().filter(|p| **p != first).count() > 1000,
            "{fig}.png looks blank"
        );
    }
    assert!(html.contains("fused_s1s2_keep100") && html.contains("turns_only_turns30_keep100"));

    let chromium = ["chromium", "chromium-browser"].into_iter().find(|c| {
        Command::new(c)
            .arg("--version")
            .output()
            .is_ok_and(|o| o.status.success())
    });
    let Some(chromium) = chromium else {
        let msg = "chromium not found: apt-get install -y chromium";
        if std::env::var("CI").is_ok_and(|v| v == "true") {
            panic!("{msg}");
        }
        eprintln!("\n!!!!!!!! SKIPPED screenshot: {msg} !!!!!!!!\n");
        return;
    };
    let shot = std::env::var_os("YAH_SCREENSHOT")
        .map(std::path::PathBuf::from)
        .unwrap_or_else(|| out.path().join("screenshot.png"));
    let status = Command::new(chromium)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--hide-scrollbars",
        ])
        .arg(format!("--screenshot={}", shot.display()))
        .arg("--window-size=1500,2600")
        .arg(format!("file://{}", page.display()))
        .output()
        .unwrap();
    assert!(
        shot.is_file(),
        "no screenshot: {}",
        String::from_utf8_lossy(&status.stderr)
    );
    let img = image::open(&shot).unwrap().to_rgb8();
    assert_eq!(img.dimensions(), (1500, 2600));
    let dark = img
        .pixels()
        .filter(|p| p.0.iter().all(|&c| c < 100))
        .count();
    assert!(dark > 2000, "the screenshot shows no text or figures");
}
