//! The golden layout: a folder holding one area's location graph, test
//! routes, turn bits and descriptors (see `shared/golden/README.md`).
//!
//! The authors' data and yah's own datasets are both written in this layout,
//! so everything downstream (search, metrics, report) has one code path.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use super::npy::{NpyError, read_npy};

/// Errors reading a golden folder. Each names the file and, where it
/// applies, the 1-based line.
#[derive(Debug, thiserror::Error)]
pub enum GoldenError {
    /// A file is missing or unreadable.
    #[error(
        "{path}: {source} (a golden folder needs metadata.csv, edges.csv, test_routes.csv, test_turns_T.csv and the .npy descriptors)"
    )]
    Io {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// A CSV row is malformed or inconsistent with the rest of the folder.
    #[error("{path}:{line}: {why}")]
    Row {
        /// The file.
        path: PathBuf,
        /// 1-based line number (the header is line 1).
        line: usize,
        /// What is wrong and what to do.
        why: String,
    },
    /// A whole file is inconsistent (row counts, shapes, values).
    #[error("{path}: {why}")]
    File {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        why: String,
    },
    /// A `.npy` file could not be read.
    #[error(transparent)]
    Npy(#[from] NpyError),
}

fn row_err(path: &Path, line: usize, why: impl Into<String>) -> GoldenError {
    GoldenError::Row {
        path: path.to_path_buf(),
        line,
        why: why.into(),
    }
}

fn file_err(path: &Path, why: impl Into<String>) -> GoldenError {
    GoldenError::File {
        path: path.to_path_buf(),
        why: why.into(),
    }
}

/// One location of an area: a panorama (authors) or a directed road state (yah).
#[derive(Debug, Clone, PartialEq)]
pub struct Location {
    /// Heading in integer degrees [0, 360), used for the turn bits.
    pub yaw_deg: i32,
    /// Excluded from simulated routes (tunnel / motorway).
    pub highway: bool,
    /// WGS84 position, where the area has one.
    pub lat_lon: Option<(f64, f64)>,
}

/// The directed location graph of one area, successors kept in `order`.
#[derive(Debug, Clone, PartialEq)]
pub struct AreaGraph {
    /// Locations by index.
    pub locations: Vec<Location>,
    /// CSR offsets: successors of `v` are `succ[start[v]..start[v+1]]`.
    start: Vec<u32>,
    succ: Vec<u32>,
}

impl AreaGraph {
    /// Builds a graph from locations and per-location successor lists (in order).
    ///
    /// Panics if a successor index is out of range (callers validate input).
    pub fn new(locations: Vec<Location>, successors: &[Vec<u32>]) -> Self {
        assert_eq!(locations.len(), successors.len());
        let mut start = Vec::with_capacity(locations.len() + 1);
        let mut succ = Vec::new();
        start.push(0);
        for s in successors {
            assert!(s.iter().all(|&t| (t as usize) < locations.len()));
            succ.extend_from_slice(s);
            start.push(succ.len() as u32);
        }
        AreaGraph {
            locations,
            start,
            succ,
        }
    }

    /// Number of locations.
    pub fn len(&self) -> usize {
        self.locations.len()
    }

    /// True when the area has no locations.
    pub fn is_empty(&self) -> bool {
        self.locations.is_empty()
    }

    /// Successors of `v`, in `order`.
    pub fn successors(&self, v: u32) -> &[u32] {
        let v = v as usize;
        &self.succ[self.start[v] as usize..self.start[v + 1] as usize]
    }

    /// Number of directed edges.
    pub fn edge_count(&self) -> usize {
        self.succ.len()
    }

    /// Whether `a → b` is an edge.
    pub fn has_edge(&self, a: u32, b: u32) -> bool {
        self.successors(a).contains(&b)
    }

    /// The heading of location `v` in integer degrees.
    pub fn yaw(&self, v: u32) -> i32 {
        self.locations[v as usize].yaw_deg
    }

    /// The turn bit of the step `a → b` at threshold `t_deg` (README formula).
    pub fn turn_bit(&self, a: u32, b: u32, t_deg: f64) -> bool {
        turn_bit(self.yaw(a), self.yaw(b), t_deg)
    }
}

/// The authors' turn bit: the heading change wrapped to [−180, 180] exceeds
/// `t_deg` (strictly).
pub fn turn_bit(yaw_from: i32, yaw_to: i32, t_deg: f64) -> bool {
    f64::from(turn_angle(yaw_from, yaw_to)) > t_deg
}

/// The size of the heading change `yaw_from → yaw_to` wrapped to
/// [−180, 180], in integer degrees (what [`turn_bit`] compares).
pub fn turn_angle(yaw_from: i32, yaw_to: i32) -> i32 {
    let mut d = yaw_to - yaw_from;
    if d > 180 {
        d -= 360;
    } else if d < -180 {
        d += 360;
    }
    d.abs()
}

/// Test routes: each a walk along successors, all of the same length.
#[derive(Debug, Clone, PartialEq)]
pub struct Routes {
    /// `routes[r][s]` is the location of route `r` at step `s`.
    pub routes: Vec<Vec<u32>>,
}

impl Routes {
    /// Number of locations per route (0 when there are no routes).
    pub fn route_len(&self) -> usize {
        self.routes.first().map_or(0, Vec::len)
    }
}

/// Turn bits of the test routes: `bits[r][s-1]` is the step `s-1 → s`.
#[derive(Debug, Clone, PartialEq)]
pub struct TurnBits {
    /// Threshold in degrees.
    pub threshold_deg: u32,
    /// Per route, per step 1.. .
    pub bits: Vec<Vec<bool>>,
}

/// How a step cost is computed from two descriptors.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Metric {
    /// Euclidean distance (not squared), summed in f64.
    Euclidean,
    /// Number of differing bits (BSD).
    Hamming,
}

