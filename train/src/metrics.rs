//! Training metrics: `metrics.csv` (per step), `val.csv` (per epoch) and
//! the loss-curve PNG.

use std::path::Path;

use plotters::prelude::*;

use super::TrainError;

/// One training step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepRow {
    /// Optimiser step (1-based).
    pub step: u64,
    /// Epoch (0-based).
    pub epoch: usize,
    /// Total loss.
    pub loss: f64,
    /// Learning rate used.
    pub lr: f64,
    /// Samples (location × augmentation pairs) per second of this step.
    pub samples_per_s: f64,
}

/// One validation pass.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ValRow {
    /// Epochs done.
    pub epoch: usize,
    /// Image→tile top-1% recall on the held-out split.
    pub recall_top1pct: f64,
    /// The recall a random ranking would give.
    pub chance: f64,
}

/// The CSV header of [`StepRow`]s.
pub const STEP_HEADER: &str = "step,epoch,loss,lr,samples_per_s";

/// Writes step rows as CSV atomically.
pub fn write_steps(path: &Path, rows: &[StepRow]) -> Result<(), TrainError> {
    yah::store::write_atomic(path, |w| {
        writeln!(w, "{STEP_HEADER}")?;
        for r in rows {
            writeln!(
                w,
                "{},{},{:.6},{:.3e},{:.2}",
                r.step, r.epoch, r.loss, r.lr, r.samples_per_s
            )?;
        }
        Ok(())
    })?;
    Ok(())
}

/// Reads the numeric rows of a metrics CSV of an earlier run (for
/// `--resume`), `width` fields each; a bad line is an error naming it.
fn read_numeric(path: &Path, width: usize) -> Result<Vec<Vec<f64>>, TrainError> {
    let text = std::fs::read_to_string(path).map_err(|e| yah::store::StoreError::io(path, e))?;
    text.lines()
        .enumerate()
        .skip(1)
        .map(|(n, line)| {
            let f: Result<Vec<f64>, _> = line.split(',').map(str::parse::<f64>).collect();
            f.ok().filter(|f| f.len() == width).ok_or_else(|| {
                TrainError::Data(format!(
                    "{}: line {}: not a metrics row; delete the file to start afresh",
                    path.display(),
                    n + 1
                ))
            })
        })
        .collect()
}

/// Reads the step rows of an earlier run.
pub fn read_steps(path: &Path) -> Result<Vec<StepRow>, TrainError> {
    Ok(read_numeric(path, 5)?
        .into_iter()
        .map(|f| StepRow {
            step: f[0] as u64,
            epoch: f[1] as usize,
            loss: f[2],
            lr: f[3],
            samples_per_s: f[4],
        })
        .collect())
}

/// Reads the validation rows of an earlier run.
pub fn read_val(path: &Path) -> Result<Vec<ValRow>, TrainError> {
    Ok(read_numeric(path, 3)?
        .into_iter()
        .map(|f| ValRow {
            epoch: f[0] as usize,
            recall_top1pct: f[1],
            chance: f[2],
        })
        .collect())
}

/// Writes validation rows as CSV atomically.
pub fn write_val(path: &Path, rows: &[ValRow]) -> Result<(), TrainError> {
    yah::store::write_atomic(path, |w| {
        writeln!(w, "epoch,recall_top1pct,chance")?;
        for r in rows {
            writeln!(w, "{},{:.4},{:.4}", r.epoch, r.recall_top1pct, r.chance)?;
        }
        Ok(())
    })?;
    Ok(())
}

fn register_font() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let bytes: &'static [u8] = include_bytes!("../../assets/fonts/DejaVuSansMono.ttf");
        // A bundled, known-good font: failure here is a build defect.
        register_font_checked(bytes);
    });
}

fn register_font_checked(bytes: &'static [u8]) {
    if plotters::style::register_font("sans-serif", FontStyle::Normal, bytes).is_err() {
        log::warn!("the bundled font did not load; the loss plot will fail");
    }
}

/// Draws the loss curve (per step, with a moving average) to a PNG.
pub fn plot_loss(path: &Path, rows: &[StepRow]) -> Result<(), TrainError> {
    register_font();
    let err =
        |e: &dyn std::fmt::Display| TrainError::Data(format!("{}: plotting: {e}", path.display()));
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let tmp = dir.join(".yah-tmp-loss.png");
    {
        let root = BitMapBackend::new(&tmp, (800, 480)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(&e))?;
        let max_step = rows.last().map_or(1, |r| r.step).max(1);
        let (lo, hi) = rows.iter().fold((f64::MAX, f64::MIN), |(lo, hi), r| {
            (lo.min(r.loss), hi.max(r.loss))
        });
        let (lo, hi) = if rows.is_empty() {
            (0.0, 1.0)
        } else {
            (lo * 0.95, hi * 1.05 + 1e-6)
        };
        let mut chart = ChartBuilder::on(&root)
            .caption("training loss", ("sans-serif", 22))
            .margin(12)
            .x_label_area_size(36)
            .y_label_area_size(60)
            .build_cartesian_2d(0u64..max_step, lo..hi)
            .map_err(|e| err(&e))?;
        chart
            .configure_mesh()
            .x_desc("step")
            .y_desc("loss")
            .draw()
            .map_err(|e| err(&e))?;
        chart
            .draw_series(LineSeries::new(
                rows.iter().map(|r| (r.step, r.loss)),
                RGBColor(160, 190, 230),
            ))
            .map_err(|e| err(&e))?;
        let w = (rows.len() / 20).max(1);
        let smooth = rows.windows(w).map(|win| {
            let m = win.iter().map(|r| r.loss).sum::<f64>() / w as f64;
            (win[w - 1].step, m)
        });
        chart
            .draw_series(LineSeries::new(smooth, BLUE.stroke_width(2)))
            .map_err(|e| err(&e))?;
        root.present().map_err(|e| err(&e))?;
    }
    std::fs::rename(&tmp, path).map_err(|e| yah::store::StoreError::io(path, e))?;
    Ok(())
}
