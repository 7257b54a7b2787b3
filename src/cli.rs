//! The command line: one subcommand per stage. Each stage module owns its
//! arguments (`<stage>::cmd`); this file only dispatches and sets up logging.

use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// yah ("You Are Here"): geolocate street-level images on a 2-D map.
///
/// Each subcommand is one stage of the pipeline. Most take `--pipeline
/// pipelines/X.toml`; flags given on the command line override its values.
#[derive(Debug, Parser)]
#[command(name = "yah", version, about, long_about = None, propagate_version = true)]
pub struct Cli {
    /// More output (repeat for debug logs).
    #[arg(short, long, action = clap::ArgAction::Count, global = true)]
    pub verbose: u8,
    /// Only errors: no summary, no progress bars.
    #[arg(short, long, global = true, conflicts_with = "verbose")]
    pub quiet: bool,
    /// The stage to run.
    #[command(subcommand)]
    pub command: Command,
}

/// The stages.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Build the road location graph of an OSM extract (locations.parquet, edges.parquet).
    Graph(crate::graph::cmd::GraphArgs),
    /// Read an OSM extract and print a summary of its features (inspection).
    Osm(crate::osm::cmd::OsmArgs),
    /// Localise test routes on a golden-layout folder (result_curves.csv, route_ranks.csv).
    Localise(crate::localise::cmd::LocaliseArgs),
    /// Evaluate a golden-layout folder: metrics, curves, plots, report/index.html.
    Eval(crate::eval::cmd::EvalArgs),
    /// Render one heading-up map tile around a point (inspection).
    Tile(crate::render::cmd::TileArgs),
    /// Render every location's tiles at every scale into Parquet shards.
    Tiles(crate::render::cmd::TilesArgs),
    /// Render or import the ground-level panoramas (views-*.parquet), or preview them.
    Views(crate::views::cmd::ViewsArgs),
    /// Train the image/map embedding (checkpoints, metrics, loss curve).
    Train(crate::train::cmd::TrainArgs),
    /// Write 16-D descriptors of every location's tiles and 4-images to Parquet.
    Embed(crate::train::cmd::EmbedArgs),
}

/// Parses the command line, runs the stage, and turns errors into one line
/// on stderr and a non-zero exit.
pub fn main() -> ExitCode {
    let cli = Cli::parse();
    let verbosity = if cli.quiet { -1 } else { cli.verbose as i8 };
    crate::progress::set_verbosity(verbosity);
    let level = match verbosity {
        i8::MIN..=-1 => "error",
        0 => "warn",
        1 => "info",
        _ => "debug",
    };
    env_logger::Builder::from_env(env_logger::Env::default().default_filter_or(level))
        .format_timestamp(None)
        .init();
    let result = match cli.command {
        Command::Graph(a) => crate::graph::cmd::run(a),
        Command::Osm(a) => crate::osm::cmd::run(a),
        Command::Localise(a) => crate::localise::cmd::run(a),
        Command::Eval(a) => crate::eval::cmd::run(a),
        Command::Tile(a) => crate::render::cmd::run_tile(a),
        Command::Tiles(a) => crate::render::cmd::run_tiles(a),
        Command::Views(a) => crate::views::cmd::run(a),
        Command::Train(a) => crate::train::cmd::run_train(a),
        Command::Embed(a) => crate::train::cmd::run_embed(a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            // One line: the context chain, outermost first. A cause that
            // its wrapper already quotes (`path: cause`) is not repeated.
            let mut chain: Vec<String> = Vec::new();
            for c in e.chain().map(|c| c.to_string()) {
                if !chain.last().is_some_and(|l| l.contains(&c)) {
                    chain.push(c);
                }
            }
            eprintln!("yah: error: {}", chain.join(": "));
            ExitCode::FAILURE
        }
    }
}
