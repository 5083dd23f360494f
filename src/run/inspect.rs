//! `plugflow plot DIR` and `plugflow analyze DIR`: pictures and plug statistics of a
//! run, finished or still going, from its newest checkpoint — nothing is re-run.

use super::resume::newest_valid_state;
use super::{plug_line_through, plug_model_velocity, RunError};
use crate::analysis::conveying::{ConveyingAnalysis, ConveyingStatistics};
use crate::analysis::tracking::WindowStart;
use crate::case::{Case, WindowStartCase};
use crate::output::recorder::Recorder;
use crate::output::write_atomic;
use std::path::Path;

fn load(dir: &Path) -> Result<(Case, super::RunState), RunError> {
    let case_path = dir.join("case.toml");
    let case = Case::load(Some(&case_path), &[])?;
    super::refuse_three_d(&case, "analyze")?;
    let state = newest_valid_state(dir, &case, &case_path)?;
    Ok((case, state))
}

fn analysis_of(case: &Case, state: &super::RunState) -> Option<ConveyingAnalysis> {
    let s = state.analysis.clone()?;
    let p = &case.particles;
    ConveyingAnalysis::from_state(case.pipe.width, case.pipe.height, p.diameter, s).ok()
}

/// Redraws the run's pictures (snapshots, space-time diagram, G against time) from
/// its newest checkpoint; those of a 3-D run from its frames and time series.
pub fn plot(dir: &Path) -> Result<(), RunError> {
    let case = Case::load(Some(&dir.join("case.toml")), &[])?;
    if case.pipe.shape.solid().is_some() {
        return super::plot3d::plot3d(dir, &case);
    }
    let (case, state) = load(dir)?;
    let analysis = analysis_of(&case, &state);
    let mut recorder = Recorder::new(dir, case.time.duration, 0);
    recorder.restore(state.recorder.clone());
    let line = analysis.as_ref().and_then(|a| {
        let s = a.statistics(window_start(&case, None)).ok()?;
        plug_line_through(a, s.plug_velocity, s.analysis_window)
    });
    let diameter = (case.particles.count > 0).then_some(case.particles.diameter);
    recorder
        .write_pictures(case.pipe.width, case.pipe.height, diameter, line)
        .map_err(|e| RunError::Io {
            path: dir.to_path_buf(),
            source: std::io::Error::other(e.to_string()),
        })
}

fn window_start(case: &Case, window: Option<(f64, f64)>) -> WindowStart {
    match (window, case.analysis.window_start) {
        (Some((t0, _)), _) => WindowStart::Given(t0),
        (None, WindowStartCase::Time(t)) => WindowStart::Given(t),
        (None, WindowStartCase::Word(_)) => WindowStart::Automatic,
    }
}

/// Recomputes the plug statistics over `window` (default: the case's) from the newest
/// checkpoint, with the plugs detected again at `threshold` if given, and updates the
/// plug figures of `summary.json`.
pub fn analyze(
    dir: &Path,
    window: Option<(f64, f64)>,
    threshold: Option<f64>,
) -> Result<ConveyingStatistics, RunError> {
    let case = Case::load(Some(&dir.join("case.toml")), &[])?;
    let three_d = case.pipe.shape.solid().is_some();
    let analysis = if three_d {
        if let Some(t) = threshold {
            return Err(RunError::Analysis {
                reason: format!(
                    "--threshold {t}: detecting a 3-D run's plugs again at another threshold \
                     is not there yet (the window is)"
                ),
            });
        }
        super::three_d::analysis_of_checkpoint(dir, &case)?
    } else {
        let (_, state) = load(dir)?;
        analysis_of(&case, &state)
    };
    let mut analysis = analysis.ok_or_else(|| RunError::Analysis {
        reason: "this run has no plug analysis (it needs particles in a periodic pipe)".into(),
    })?;
    if let Some(t) = threshold {
        let grid = crate::case::build::setup(&case).grid;
        let gas = case.gas_is_solved().then_some(&grid);
        analysis = analysis
            .with_threshold(gas, t)
            .map_err(|e| RunError::Analysis {
                reason: e.to_string(),
            })?;
    }
    let stats = analysis
        .statistics_until(window_start(&case, window), window.map(|w| w.1))
        .map_err(|e| RunError::Analysis {
            reason: e.to_string(),
        })?;
    update_summary(dir, &case, &stats)?;
    Ok(stats)
}

/// Sets the plug figures in `summary.json` (kept otherwise; created if absent).
fn update_summary(dir: &Path, case: &Case, s: &ConveyingStatistics) -> Result<(), RunError> {
    let path = dir.join("summary.json");
    let mut summary: serde_json::Map<String, serde_json::Value> = std::fs::read_to_string(&path)
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok())
        .unwrap_or_default();
    let ug = case.gas.superficial_velocity;
    let model = plug_model_velocity(case, s.plug_voidage, s.mean_voidage);
    let figures = [
        ("analysis_window", serde_json::json!(s.analysis_window)),
        ("plug_velocity", serde_json::json!(s.plug_velocity)),
        (
            "plug_velocity_particles",
            serde_json::json!(s.plug_velocity_particles),
        ),
        ("plug_length", serde_json::json!(s.plug_length)),
        ("plug_count", serde_json::json!(s.plug_count)),
        ("slip_velocity", serde_json::json!(ug - s.plug_velocity)),
        (
            "particles_between_plugs",
            serde_json::json!(s.particles_between_plugs),
        ),
        ("plug_voidage", finite(s.plug_voidage)),
        ("mean_voidage", finite(s.mean_voidage)),
        ("pressure_gradient", finite(s.pressure_gradient)),
        ("plug_velocity_model", serde_json::json!(model)),
    ];
    for (key, value) in figures {
        summary.insert(key.to_string(), value);
    }
    let text = serde_json::to_string_pretty(&summary).expect("summary serializes");
    write_atomic(&path, text.as_bytes()).map_err(|source| RunError::Io { path, source })
}

fn finite(x: f64) -> serde_json::Value {
    if x.is_finite() {
        serde_json::json!(x)
    } else {
        serde_json::Value::Null
    }
}
