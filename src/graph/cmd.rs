//! `yah graph`: the command-line face of the graph stage.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, bail};
use clap::Args;

use super::LocationGraph;
use super::output::{EDGES_FILE, FileRecord, LOCATIONS_FILE, MANIFEST_FILE, write_graph};
use super::streetlearn::{PANOS_FILE, StreetLearn};
use crate::pipeline::{Pipeline, TestAreaSpec};

/// Arguments of `yah graph`.
#[derive(Debug, Args)]
pub struct GraphArgs {
    /// Pipeline file (TOML); the flags below override its values.
    #[arg(long)]
    pub pipeline: Option<PathBuf>,
    /// The OSM extract (.osm.pbf); overrides `[dataset] osm`.
    #[arg(long)]
    pub osm: Option<PathBuf>,
    /// Output directory; overrides `[dataset] out`.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Import StreetLearn panoramas from this directory (nodes.txt,
    /// links.txt) as the locations, instead of sampling the OSM roads; the
    /// extract (--osm) still gives road classes and building gaps.
    #[arg(long, value_name = "DIR")]
    pub streetlearn: Option<PathBuf>,
    /// Distance between consecutive locations along a road, metres (default 10).
    #[arg(long, value_name = "METRES")]
    pub spacing: Option<f64>,
    /// Respect oneway streets (`on`) or allow travel both ways (`off`).
    #[arg(long, value_name = "on|off", value_parser = on_off)]
    pub oneway: Option<bool>,
    /// A directed edge is a turn when |Δheading| exceeds this, degrees (default 30).
    #[arg(long, value_name = "DEGREES")]
    pub turn_threshold: Option<f64>,
    /// BSD: a junction within this distance ahead/behind sets the bit, metres (default 15).
    #[arg(long, value_name = "METRES")]
    pub junction_range: Option<f64>,
    /// BSD: how far to the side a building gap is probed, metres (default 30).
    #[arg(long, value_name = "METRES")]
    pub gap_depth: Option<f64>,
    /// BSD: along-road width of the gap probe, metres (default 10).
    #[arg(long, value_name = "METRES")]
    pub gap_width: Option<f64>,
    /// A test area `NAME:LAT:LON[:SIZE]` (repeatable); replaces the
    /// pipeline's areas. SIZE defaults to 5000 locations.
    #[arg(long = "test-area", value_name = "NAME:LAT:LON[:SIZE]", value_parser = test_area)]
    pub test_areas: Vec<TestAreaSpec>,
    /// Size of every test area, in locations (overrides each area's `size`).
    #[arg(long, value_name = "N")]
    pub test_area_size: Option<usize>,
}

fn on_off(s: &str) -> Result<bool, String> {
    match s {
        "on" | "yes" | "true" => Ok(true),
        "off" | "no" | "false" => Ok(false),
        _ => Err(format!("`{s}`: use `on` or `off`")),
    }
}

fn test_area(s: &str) -> Result<TestAreaSpec, String> {
    let parts: Vec<&str> = s.split(':').collect();
    let num = |v: &str| {
        v.parse::<f64>()
            .map_err(|_| format!("`{v}` is not a number"))
    };
    match parts.as_slice() {
        [name, lat, lon, rest @ ..] if rest.len() <= 1 && !name.is_empty() => Ok(TestAreaSpec {
            name: name.to_string(),
            lat: num(lat)?,
            lon: num(lon)?,
            size: match rest {
                [n] => n
                    .parse()
                    .map_err(|_| format!("size `{n}` is not a count"))?,
                _ => 5000,
            },
        }),
        _ => Err(format!("`{s}`: write NAME:LAT:LON or NAME:LAT:LON:SIZE")),
    }
}

impl GraphArgs {
    /// The effective pipeline: the file's (or defaults), then the flags.
    fn pipeline(&self) -> anyhow::Result<Pipeline> {
        let mut p = match &self.pipeline {
            Some(path) => Pipeline::load(path)?,
            None => Pipeline::default(),
        };
        if let Some(osm) = &self.osm {
            p.dataset.osm = osm.clone();
        }
        if let Some(out) = &self.out {
            p.dataset.out = out.clone();
        } else if self.pipeline.is_none() {
            bail!("no output directory: pass --out DIR (or --pipeline P)");
        }
        if p.dataset.osm.as_os_str().is_empty() {
            bail!("no OSM extract: pass --osm F (or --pipeline P)");
        }
        let g = &mut p.graph;
        g.spacing_m = self.spacing.unwrap_or(g.spacing_m);
        g.respect_oneway = self.oneway.unwrap_or(g.respect_oneway);
        g.turn_threshold_deg = self.turn_threshold.unwrap_or(g.turn_threshold_deg);
        g.bsd.junction_range_m = self.junction_range.unwrap_or(g.bsd.junction_range_m);
        g.bsd.gap_depth_m = self.gap_depth.unwrap_or(g.bsd.gap_depth_m);
        g.bsd.gap_width_m = self.gap_width.unwrap_or(g.bsd.gap_width_m);
        if !self.test_areas.is_empty() {
            p.test_areas = self.test_areas.clone();
        }
        if let Some(n) = self.test_area_size {
            p.test_areas.iter_mut().for_each(|a| a.size = n);
        }
        Ok(p)
    }
}

