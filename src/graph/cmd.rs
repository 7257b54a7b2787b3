//! `yah graph`: the command-line face of the graph stage.

use std::path::PathBuf;

use clap::Args;

/// Arguments of `yah graph`.
#[derive(Debug, Args)]
pub struct GraphArgs {
    /// Pipeline file (TOML); flags below override its values.
    #[arg(long)]
    pub pipeline: Option<PathBuf>,
    /// The OSM extract (.osm.pbf).
    #[arg(long)]
    pub osm: Option<PathBuf>,
    /// Output directory.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// Runs the graph stage.
pub fn run(_args: GraphArgs) -> anyhow::Result<()> {
    anyhow::bail!("yah graph is being built (issue #2)")
}