/// Row-major descriptors, one row per location.
#[derive(Debug, Clone, PartialEq)]
pub struct Descriptors {
    /// Values per row.
    pub dim: usize,
    /// `rows × dim` values.
    pub data: Vec<f32>,
}

impl Descriptors {
    /// Number of rows.
    pub fn rows(&self) -> usize {
        self.data.len().checked_div(self.dim).unwrap_or(0)
    }

    /// Row `i`.
    pub fn row(&self, i: usize) -> &[f32] {
        &self.data[i * self.dim..(i + 1) * self.dim]
    }
}

/// The step cost between an image descriptor and a map descriptor.
pub fn step_cost(metric: Metric, image: &[f32], map: &[f32]) -> f64 {
    match metric {
        Metric::Euclidean => image
            .iter()
            .zip(map)
            .map(|(&a, &b)| {
                let d = f64::from(a) - f64::from(b);
                d * d
            })
            .sum::<f64>()
            .sqrt(),
        Metric::Hamming => image.iter().zip(map).filter(|(a, b)| a != b).count() as f64,
    }
}

/// Query (image) and map descriptors of one feature kind, with their metric.
#[derive(Debug, Clone, PartialEq)]
pub struct FeaturePair {
    /// Name, e.g. `es_s1` or `bsd_resnet18`.
    pub name: String,
    /// Image-side descriptors (the query).
    pub image: Descriptors,
    /// Map-side descriptors.
    pub map: Descriptors,
    /// How to compare them.
    pub metric: Metric,
}

impl FeaturePair {
    /// The cost of matching query location `q`'s image against map row `v`.
    pub fn cost(&self, q: u32, v: u32) -> f64 {
        step_cost(
            self.metric,
            self.image.row(q as usize),
            self.map.row(v as usize),
        )
    }

    /// [`FeaturePair::cost`] of query location `q` against each map row in
    /// `locs`, into `out`: Euclidean costs several at a time
    /// ([`super::simd::euclid_exact_gather`]), the same bits.
    pub fn costs(&self, q: u32, locs: &[u32], out: &mut [f64]) {
        match self.metric {
            Metric::Euclidean if self.image.dim == self.map.dim => {
                let x = self.image.row(q as usize);
                super::simd::euclid_exact_gather(x, &self.map.data, locs, out);
            }
            _ => {
                for (o, &v) in out.iter_mut().zip(locs) {
                    *o = self.cost(q, v);
                }
            }
        }
    }

    /// The cost of matching query location `q`'s image against every map row
    /// (the same values as [`FeaturePair::cost`], computed together).
    pub fn cost_row(&self, q: u32, out: &mut Vec<f64>) {
        out.clear();
        match self.metric {
            Metric::Euclidean if self.image.dim == self.map.dim => {
                out.resize(self.map.rows(), 0.0);
                super::simd::euclid_exact_row(self.image.row(q as usize), &self.map.data, out);
            }
            _ => out.extend((0..self.map.rows() as u32).map(|v| self.cost(q, v))),
        }
    }
}

