//! The `yah` binary: a thin shell over [`yah::cli`].

fn main() -> std::process::ExitCode {
    yah::cli::main()
}
