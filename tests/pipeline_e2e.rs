//! The whole pipeline, end to end, through the `yah` binary, on a cut-down
//! pipeline: the Helsinki extract's primary roads only (~350 locations in
//! shards of 25, so that a stage can be caught mid-run; a
//! 120-location test area, two epochs of the tiny preset).
//!
//! * a smoke run of every stage (graph, tiles, views, train, embed, eval);
//! * a rerun of a finished dataset, training and embedding reuses
//!   everything and changes no byte;
//! * each stage stopped by SIGKILL or SIGINT and rerun gives outputs
//!   byte-identical to the uninterrupted run (and so do a second run's
//!   descriptors: same seed, same bytes on CPU);
//! * `--shard i/n` runs of the dataset stages union into the single run.
//!
//! Needs `data/Helsinki.osm.pbf` (`make data/Helsinki.osm.pbf`; `make test`
//! fetches it).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

const YAH: &str = env!("CARGO_BIN_EXE_yah");

fn helsinki() -> PathBuf {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/Helsinki.osm.pbf");
    assert!(
        p.exists(),
        "{} is missing: run `make data/Helsinki.osm.pbf`",
        p.display()
    );
    p
}

/// Writes the cut-down pipeline for output directory `out`.
fn pipeline(dir: &Path, out: &Path, epochs: usize) -> PathBuf {
    let text = format!(
        r#"[dataset]
name = "smoke"
osm = "{osm}"
out = "{out}"
seed = 7
shard_size = 25

[graph]
road_classes = ["primary"]

[[test_area]]
name = "core"
lat = 60.1699
lon = 24.9450
size = 120

[train]
preset = "tiny"
epochs = {epochs}
decay_epochs = 1
threads = 1

[eval]
routes_per_area = 40
route_length = 20
"#,
        osm = helsinki().display(),
        out = out.display(),
    );
    let p = dir.join(format!(
        "{}.toml",
        out.file_name().unwrap().to_string_lossy()
    ));
    std::fs::write(&p, text).unwrap();
    p
}

/// Runs `yah -q <args>` to completion and checks it succeeded.
fn yah(args: &[&str]) -> Output {
    let out = Command::new(YAH)
        .args(args)
        .env("OMP_WAIT_POLICY", "PASSIVE")
        .output()
        .expect("yah runs");
    assert!(
        out.status.success(),
        "yah {args:?} failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// Every regular, non-hidden file under `dir`, by relative path.
fn snapshot(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    fn walk(root: &Path, d: &Path, out: &mut BTreeMap<String, Vec<u8>>) {
        for e in std::fs::read_dir(d).unwrap().flatten() {
            let p = e.path();
            let name = e.file_name().to_string_lossy().into_owned();
            if name.starts_with('.') {
                continue; // a killed writer's temporary file
            }
            if p.is_dir() {
                walk(root, &p, out);
            } else {
                let rel = p.strip_prefix(root).unwrap().to_string_lossy().into_owned();
                out.insert(rel, std::fs::read(&p).unwrap());
            }
        }
    }
    let mut m = BTreeMap::new();
    walk(dir, dir, &mut m);
    m
}

/// The files of `want` whose names pass `keep`, compared with `got`'s.
fn assert_same_files(
    got: &BTreeMap<String, Vec<u8>>,
    want: &BTreeMap<String, Vec<u8>>,
    keep: impl Fn(&str) -> bool,
    what: &str,
) {
    let names: Vec<&String> = want.keys().filter(|k| keep(k)).collect();
    assert!(!names.is_empty(), "{what}: nothing to compare");
    for k in names {
        let g = got.get(k).unwrap_or_else(|| panic!("{what}: {k} missing"));
        assert!(
            g == &want[k],
            "{what}: {k} differs from the uninterrupted run"
        );
    }
}

fn dataset_file(k: &str) -> bool {
    k.starts_with("tiles-")
        || k.starts_with("views-")
        || matches!(k, "locations.parquet" | "edges.parquet")
}

/// The uninterrupted reference run, shared by the tests (built once).
struct Reference {
    _dir: tempfile::TempDir,
    out: PathBuf,
    files: BTreeMap<String, Vec<u8>>,
    eval_stdout: String,
}

fn reference() -> &'static Reference {
    static REF: OnceLock<Reference> = OnceLock::new();
    REF.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("ref");
        let p = pipeline(dir.path(), &out, 2);
        let p = p.to_str().unwrap();
        for stage in ["graph", "tiles", "views", "train", "embed"] {
            yah(&["-q", stage, "--pipeline", p]);
        }
        let eval = yah(&["eval", "--pipeline", p]);
        Reference {
            files: snapshot(&out),
            eval_stdout: String::from_utf8_lossy(&eval.stdout).into_owned(),
            out,
            _dir: dir,
        }
    })
}

