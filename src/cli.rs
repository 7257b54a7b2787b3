//! The command line: one subcommand per stage. Each stage module owns its
//! arguments (`<stage>::cmd`); this file only dispatches and sets up logging.
//! `yah train` and `yah embed` run the `yah-train` binary (the `train/`
//! crate, which links libtorch) with the same arguments.

use std::ffi::OsString;
use std::path::Path;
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
    /// Train the image/map embedding (checkpoints, metrics, loss curve; runs yah-train).
    #[command(disable_help_flag = true)]
    Train(Forwarded),
    /// Write 16-D descriptors of every location's tiles and 4-images to Parquet (runs yah-train).
    #[command(disable_help_flag = true)]
    Embed(Forwarded),
}

/// The arguments of a stage that the `yah-train` binary runs, passed on
/// unread (`--help` included, so the help is the real one).
#[derive(Debug, clap::Args)]
pub struct Forwarded {
    /// The stage's arguments (see `yah train --help`).
    #[arg(trailing_var_arg = true, allow_hyphen_values = true)]
    pub args: Vec<OsString>,
}

/// Parses the command line, runs the stage, and turns errors into one line
/// on stderr and a non-zero exit.
pub fn main() -> ExitCode {
    let cli = Cli::parse();
    init_output(cli.verbose, cli.quiet);
    let result = match cli.command {
        Command::Graph(a) => crate::graph::cmd::run(a),
        Command::Osm(a) => crate::osm::cmd::run(a),
        Command::Localise(a) => crate::localise::cmd::run(a),
        Command::Eval(a) => crate::eval::cmd::run(a),
        Command::Tile(a) => crate::render::cmd::run_tile(a),
        Command::Tiles(a) => crate::render::cmd::run_tiles(a),
        Command::Views(a) => crate::views::cmd::run(a),
        Command::Train(a) => run_yah_train("train", a, (cli.verbose, cli.quiet)),
        Command::Embed(a) => run_yah_train("embed", a, (cli.verbose, cli.quiet)),
    };
    exit_code("yah", result)
}

/// Sets the progress verbosity and the log level from `-v` (repeatable) and
/// `-q`; one rule for `yah` and `yah-train`.
pub fn init_output(verbose: u8, quiet: bool) {
    let verbosity = if quiet { -1 } else { verbose as i8 };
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
}

/// Runs `yah-train <stage> args…` in place of this process (so a signal to
/// `yah train` reaches the training itself), with the `-v`/`-q` given to
/// yah. It is looked for beside this executable, then on `PATH`.
fn run_yah_train(stage: &str, a: Forwarded, (verbose, quiet): (u8, bool)) -> anyhow::Result<()> {
    const NAME: &str = "yah-train";
    let beside = std::env::current_exe()
        .ok()
        .map(|e| e.with_file_name(NAME))
        .filter(|p| p.is_file());
    let on_path = || {
        std::env::var_os("PATH").and_then(|paths| {
            std::env::split_paths(&paths)
                .map(|d| d.join(NAME))
                .find(|p| p.is_file())
        })
    };
    let Some(exe) = beside.or_else(on_path) else {
        anyhow::bail!(
            "`yah {stage}` runs the {NAME} binary (the part of yah that links libtorch), \
             which is neither beside this yah nor on PATH: build it with `make build` \
             or `cargo build -p yah-train` (add --release for a release yah)"
        );
    };
    let mut cmd = std::process::Command::new(&exe);
    if quiet {
        cmd.arg("-q");
    }
    for _ in 0..verbose {
        cmd.arg("-v");
    }
    cmd.arg(stage).args(&a.args);
    run_in_place(cmd, &exe)
}

/// Replaces this process with `cmd` (Unix), else runs it and exits with its
/// status.
fn run_in_place(mut cmd: std::process::Command, exe: &Path) -> anyhow::Result<()> {
    #[cfg(unix)]
    {
        use std::os::unix::process::CommandExt;
        let e = cmd.exec();
        Err(anyhow::anyhow!("{}: cannot run it: {e}", exe.display()))
    }
    #[cfg(not(unix))]
    {
        let status = cmd
            .status()
            .map_err(|e| anyhow::anyhow!("{}: cannot run it: {e}", exe.display()))?;
        std::process::exit(status.code().unwrap_or(1));
    }
}

/// The exit code of a command's result; an error is printed as one line on
/// stderr, prefixed with `prog`.
pub fn exit_code(prog: &str, result: anyhow::Result<()>) -> ExitCode {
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
            eprintln!("{prog}: error: {}", chain.join(": "));
            ExitCode::FAILURE
        }
    }
}
