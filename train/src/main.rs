//! `yah-train`: the stages that need libtorch. `yah train` and `yah embed`
//! run it with their arguments; it can also be run by itself.

use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// The libtorch stages of yah (normally run as `yah train` and `yah embed`).
#[derive(Debug, Parser)]
#[command(name = "yah-train", version, about, long_about = None, propagate_version = true)]
struct Cli {
    /// More output (repeat for debug logs).
    #[arg(short, long, action = clap::ArgAction::Count, global = true)]
    verbose: u8,
    /// Only errors: no summary, no progress bars.
    #[arg(short, long, global = true, conflicts_with = "verbose")]
    quiet: bool,
    /// The stage to run.
    #[command(subcommand)]
    command: Command,
}

/// The stages.
#[derive(Debug, Subcommand)]
enum Command {
    /// Train the image/map embedding (checkpoints, metrics, loss curve).
    Train(yah_train::cmd::TrainArgs),
    /// Write 16-D descriptors of every location's tiles and 4-images to Parquet.
    Embed(yah_train::cmd::EmbedArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    yah::cli::init_output(cli.verbose, cli.quiet);
    let result = match cli.command {
        Command::Train(a) => yah_train::cmd::run_train(a),
        Command::Embed(a) => yah_train::cmd::run_embed(a),
    };
    // Errors read as the `yah` command's, which is how users run this.
    yah::cli::exit_code("yah", result)
}
