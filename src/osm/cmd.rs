//! `yah osm`: inspect what yah reads from an extract.

use std::path::PathBuf;

use clap::Args;

/// Arguments of `yah osm`.
#[derive(Debug, Args)]
pub struct OsmArgs {
    /// The OSM extract (.osm.pbf).
    #[arg(long)]
    pub osm: PathBuf,
}

/// Reads the extract and prints a one-screen summary of its features.
pub fn run(args: OsmArgs) -> anyhow::Result<()> {
    let t = std::time::Instant::now();
    let ex = super::read_extract(&args.osm)?;
    let secs = t.elapsed().as_secs_f64();
    if crate::progress::verbosity() >= 0 {
        print!("{}", super::summary(&args.osm, &ex, secs));
    }
    Ok(())
}
