//! `yah train` and `yah embed` run the `yah-train` binary (the crate that
//! links libtorch): its own help comes through, and without it the error
//! says what to build.

use std::process::Command;

fn yah() -> Command {
    Command::new(env!("CARGO_BIN_EXE_yah"))
}

#[test]
fn train_and_embed_show_the_yah_train_help() {
    let beside = std::path::Path::new(env!("CARGO_BIN_EXE_yah")).with_file_name("yah-train");
    assert!(
        beside.is_file(),
        "{} is missing: build the workspace (`make build`, or `cargo test --workspace`)",
        beside.display()
    );
    for (stage, flag) in [("train", "--resume"), ("embed", "--pipeline")] {
        let out = yah().args([stage, "--help"]).output().expect("run yah");
        let text = String::from_utf8_lossy(&out.stdout);
        assert!(out.status.success(), "yah {stage} --help: {out:?}");
        assert!(
            text.contains(&format!("yah-train {stage}")) && text.contains(flag),
            "yah {stage} --help shows yah-train's help with {flag}:\n{text}"
        );
    }
}

#[test]
fn train_without_yah_train_names_what_to_build() {
    let dir = tempfile::tempdir().expect("temp dir");
    let lone = dir.path().join("yah");
    std::fs::copy(env!("CARGO_BIN_EXE_yah"), &lone).expect("copy yah");
    let out = Command::new(&lone)
        .args(["train", "--pipeline", "p.toml"])
        .env("PATH", dir.path())
        .output()
        .expect("run yah");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success(),
        "yah train without yah-train must fail"
    );
    assert!(
        err.contains("yah-train") && err.contains("cargo build -p yah-train"),
        "the error names the missing binary and how to build it: {err}"
    );
}