/// Runs the graph stage.
pub fn run(args: GraphArgs) -> anyhow::Result<()> {
    let t0 = Instant::now();
    let p = args.pipeline()?;
    let osm = &p.dataset.osm;
    let extract = crate::osm::read_extract(osm)?;
    let t_read = t0.elapsed().as_secs_f64();
    let spin = crate::progress::spinner("building graph");
    let mut inputs = vec![FileRecord::of(osm, osm.display().to_string())?];
    let (graph, panos) = match &args.streetlearn {
        None => {
            let g = LocationGraph::build(&extract, &p.graph, &p.test_areas)
                .with_context(|| format!("{}: cannot build the location graph", osm.display()))?;
            (g, None)
        }
        Some(dir) => {
            let sl = StreetLearn::read(dir)?;
            for f in StreetLearn::files(dir) {
                inputs.push(FileRecord::of(&f, f.display().to_string())?);
            }
            let g = sl
                .to_graph(&extract, &p.graph, &p.test_areas)
                .with_context(|| format!("{}: cannot import the panoramas", dir.display()))?;
            (g, Some(sl))
        }
    };
    spin.finish_and_clear();
    let t_graph = t0.elapsed().as_secs_f64() - t_read;
    let out = &p.dataset.out;
    let mut extra = Vec::new();
    if let Some(sl) = &panos {
        sl.write_panos(&out.join(PANOS_FILE))?;
        extra.push(PANOS_FILE);
    }
    write_graph(out, &graph, &inputs, &p, &extra)
        .with_context(|| format!("{}: cannot write the graph", out.display()))?;
    let t_all = t0.elapsed().as_secs_f64();
    if crate::progress::verbosity() >= 0 {
        let source = args.streetlearn.as_deref();
        print!(
            "{}",
            summary(&p, source, &graph, out, [t_read, t_graph, t_all])
        );
    }
    Ok(())
}

/// The one-screen summary of a built graph.
pub fn summary(
    p: &Pipeline,
    streetlearn: Option<&Path>,
    g: &LocationGraph,
    out: &Path,
    [t_read, t_graph, t_all]: [f64; 3],
) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let turns = g.edges.iter().filter(|e| e.turn).count();
    let _ = writeln!(s, "yah graph: {}", p.dataset.osm.display());
    match streetlearn {
        Some(d) => {
            let _ = writeln!(s, "  source       StreetLearn panoramas in {}", d.display());
        }
        None => {
            let _ = writeln!(
                s,
                "  source       OSM roads every {} m, oneway {}",
                p.graph.spacing_m,
                if p.graph.respect_oneway {
                    "respected"
                } else {
                    "ignored"
                }
            );
        }
    }
    let _ = writeln!(s, "  locations    {}", g.locations.len());
    let _ = writeln!(
        s,
        "  edges        {} directed ({} turns at > {}°)",
        g.edges.len(),
        turns,
        p.graph.turn_threshold_deg
    );
    let st = &g.stats;
    let _ = writeln!(
        s,
        "  road         {:.1} km, {} junctions, {} dead ends or border cuts",
        st.road_km, st.junctions, st.ends
    );
    let _ = writeln!(
        s,
        "  clipped      {} drivable ways ({} of all kinds) cut at nodes missing from the extract",
        st.ways_clipped, st.ways_clipped_all
    );
    if g.areas.is_empty() {
        let _ = writeln!(s, "  test areas   none (every location is training)");
    }
    for a in &g.areas {
        let short = if a.locations < a.requested {
            format!(" (of {} asked: its component ran out)", a.requested)
        } else {
            String::new()
        };
        let _ = writeln!(
            s,
            "  test area    {}: {} locations{}, {:.3} km², started {:.0} m from its centre",
            a.name, a.locations, short, a.km2, a.seed_distance_m
        );
    }
    let train = g.locations.iter().filter(|l| l.area.is_none()).count();
    let _ = writeln!(s, "  training     {train} locations");
    let _ = writeln!(
        s,
        "  written      {}/{{{LOCATIONS_FILE}, {EDGES_FILE}, {MANIFEST_FILE}}}",
        out.display()
    );
    let _ = writeln!(
        s,
        "  time         {t_all:.2} s (read {t_read:.2} s, graph {t_graph:.2} s, write {:.2} s)",
        t_all - t_read - t_graph
    );
    s
}
