//! `plugflow run`: builds the simulation of a case, steps it to the end, writes the
//! run folder. This is the application layer: it alone knows about files and the
//! terminal; the physics below it does not.

use crate::case::{Case, CaseError};
use crate::output::timeseries::{Row, TimeSeriesWriter};
use crate::output::write_atomic;
use crate::simulation::{Simulation, SimulationError};
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Why a run did not finish.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    #[error(transparent)]
    Case(#[from] CaseError),
    /// The run folder already holds a finished run.
    #[error("run folder {0} already holds a run (summary.json or timeseries.csv); choose another --out, or pass --overwrite")]
    Occupied(PathBuf),
    #[error(transparent)]
    Simulation(#[from] SimulationError),
    #[error("writing {path}: {source}")]
    Io { path: PathBuf, source: std::io::Error },
}

impl RunError {
    /// Exit status: 2 for bad input, 1 for a failure during the run.
    pub fn exit_status(&self) -> u8 {
        match self {
            RunError::Case(_) | RunError::Occupied(_) => 2,
            RunError::Simulation(e) if e.is_bad_input() => 2,
            RunError::Simulation(_) | RunError::Io { .. } => 1,
        }
    }
}

/// How a run is carried out (not part of the physics).
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// Run folder.
    pub dir: PathBuf,
    /// Replace a finished run in `dir`.
    pub overwrite: bool,
    /// Show a progress bar on the terminal.
    pub progress: bool,
}

/// `summary.json`: the figures of a finished run.
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    pub particles: usize,
    pub superficial_gas_velocity: f64,
    pub simulated_time: f64,
    pub steps: u64,
    pub wall_time: f64,
    pub particle_steps_per_second: f64,
    /// Mean driving pressure gradient G over the run [Pa/m] (gas runs).
    pub pressure_gradient: Option<f64>,
    pub final_kinetic_energy: Option<f64>,
    pub collisions: u64,
    pub max_overlap: f64,
}

impl Summary {
    /// One line for the terminal.
    pub fn brief(&self) -> String {
        let mut s = format!(
            "simulated {:.4} s in {} steps, {:.1} s wall time",
            self.simulated_time, self.steps, self.wall_time
        );
        if let Some(g) = self.pressure_gradient {
            s.push_str(&format!(", mean G = {g:.1} Pa/m"));
        }
        if self.particles > 0 {
            s.push_str(&format!(", {:.3e} particle-steps/s", self.particle_steps_per_second));
        }
        s
    }
}

fn io_error(path: &Path) -> impl FnOnce(std::io::Error) -> RunError + '_ {
    move |source| RunError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// Refuses to write into a folder that holds a finished run, unless told to.
fn prepare_folder(options: &RunOptions) -> Result<(), RunError> {
    let dir = &options.dir;
    let occupied = dir.join("summary.json").exists() || dir.join("timeseries.csv").exists();
    if occupied && !options.overwrite {
        return Err(RunError::Occupied(dir.clone()));
    }
    std::fs::create_dir_all(dir).map_err(io_error(dir))
}

/// Runs a checked case to the end and writes its run folder.
pub fn run(case: &Case, options: &RunOptions) -> Result<Summary, RunError> {
    // Build everything before touching the folder: a case that cannot start writes nothing.
    let mut simulation = Simulation::new(&crate::case::build::setup(case))?;
    prepare_folder(options)?;
    let dir = &options.dir;
    let case_path = dir.join("case.toml");
    write_atomic(&case_path, case.to_toml().as_bytes()).map_err(io_error(&case_path))?;
    let series_path = dir.join("timeseries.csv");
    let mut series = TimeSeriesWriter::create(&series_path).map_err(io_error(&series_path))?;

    let total_steps = (case.time.duration / case.time.step).round() as u64;
    let steps_per_output = ((case.output.every / case.time.step).round() as u64).max(1);
    let progress = Progress::new(options.progress, total_steps);
    let started = Instant::now();
    let mut g_sum = 0.0;
    let mut g_rows = 0usize;
    let mut collisions = 0u64;
    let mut max_overlap: f64 = 0.0;
    let mut last = simulation.sample();
    series.write(&last).map_err(io_error(&series_path))?;
    while simulation.steps() < total_steps {
        simulation.step()?;
        if simulation.steps() % steps_per_output == 0 || simulation.steps() == total_steps {
            last = simulation.sample();
            series.write(&last).map_err(io_error(&series_path))?;
            if last.pressure_gradient.is_finite() {
                g_sum += last.pressure_gradient;
                g_rows += 1;
            }
            collisions += last.collisions;
            max_overlap = max_overlap.max(if last.max_overlap.is_nan() { 0.0 } else { last.max_overlap });
            progress.update(simulation.steps(), &last);
        }
    }
    progress.finish();
    let wall_time = started.elapsed().as_secs_f64();
    let particles = case.particles.count;
    let summary = Summary {
        particles,
        superficial_gas_velocity: case.gas.superficial_velocity,
        simulated_time: simulation.time(),
        steps: simulation.steps(),
        wall_time,
        particle_steps_per_second: particles as f64 * simulation.steps() as f64 / wall_time.max(1e-9),
        pressure_gradient: (g_rows > 0).then(|| g_sum / g_rows as f64),
        final_kinetic_energy: last.kinetic_energy.is_finite().then_some(last.kinetic_energy),
        collisions,
        max_overlap,
    };
    let summary_path = dir.join("summary.json");
    let json = serde_json::to_string_pretty(&summary).expect("summary serializes");
    write_atomic(&summary_path, json.as_bytes()).map_err(io_error(&summary_path))?;
    Ok(summary)
}

/// The terminal progress bar: simulated time, ETA and the live figures.
struct Progress {
    bar: Option<indicatif::ProgressBar>,
}

impl Progress {
    fn new(enabled: bool, total_steps: u64) -> Self {
        let bar = enabled.then(|| {
            let bar = indicatif::ProgressBar::new(total_steps);
            bar.set_style(
                indicatif::ProgressStyle::with_template("{bar:30} {percent:>3}% eta {eta} | {msg}")
                    .expect("valid template"),
            );
            bar
        });
        Progress { bar }
    }

    fn update(&self, steps: u64, row: &Row) {
        if let Some(bar) = &self.bar {
            bar.set_position(steps);
            let mut msg = format!("t = {:.3} s", row.time);
            if row.pressure_gradient.is_finite() {
                msg.push_str(&format!(", G = {:.0} Pa/m", row.pressure_gradient));
            }
            if row.mean_particle_vy.is_finite() {
                msg.push_str(&format!(", <v_p> = {:.3} m/s", row.mean_particle_vy));
            }
            bar.set_message(msg);
        }
    }

    fn finish(&self) {
        if let Some(bar) = &self.bar {
            bar.finish_and_clear();
        }
    }
}
