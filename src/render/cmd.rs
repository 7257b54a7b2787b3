//! `yah tile` (one tile, for inspection) and `yah tiles` (the stage).

use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use clap::Args;
use rand::seq::index::sample;
use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::SeedableRng;

use super::config::TileConfig;
use super::draw::{Renderer, Scratch, TileView};
use super::encode::pixmap_png;
use super::scene::Scene;
use super::stage::{TileSite, tiles_batch, tiles_schema};
use super::style::Style;
use crate::pipeline::Pipeline;
use crate::shards::{ShardPart, ShardPlan, merge_parts, write_shards};
use crate::store;

/// Arguments of `yah tile`.
#[derive(Debug, Args)]
pub struct TileArgs {
    /// The OSM extract (.osm.pbf).
    #[arg(long, default_value = "data/Helsinki.osm.pbf")]
    pub osm: PathBuf,
    /// Latitude of the tile centre, degrees.
    #[arg(long, allow_hyphen_values = true)]
    pub lat: f64,
    /// Longitude of the tile centre, degrees.
    #[arg(long, allow_hyphen_values = true)]
    pub lon: f64,
    /// The heading that points up, degrees clockwise from north.
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pub heading: f64,
    /// `s1` (152.87 m across), `s2` (76.44 m) or a width in metres.
    #[arg(long, default_value = "s1")]
    pub scale: String,
    /// The style file.
    #[arg(long, default_value = "styles/carto.toml")]
    pub style: PathBuf,
    /// Tile side, pixels.
    #[arg(long, default_value_t = 256)]
    pub size: u32,
    /// Output PNG.
    #[arg(long)]
    pub out: PathBuf,
}

/// Arguments of `yah tiles`.
#[derive(Debug, Args)]
pub struct TilesArgs {
    /// Pipeline file (TOML).
    #[arg(long)]
    pub pipeline: PathBuf,
    /// Build only block i of n of the shards (e.g. `0/4`).
    #[arg(long)]
    pub shard: Option<ShardPart>,
    /// Instead of the shards, write a contact sheet of N random locations
    /// (`<out>/tiles-preview.png`).
    #[arg(long)]
    pub preview: Option<usize>,
}

/// Metres across of a `--scale` value.
pub fn parse_scale(s: &str, cfg: &TileConfig) -> anyhow::Result<f64> {
    let named = s
        .strip_prefix(['s', 'S'])
        .and_then(|n| n.parse::<usize>().ok());
    if let Some(n) = named {
        return cfg
            .scales_m
            .get(n.wrapping_sub(1))
            .copied()
            .with_context(|| {
                format!(
                    "--scale {s}: the configuration has scales s1..s{}",
                    cfg.scales_m.len()
                )
            });
    }
    match s.parse::<f64>() {
        Ok(m) if m > 0.0 && m.is_finite() => Ok(m),
        _ => bail!("--scale {s}: expected s1, s2 or a width in metres, e.g. 100"),
    }
}

/// Runs `yah tile`.
pub fn run_tile(a: TileArgs) -> anyhow::Result<()> {
    let (style, _) = Style::load(&a.style)?;
    let cfg = TileConfig::default();
    let metres = parse_scale(&a.scale, &cfg)?;
    if a.size == 0 {
        bail!("--size must be positive");
    }
    let extract = crate::osm::read_extract(&a.osm)?;
    let scene = Scene::new(&extract, &style);
    let r = Renderer::new(&scene, &style);
    let view = TileView {
        centre: extract.frame.to_xy(a.lat, a.lon),
        heading_deg: a.heading,
        metres_across: metres,
        size_px: a.size,
    };
    let pm = r.render(&view, &mut Scratch::default());
    store::write_bytes_atomic(&a.out, &pixmap_png(&pm))?;
    if crate::progress::verbosity() >= 0 {
        eprintln!(
            "wrote {} ({}×{} px, {metres} m across, heading {}°)",
            a.out.display(),
            a.size,
            a.size,
            a.heading
        );
    }
    Ok(())
}

