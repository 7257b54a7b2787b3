//! Progress bars and verbosity, shared by every long-running stage.

use std::sync::atomic::{AtomicI8, Ordering};

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

static VERBOSITY: AtomicI8 = AtomicI8::new(0);

/// Sets the global verbosity: negative is quiet, 0 normal, positive verbose.
pub fn set_verbosity(v: i8) {
    VERBOSITY.store(v, Ordering::Relaxed);
}

/// The global verbosity set by `-v` / `-q`.
pub fn verbosity() -> i8 {
    VERBOSITY.load(Ordering::Relaxed)
}

/// A progress bar over `len` items with a message, hidden under `-q`.
///
/// Bars draw to stderr and only when it is a terminal, so logs and CI output
/// stay clean.
pub fn bar(len: u64, msg: &str) -> ProgressBar {
    if verbosity() < 0 {
        return ProgressBar::hidden();
    }
    let pb = ProgressBar::with_draw_target(Some(len), ProgressDrawTarget::stderr());
    pb.set_style(
        ProgressStyle::with_template("{msg:>12} [{bar:40}] {pos}/{len} ({per_sec}, eta {eta})")
            .expect("static template")
            .progress_chars("=> "),
    );
    pb.set_message(msg.to_string());
    pb
}

/// A spinner for work of unknown length (e.g. reading blobs), hidden under `-q`.
pub fn spinner(msg: &str) -> ProgressBar {
    if verbosity() < 0 {
        return ProgressBar::hidden();
    }
    let pb = ProgressBar::new_spinner();
    pb.set_message(msg.to_string());
    pb.enable_steady_tick(std::time::Duration::from_millis(120));
    pb
}