/// A minimal CSV reader: a header and comma-separated rows, no quoting (the
/// golden layout needs none). Yields (1-based line, fields).
struct Csv {
    path: PathBuf,
    header: Vec<String>,
    rows: Vec<(usize, Vec<String>)>,
}

impl Csv {
    fn read(path: &Path) -> Result<Csv, GoldenError> {
        let text = std::fs::read_to_string(path).map_err(|source| GoldenError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let mut lines = text.lines().enumerate();
        let header = match lines.next() {
            Some((_, h)) => h.split(',').map(|s| s.trim().to_string()).collect(),
            None => return Err(file_err(path, "empty file, expected a header row")),
        };
        let rows = lines
            .filter(|(_, l)| !l.trim().is_empty())
            .map(|(i, l)| (i + 1, l.split(',').map(|s| s.trim().to_string()).collect()))
            .collect();
        Ok(Csv {
            path: path.to_path_buf(),
            header,
            rows,
        })
    }

    fn column(&self, name: &str) -> Option<usize> {
        self.header.iter().position(|h| h == name)
    }

    fn require(&self, name: &str) -> Result<usize, GoldenError> {
        self.column(name)
            .ok_or_else(|| row_err(&self.path, 1, format!("missing column '{name}'")))
    }

    fn field<T: std::str::FromStr>(
        &self,
        line: usize,
        row: &[String],
        col: usize,
    ) -> Result<T, GoldenError> {
        let raw = row.get(col).ok_or_else(|| {
            row_err(
                &self.path,
                line,
                format!("has {} fields, expected {}", row.len(), self.header.len()),
            )
        })?;
        raw.parse().map_err(|_| {
            row_err(
                &self.path,
                line,
                format!("column '{}': cannot parse '{raw}'", self.header[col]),
            )
        })
    }
}

/// One area in the golden layout, minus descriptors (read on demand).
#[derive(Debug, Clone, PartialEq)]
pub struct GoldenArea {
    /// The folder.
    pub dir: PathBuf,
    /// The location graph.
    pub graph: AreaGraph,
    /// The test routes.
    pub routes: Routes,
}

impl GoldenArea {
    /// Reads `metadata.csv`, `edges.csv` and `test_routes.csv` of `dir`, and
    /// checks them against each other.
    pub fn read(dir: &Path) -> Result<GoldenArea, GoldenError> {
        let graph = read_graph(dir)?;
        let routes = read_routes(&dir.join("test_routes.csv"), &graph)?;
        Ok(GoldenArea {
            dir: dir.to_path_buf(),
            graph,
            routes,
        })
    }

    /// Reads `test_turns_<t>.csv` and checks it against the routes and yaw.
    pub fn turns(&self, threshold_deg: u32) -> Result<TurnBits, GoldenError> {
        let path = self.dir.join(format!("test_turns_{threshold_deg}.csv"));
        read_turns(&path, &self.routes, threshold_deg)
    }