#[test]
fn whole_pipeline_smoke_run_and_rerun_reuses_everything() {
    let r = reference();
    for f in [
        "locations.parquet",
        "edges.parquet",
        "manifest.json",
        "tiles-manifest.json",
        "views-manifest.json",
        "train/model.safetensors",
        "train/metrics.csv",
        "descriptors.parquet",
        "eval/core/report/index.html",
        "eval/core/report/retrieval.png",
        "eval/core/summary.json",
    ] {
        assert!(r.files.contains_key(f), "{f} missing from the smoke run");
    }
    assert!(
        r.eval_stdout.contains("top-1% recall") && r.eval_stdout.contains("index.html"),
        "eval prints the headline and the report:\n{}",
        r.eval_stdout
    );
    // A second run of the dataset stages reuses every shard and leaves every
    // byte as it was (the copy keeps the reference itself pristine).
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("again");
    copy_tree(&r.out, &out);
    let p = pipeline(dir.path(), &out, 2);
    let p = p.to_str().unwrap();
    let t0 = Instant::now();
    for stage in ["graph", "tiles", "views"] {
        yah(&["-q", stage, "--pipeline", p]);
    }
    // A finished training run only re-saves; embed and eval see that
    // nothing they depend on changed and keep their outputs.
    yah(&["-q", "train", "--pipeline", p, "--resume"]);
    let embed = yah(&["embed", "--pipeline", p]);
    // eval sees the same exported area and keeps its results.
    let eval = yah(&["eval", "--pipeline", p]);
    let took = t0.elapsed();
    for (stage, o) in [("embed", &embed), ("eval", &eval)] {
        assert!(
            String::from_utf8_lossy(&o.stdout).contains("up to date"),
            "{stage} reran: {}",
            String::from_utf8_lossy(&o.stdout)
        );
    }
    let again = snapshot(&out);
    assert_same_files(&again, &r.files, dataset_file, "rerun");
    assert_same_files(
        &again,
        &r.files,
        |k| {
            matches!(k, "train/model.safetensors" | "descriptors.parquet")
                || k.starts_with("eval/core/")
        },
        "rerun of train, embed and eval",
    );
    // Generous: the stages read and checksum their shards, nothing more.
    assert!(took < Duration::from_secs(30), "rerun took {took:?}");
}

fn copy_tree(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap().flatten() {
        let p = e.path();
        let dst = to.join(e.file_name());
        if p.is_dir() {
            copy_tree(&p, &dst);
        } else {
            std::fs::copy(&p, &dst).unwrap();
        }
    }
}

/// Starts `yah -q <args>` in the background.
fn spawn(args: &[&str]) -> Child {
    use std::os::unix::process::CommandExt;
    let mut cmd = Command::new(YAH);
    cmd.args(args)
        .env("OMP_WAIT_POLICY", "PASSIVE")
        .stdout(Stdio::null())
        .stderr(Stdio::null());
    // A job started in the background by a non-interactive shell (as CI
    // runners start `make test`) inherits SIGINT ignored, so Ctrl-C could
    // never reach yah. Give the child the default disposition a user's
    // terminal gives it, so that the SIGINT below is a real stop.
    // SAFETY: signal() is async-signal-safe; nothing else runs in the child.
    unsafe {
        cmd.pre_exec(|| {
            libc::signal(libc::SIGINT, libc::SIG_DFL);
            Ok(())
        });
    }
    cmd.spawn().expect("yah starts")
}