/// The sites of `locations.parquet`, placed in the extract's frame.
fn load_sites(path: &Path, frame: &crate::projection::LocalFrame) -> anyhow::Result<Vec<TileSite>> {
    let locs = crate::graph::read_locations(path)
        .with_context(|| "the tiles stage needs the graph: run `yah graph` first".to_string())?;
    Ok(locs
        .iter()
        .map(|l| TileSite {
            id: l.id,
            // From lat/lon, so the tiles use the extract's own frame.
            xy: frame.to_xy(l.lat, l.lon),
            heading_deg: l.heading_deg,
        })
        .collect())
}

/// Runs `yah tiles`.
pub fn run_tiles(a: TilesArgs) -> anyhow::Result<()> {
    let p = Pipeline::load(&a.pipeline)?;
    let cfg = p.tiles.clone();
    if cfg.scales_m.is_empty() || cfg.size_px == 0 {
        bail!(
            "{}: [tiles] needs at least one scale and a positive size_px",
            a.pipeline.display()
        );
    }
    let (style, style_bytes) = Style::load(&cfg.style)?;
    let out = &p.dataset.out;
    let loc_path = out.join("locations.parquet");
    let extract = crate::osm::read_extract(&p.dataset.osm)?;
    let sites = load_sites(&loc_path, &extract.frame)?;
    let scene = Scene::new(&extract, &style);
    let r = Renderer::new(&scene, &style);

    if let Some(n) = a.preview {
        let n = n.min(sites.len());
        let mut rng = ChaCha8Rng::seed_from_u64(p.dataset.seed);
        let mut picks = sample(&mut rng, sites.len(), n).into_vec();
        picks.sort_unstable();
        let chosen: Vec<TileSite> = picks.iter().map(|&i| sites[i]).collect();
        let s2 = *cfg.scales_m.get(1).unwrap_or(&cfg.scales_m[0]);
        let sheet = super::preview::contact_sheet(&r, &chosen, [cfg.scales_m[0], s2], cfg.size_px);
        let path = out.join("tiles-preview.png");
        store::write_bytes_atomic(&path, &pixmap_png(&sheet))?;
        eprintln!(
            "wrote {} ({n} locations; columns: S1 heading-up, S2 heading-up, S1 north-up)",
            path.display()
        );
        return Ok(());
    }

    // Everything a tile depends on: the extract, the locations, the style,
    // the tile settings and the renderer's version.
    let mut fp = Vec::new();
    fp.extend_from_slice(store::sha256_file(&p.dataset.osm)?.as_bytes());
    fp.extend_from_slice(store::sha256_file(&loc_path)?.as_bytes());
    fp.extend_from_slice(&style_bytes);
    fp.extend_from_slice(serde_json::to_string(&cfg)?.as_bytes());
    fp.extend_from_slice(env!("CARGO_PKG_VERSION").as_bytes());
    let plan = ShardPlan {
        kind: "tiles".into(),
        dir: out.clone(),
        n_locations: sites.len() as u32,
        shard_size: p.dataset.shard_size.max(1) as u32,
        fingerprint: store::sha256_bytes(&fp),
        part: a.shard,
    };
    let bar = crate::progress::bar(sites.len() as u64, "tiles");
    let (m, reused) = write_shards(&plan, tiles_schema(), &bar, |ids, pb| {
        tiles_batch(&r, &cfg, &sites, ids, pb)
    })?;
    bar.finish_and_clear();
    if a.shard.is_some() {
        merge_parts(out, "tiles")?;
    }
    if crate::progress::verbosity() >= 0 {
        eprintln!(
            "tiles: {} shards ({} reused) of {} locations × {} scales in {}",
            m.shards.len(),
            reused,
            sites.len(),
            cfg.scales_m.len(),
            out.display()
        );
    }
    Ok(())
}