    /// Reads the descriptors named `features`: `es_s1`, `es_s2` (or any
    /// `es_<x>` with `es_<x>_{image,map}.npy`), `bsd_<net>`.
    pub fn features(&self, features: &str) -> Result<FeaturePair, GoldenError> {
        let (image, map, metric) = if let Some(net) = features.strip_prefix("bsd_") {
            (
                self.dir.join(format!("bsd_image_{net}.npy")),
                self.dir.join("bsd_map.npy"),
                Metric::Hamming,
            )
        } else {
            (
                self.dir.join(format!("{features}_image.npy")),
                self.dir.join(format!("{features}_map.npy")),
                Metric::Euclidean,
            )
        };
        let n = self.graph.len();
        let image = read_descriptors(&image, n)?;
        let map = read_descriptors(&map, n)?;
        if image.dim != map.dim {
            return Err(GoldenError::File {
                path: self.dir.clone(),
                why: format!(
                    "{features}: image descriptors have {} columns, map {}",
                    image.dim, map.dim
                ),
            });
        }
        Ok(FeaturePair {
            name: features.to_string(),
            image,
            map,
            metric,
        })
    }
}

/// Reads a descriptor `.npy` with exactly `rows` rows and no NaN/inf.
pub fn read_descriptors(path: &Path, rows: usize) -> Result<Descriptors, GoldenError> {
    let m = read_npy(path)?;
    if m.rows != rows {
        return Err(file_err(
            path,
            format!("has {} rows, metadata.csv has {rows} locations", m.rows),
        ));
    }
    if let Some(i) = m.data.iter().position(|v| !v.is_finite()) {
        return Err(file_err(
            path,
            format!(
                "row {} (location {}) has a non-finite value; recompute the descriptors",
                i / m.cols.max(1),
                i / m.cols.max(1)
            ),
        ));
    }
    Ok(Descriptors {
        dim: m.cols,
        data: m.data,
    })
}

/// Reads `metadata.csv` and `edges.csv` into an [`AreaGraph`].
pub fn read_graph(dir: &Path) -> Result<AreaGraph, GoldenError> {
    let meta = Csv::read(&dir.join("metadata.csv"))?;
    let c_index = meta.require("index")?;
    let c_yaw = meta.require("yaw_deg")?;
    let c_hw = meta.column("highway_flag");
    let c_deg = meta.column("out_degree");
    let (c_lat, c_lon) = (meta.column("lat"), meta.column("lon"));
    let mut locations = Vec::with_capacity(meta.rows.len());
    let mut degrees = Vec::with_capacity(meta.rows.len());
    for (line, row) in &meta.rows {
        let index: usize = meta.field(*line, row, c_index)?;
        if index != locations.len() {
            return Err(row_err(
                &meta.path,
                *line,
                format!(
                    "index {index}, expected {} (rows must be 0,1,2,… in order)",
                    locations.len()
                ),
            ));
        }
        let yaw_deg: i32 = meta.field(*line, row, c_yaw)?;
        let highway = match c_hw {
            Some(c) => meta.field::<u8>(*line, row, c)? != 0,
            None => false,
        };
        let lat_lon = match (c_lat, c_lon) {
            (Some(a), Some(b)) if !row[a].is_empty() && !row[b].is_empty() => {
                Some((meta.field(*line, row, a)?, meta.field(*line, row, b)?))
            }
            _ => None,
        };
        degrees.push(match c_deg {
            Some(c) => Some(meta.field::<usize>(*line, row, c)?),
            None => None,
        });
        locations.push(Location {
            yaw_deg,
            highway,
            lat_lon,
        });
    }
    let n = locations.len();
    let edges = Csv::read(&dir.join("edges.csv"))?;
    let (c_from, c_to) = (edges.require("from_index")?, edges.require("to_index")?);
    let c_order = edges.column("order");
    let mut succ: Vec<Vec<(u32, u32)>> = vec![Vec::new(); n];
    for (line, row) in &edges.rows {
        let from: usize = edges.field(*line, row, c_from)?;
        let to: usize = edges.field(*line, row, c_to)?;
        if from >= n || to >= n {
            return Err(row_err(
                &edges.path,
                *line,
                format!("edge {from}→{to} names a location outside metadata.csv's {n}"),
            ));
        }
        let order = match c_order {
            Some(c) => edges.field(*line, row, c)?,
            None => succ[from].len() as u32,
        };
        succ[from].push((order, to as u32));
    }
    let mut lists = Vec::with_capacity(n);
    for (v, mut s) in succ.into_iter().enumerate() {
        // Stable: equal orders keep file order.
        s.sort_by_key(|&(o, _)| o);
        if let Some(d) = degrees[v]
            && d != s.len()
        {
            return Err(row_err(
                &meta.path,
                v + 2,
                format!(
                    "out_degree {d} but edges.csv has {} edges from {v}",
                    s.len()
                ),
            ));
        }
        lists.push(s.into_iter().map(|(_, t)| t).collect::<Vec<u32>>());
    }
    Ok(AreaGraph::new(locations, &lists))
}

/// Reads `test_routes.csv` and checks every step is an edge of `graph`.
pub fn read_routes(path: &Path, graph: &AreaGraph) -> Result<Routes, GoldenError> {
    let csv = Csv::read(path)?;
    let (c_r, c_s, c_i) = (
        csv.require("route_id")?,
        csv.require("step")?,
        csv.require("index")?,
    );
    let mut routes: Vec<Vec<u32>> = Vec::new();
    for (line, row) in &csv.rows {
        let r: usize = csv.field(*line, row, c_r)?;
        let s: usize = csv.field(*line, row, c_s)?;
        let i: usize = csv.field(*line, row, c_i)?;
        if r == routes.len() && s == 0 {
            routes.push(Vec::new());
        }
        if r + 1 != routes.len() || s != routes[r].len() {
            return Err(row_err(
                path,
                *line,
                "rows must run route 0,1,… and within a route step 0,1,… in order",
            ));
        }
        if i >= graph.len() {
            return Err(row_err(
                path,
                *line,
                format!(
                    "location {i} is not in metadata.csv ({} locations)",
                    graph.len()
                ),
            ));
        }
        if let Some(&prev) = routes[r].last()
            && !graph.has_edge(prev, i as u32)
        {
            return Err(row_err(
                path,
                *line,
                format!("route {r} steps {prev}→{i}, which is not an edge in edges.csv"),
            ));
        }
        routes[r].push(i as u32);
    }
    let len = routes.first().map_or(0, Vec::len);
    if let Some(r) = routes.iter().position(|x| x.len() != len) {
        return Err(file_err(
            path,
            format!("route {r} has {} steps, route 0 has {len}", routes[r].len()),
        ));
    }
    Ok(Routes { routes })
}

/// Reads a `test_turns_<t>.csv` file for `routes`.
pub fn read_turns(
    path: &Path,
    routes: &Routes,
    threshold_deg: u32,
) -> Result<TurnBits, GoldenError> {
    let csv = Csv::read(path)?;
    let (c_r, c_s, c_t) = (
        csv.require("route_id")?,
        csv.require("step")?,
        csv.require("turn")?,
    );
    let steps = routes.route_len().saturating_sub(1);
    let expected = routes.routes.len() * steps;
    if csv.rows.len() != expected {
        return Err(file_err(
            path,
            format!(
                "has {} rows, expected {expected} ({} routes × {steps} steps of test_routes.csv)",
                csv.rows.len(),
                routes.routes.len()
            ),
        ));
    }
    let mut bits = vec![vec![false; steps]; routes.routes.len()];
    let mut seen: HashMap<(usize, usize), usize> = HashMap::new();
    for (line, row) in &csv.rows {
        let r: usize = csv.field(*line, row, c_r)?;
        let s: usize = csv.field(*line, row, c_s)?;
        let t: u8 = csv.field(*line, row, c_t)?;
        if r >= bits.len() || s == 0 || s > steps || t > 1 {
            return Err(row_err(
                path,
                *line,
                format!(
                    "route {r} step {s} turn {t} is out of range (steps 1..={steps}, turn 0/1)"
                ),
            ));
        }
        if let Some(prev) = seen.insert((r, s), *line) {
            return Err(row_err(path, *line, format!("duplicates line {prev}")));
        }
        bits[r][s - 1] = t == 1;
    }
    Ok(TurnBits {
        threshold_deg,
        bits,
    })
}

/// Turn bits of `routes` computed from the graph's yaw (the README formula).
pub fn compute_turns(graph: &AreaGraph, routes: &Routes, threshold_deg: u32) -> TurnBits {
    let t = f64::from(threshold_deg);
    TurnBits {
        threshold_deg,
        bits: routes
            .routes
            .iter()
            .map(|r| {
                r.windows(2)
                    .map(|w| graph.turn_bit(w[0], w[1], t))
                    .collect()
            })
            .collect(),
    }
}

/// Writes `metadata.csv` and `edges.csv` for `graph` into `dir` (the layout
/// yah's own datasets are exported in: one location per directed state).
/// `bearing_deg` is written as the successor's yaw (the search ignores it).
pub fn write_graph(dir: &Path, graph: &AreaGraph) -> Result<(), crate::store::StoreError> {
    crate::store::write_atomic(&dir.join("metadata.csv"), |w| {
        writeln!(
            w,
            "index,streetlearn_global_index,lat,lon,yaw_deg,highway_flag,out_degree"
        )?;
        for (i, l) in graph.locations.iter().enumerate() {
            let (lat, lon) = l.lat_lon.map_or((String::new(), String::new()), |(a, b)| {
                (format!("{a:.6}"), format!("{b:.6}"))
            });
            writeln!(
                w,
                "{i},{i},{lat},{lon},{},{},{}",
                l.yaw_deg,
                u8::from(l.highway),
                graph.successors(i as u32).len()
            )?;
        }
        Ok(())
    })?;
    crate::store::write_atomic(&dir.join("edges.csv"), |w| {
        writeln!(w, "from_index,to_index,order,bearing_deg")?;
        for v in 0..graph.len() as u32 {
            for (o, &s) in graph.successors(v).iter().enumerate() {
                writeln!(w, "{v},{s},{o},{}", graph.yaw(s))?;
            }
        }
        Ok(())
    })
}
