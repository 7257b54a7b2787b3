//! The one-screen summary of an extract's features (`yah osm`).

use std::fmt::Write;
use std::path::Path;

use super::features::{AreaClass, Extract, RoadClass};

/// Counts per road class, buildings, areas per class (coastline sea apart),
/// railways, trees, clipped ways and timing, as printable lines.
pub fn summary(path: &Path, ex: &Extract, secs: f64) -> String {
    let s = &ex.stats;
    let mut o = String::new();
    let mb = s.bytes as f64 / 1e6;
    let _ = writeln!(
        o,
        "{}: {:.1} MB read in {:.3} s ({:.1} MB/s, {:.2} M elements/s)",
        path.display(),
        mb,
        secs,
        mb / secs.max(1e-9),
        s.elements_decoded as f64 / 1e6 / secs.max(1e-9)
    );
    let _ = writeln!(
        o,
        "  bbox lat {:.4}..{:.4} lon {:.4}..{:.4}; frame centre {:.5}, {:.5}",
        ex.bbox[0], ex.bbox[2], ex.bbox[1], ex.bbox[3], ex.frame.lat0, ex.frame.lon0
    );
    let _ = writeln!(
        o,
        "  elements: {} nodes, {} ways, {} relations ({} duplicates skipped)",
        s.nodes, s.ways, s.relations, s.duplicates
    );
    let _ = write!(o, "  roads ({} pieces):", ex.roads.len());
    for class in RoadClass::ALL {
        let n = ex.roads.iter().filter(|r| r.class == class).count();
        if n > 0 {
            let _ = write!(o, " {}={n}", class.as_str());
        }
    }
    let _ = writeln!(o);
    let rel = ex.buildings.iter().filter(|b| b.is_relation).count();
    let _ = writeln!(
        o,
        "  buildings: {} ({} ways + {} multipolygons), {} with height, {} with levels",
        ex.buildings.len(),
        ex.buildings.len() - rel,
        rel,
        ex.buildings.iter().filter(|b| b.height_m.is_some()).count(),
        ex.buildings.iter().filter(|b| b.levels.is_some()).count()
    );
    let _ = write!(o, "  areas ({}):", ex.areas.len());
    for class in AreaClass::ALL {
        let n = ex.areas.iter().filter(|a| a.class == class).count();
        if n > 0 {
            let _ = write!(o, " {class:?}={n}");
        }
    }
    let sea = ex.areas.iter().filter(|a| a.osm_id == 0).count();
    let _ = writeln!(
        o,
        " (of the water, {sea} sea polygons from {} coastline ways)",
        s.coastline_ways
    );
    let _ = writeln!(
        o,
        "  railways: {}; trees: {}",
        ex.railways.len(),
        ex.trees.len()
    );
    let _ = writeln!(
        o,
        "  clipped: {} ways cut at {} missing node refs (drivable: {} ways, {} refs); {} polygons dropped; {} broken multipolygons; {} coastline problems",
        s.ways_clipped,
        s.missing_node_refs,
        s.drivable_ways_clipped,
        s.drivable_missing_node_refs,
        s.polygons_dropped,
        s.broken_multipolygons,
        s.coastline_problems
    );
    o
}