/// Stops `child` with `signal` once `ready()` holds (or it has finished).
/// Returns whether it was stopped while still running.
fn stop_when(mut child: Child, signal: &str, ready: impl Fn() -> bool) -> bool {
    let deadline = Instant::now() + Duration::from_secs(600);
    loop {
        if child.try_wait().unwrap().is_some() {
            return false;
        }
        if ready() || Instant::now() > deadline {
            break;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let pid = child.id().to_string();
    let sent = Command::new("kill")
        .args([signal, &pid])
        .status()
        .unwrap()
        .success();
    let status = child.wait().unwrap();
    sent && !status.success()
}

fn count_files(dir: &Path, prefix: &str) -> usize {
    std::fs::read_dir(dir)
        .map(|d| {
            d.flatten()
                .filter(|e| e.file_name().to_string_lossy().starts_with(prefix))
                .count()
        })
        .unwrap_or(0)
}

#[test]
fn stages_stopped_by_sigkill_or_sigint_rerun_byte_identically() {
    let r = reference();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("stopped");
    let p = pipeline(dir.path(), &out, 2);
    let p = p.to_str().unwrap();
    let mut stopped = Vec::new();

    // graph: killed as soon as it is running (it takes well under a second).
    let s = stop_when(spawn(&["-q", "graph", "--pipeline", p]), "-KILL", || true);
    stopped.push(("graph", s));
    yah(&["-q", "graph", "--pipeline", p]);

    // tiles and views: stopped once some, not all, shards are written.
    for (stage, signal) in [("tiles", "-KILL"), ("views", "-INT")] {
        let prefix = format!("{stage}-0");
        let s = stop_when(spawn(&["-q", stage, "--pipeline", p]), signal, || {
            count_files(&out, &prefix) >= 2
        });
        stopped.push((stage, s));
        yah(&["-q", stage, "--pipeline", p]);
    }

    // train: killed in its second epoch, then resumed.
    let train_dir = out.join("train");
    let s = stop_when(spawn(&["-q", "train", "--pipeline", p]), "-KILL", || {
        train_dir.join("checkpoint-epoch01.safetensors").exists()
    });
    stopped.push(("train", s));
    yah(&["-q", "train", "--pipeline", p, "--resume"]);
    yah(&["-q", "embed", "--pipeline", p]);

    eprintln!("stopped while running: {stopped:?}");
    for (stage, s) in &stopped[1..] {
        assert!(s, "{stage} finished before it could be stopped");
    }
    let got = snapshot(&out);
    assert_same_files(&got, &r.files, dataset_file, "after stops");
    assert_same_files(
        &got,
        &r.files,
        |k| {
            matches!(
                k,
                "train/model.safetensors" | "train/last.safetensors" | "descriptors.parquet"
            )
        },
        "train/embed after a kill and --resume",
    );
}

#[test]
fn sharded_dataset_runs_union_into_the_single_run() {
    let r = reference();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("sharded");
    let p = pipeline(dir.path(), &out, 2);
    let p = p.to_str().unwrap();
    yah(&["-q", "graph", "--pipeline", p]);
    // Parts in an arbitrary order, as cluster jobs finish.
    for stage in ["tiles", "views"] {
        for part in ["2/3", "0/3", "1/3"] {
            yah(&["-q", stage, "--pipeline", p, "--shard", part]);
        }
    }
    let got = snapshot(&out);
    assert_same_files(
        &got,
        &r.files,
        |k| dataset_file(k) && !k.contains(".part-"),
        "sharded union",
    );
}

/// linux/capability.h's CAP_DAC_OVERRIDE (libc does not export it).
const CAP_DAC_OVERRIDE: libc::c_ulong = 1;

/// How a write-failure run is held back.
#[derive(Clone, Copy, Debug)]
enum Obstacle {
    /// Files may not grow past this many bytes (RLIMIT_FSIZE, with SIGXFSZ
    /// ignored, so writes fail with EFBIG as they would with ENOSPC on a
    /// full disk).
    FileSize(u64),
    /// The output directory is read-only to the run (mode 0555; a root
    /// run also loses CAP_DAC_OVERRIDE, which would let it write anyway).
    ReadOnly,
}

/// Runs `yah -q <args>` under `obstacle`, expecting it to fail.
fn yah_blocked(args: &[&str], obstacle: Obstacle) -> Output {
    use std::os::unix::process::CommandExt;
    let mut cmd = Command::new(YAH);
    cmd.args(args).env("OMP_WAIT_POLICY", "PASSIVE");
    // SAFETY: setrlimit, signal and prctl are async-signal-safe; nothing
    // else runs in the child before exec.
    unsafe {
        cmd.pre_exec(move || {
            match obstacle {
                Obstacle::FileSize(bytes) => {
                    let lim = libc::rlimit {
                        rlim_cur: bytes,
                        rlim_max: bytes,
                    };
                    if libc::setrlimit(libc::RLIMIT_FSIZE, &lim) != 0 {
                        return Err(std::io::Error::last_os_error());
                    }
                    libc::signal(libc::SIGXFSZ, libc::SIG_IGN);
                }
                Obstacle::ReadOnly => {
                    // Root keeps every capability across exec unless it is
                    // dropped from the bounding set first.
                    if libc::geteuid() == 0
                        && libc::prctl(libc::PR_CAPBSET_DROP, CAP_DAC_OVERRIDE, 0, 0, 0) != 0
                    {
                        return Err(std::io::Error::last_os_error());
                    }
                }
            }
            Ok(())
        });
    }
    let out = cmd.output().expect("yah starts");
    assert!(
        !out.status.success(),
        "yah {args:?} under {obstacle:?} succeeded; it should have failed"
    );
    out
}

/// Temporary files a failed writer left behind.
fn leftovers(dir: &Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with(".yah-tmp-"))
        .collect()
}

#[test]
fn disk_full_and_permission_errors_leave_previous_outputs_intact() {
    use std::os::unix::fs::PermissionsExt;
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("blocked");
    let p = pipeline(dir.path(), &out, 2);
    let p = p.to_str().unwrap();
    for stage in ["graph", "tiles", "views"] {
        yah(&["-q", stage, "--pipeline", p]);
    }
    let before = snapshot(&out);
    // Two shards of each stage go missing, so the stages have work to do.
    let gone = [
        "tiles-00003.parquet",
        "tiles-00007.parquet",
        "views-00002.parquet",
        "views-00005.parquet",
    ];
    for g in gone {
        assert!(before.contains_key(g), "{g} was not written");
        std::fs::remove_file(out.join(g)).unwrap();
    }
    let smallest = ["locations.parquet", gone[0], gone[2]]
        .iter()
        .map(|k| before[*k].len() as u64)
        .min()
        .unwrap();
    let intact = |what: &str| {
        let now = snapshot(&out);
        for (k, v) in &now {
            assert!(before.get(k) == Some(v), "{what}: {k} changed or appeared");
        }
        for k in before.keys().filter(|k| !gone.contains(&k.as_str())) {
            assert!(now.contains_key(k), "{what}: {k} disappeared");
        }
        let left = leftovers(&out);
        assert!(left.is_empty(), "{what}: temporary files left: {left:?}");
    };

    // A full disk: every stage's rewrite fails, nothing written is harmed.
    let full = Obstacle::FileSize(smallest / 2);
    for stage in ["graph", "tiles", "views"] {
        let o = yah_blocked(&["-q", stage, "--pipeline", p], full);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(
            err.contains(out.to_str().unwrap()) && err.contains("free some disk space"),
            "{stage}: the error should name the file and say what to do:\n{err}"
        );
        intact(&format!("{stage} on a full disk"));
    }

    // A read-only output directory.
    std::fs::set_permissions(&out, std::fs::Permissions::from_mode(0o555)).unwrap();
    for stage in ["graph", "tiles", "views"] {
        let o = yah_blocked(&["-q", stage, "--pipeline", p], Obstacle::ReadOnly);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(
            err.contains(out.to_str().unwrap()) && err.contains("make the directory writable"),
            "{stage}: the error should name the directory and say what to do:\n{err}"
        );
        intact(&format!("{stage} in a read-only directory"));
    }
    std::fs::set_permissions(&out, std::fs::Permissions::from_mode(0o755)).unwrap();

    // Once the obstacle is gone, a rerun completes the dataset exactly.
    for stage in ["graph", "tiles", "views"] {
        yah(&["-q", stage, "--pipeline", p]);
    }
    assert_same_files(&snapshot(&out), &before, |_| true, "after the obstacles");
}
