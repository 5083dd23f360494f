//! `plugflow run`: builds the simulation of a case, steps it to the end, writes the
//! run folder. This is the application layer: it alone knows about files and the
//! terminal; the physics below it does not.

use crate::analysis::conveying::{batch_standard_error, ConveyingAnalysis, ConveyingStatistics};
use crate::analysis::plug_model::{minimum_fluidization_velocity, plug_velocity, HeldFlux};
use crate::analysis::plugs::PlugSettings;
use crate::analysis::tracking::WindowStart;
use crate::case::{AxialBoundary, Case, CaseError, DriveKind, WindowStartCase};
use crate::output::checkpoint::CheckpointError;
use crate::output::pictures::PlugLine;
use crate::output::recorder::Recorder;
use crate::output::timeseries::Row;
use crate::output::write_atomic;
use crate::simulation::{Simulation, SimulationError};
use serde::{Deserialize, Serialize};
use session::Session;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};

mod inspect;
mod plot3d;
mod resume;
mod session;
mod three_d;

pub use three_d::{resume3d, run3d, run3d_until, Run3State, Summary3};

pub use inspect::{analyze, plot};
pub use resume::{resume, resume_with_bar};
pub use session::RunState;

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
    /// The 3-D simulation could not be built or stepped.
    #[error(transparent)]
    Simulation3(#[from] crate::simulation3::Simulation3Error),
    /// A checkpoint that cannot be resumed from.
    #[error(transparent)]
    Checkpoint(#[from] CheckpointError),
    /// The run folder's time series does not go as far as its checkpoint.
    #[error("cannot resume: {path} does not fit the checkpoint: {reason}")]
    SeriesMismatch { path: PathBuf, reason: String },
    /// The plug statistics asked for cannot be computed.
    #[error("plug analysis: {reason}")]
    Analysis { reason: String },
    #[error("writing {path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    /// The run's threads could not be started.
    #[error("could not start {count} threads for the run: {source}")]
    Threads {
        count: usize,
        source: std::io::Error,
    },
    /// Stopped on request (Ctrl-C) after saving a checkpoint of the step reached.
    #[error("stopped at t = {time:.5} s with a checkpoint there; continue with `plugflow resume {}`", dir.display())]
    Stopped { dir: PathBuf, time: f64 },
}

/// Set by [`request_stop`]; read once per step by every run of the process.
static STOP_REQUESTED: AtomicBool = AtomicBool::new(false);

/// Asks every run of this process to save a checkpoint at its next step and stop there
/// with [`RunError::Stopped`] (the command line's Ctrl-C handler calls it).
pub fn request_stop() {
    STOP_REQUESTED.store(true, Ordering::Relaxed);
}

/// Whether [`request_stop`] has been called.
pub fn stop_requested() -> bool {
    STOP_REQUESTED.load(Ordering::Relaxed)
}

impl RunError {
    /// Exit status: 2 for bad input, 1 for a failure during the run.
    pub fn exit_status(&self) -> u8 {
        match self {
            RunError::Case(_)
            | RunError::Occupied(_)
            | RunError::Checkpoint(_)
            | RunError::SeriesMismatch { .. }
            | RunError::Analysis { .. } => 2,
            RunError::Simulation(e) if e.is_bad_input() => 2,
            RunError::Simulation(_) | RunError::Io { .. } | RunError::Threads { .. } => 1,
            RunError::Simulation3(crate::simulation3::Simulation3Error::Coupling(_)) => 2,
            RunError::Simulation3(_) => 1,
            // 128 + SIGINT, as a shell reports a program stopped by Ctrl-C.
            RunError::Stopped { .. } => 130,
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
    /// Threads for the run's step (`--threads`; the 3-D particle step, docs/running.md,
    /// "Threads"); the slice's step runs on one.
    pub threads: usize,
}

/// `summary.json`: the figures of a finished run. Plug figures are over the analysis
/// window (`analysis_window`); they are absent when no plug could be tracked. Each
/// window figure has its standard error beside it (`_stderr`, batch means over
/// [`crate::analysis::conveying::BATCHES`] batches of the window; absent when fewer than two batches give it).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    pub particles: usize,
    /// U_g [m/s].
    pub superficial_gas_velocity: f64,
    pub simulated_time: f64,
    pub steps: u64,
    /// [t0, t1] \[s\].
    pub analysis_window: Option<[f64; 2]>,
    /// U_p from the distance plugs travel [m/s].
    pub plug_velocity: Option<f64>,
    #[serde(default)]
    pub plug_velocity_stderr: Option<f64>,
    /// Mean axial velocity of the particles inside plugs [m/s].
    pub plug_velocity_particles: Option<f64>,
    #[serde(default)]
    pub plug_velocity_particles_stderr: Option<f64>,
    /// Mean plug length \[m\].
    pub plug_length: Option<f64>,
    #[serde(default)]
    pub plug_length_stderr: Option<f64>,
    /// Mean number of plugs.
    pub plug_count: Option<f64>,
    #[serde(default)]
    pub plug_count_stderr: Option<f64>,
    /// U_s = U_g - U_p [m/s].
    pub slip_velocity: Option<f64>,
    #[serde(default)]
    pub slip_velocity_stderr: Option<f64>,
    /// Mean driving pressure gradient G [Pa/m] over the analysis window (over the
    /// whole run when there is no window).
    pub pressure_gradient: Option<f64>,
    #[serde(default)]
    pub pressure_gradient_stderr: Option<f64>,
    /// Mean G over every gas step of the analysis window (of the run without one)
    /// [Pa/m]. `pressure_gradient` averages G at the output instants (the paper's
    /// figure, kept as it was), a noisy sample where G fluctuates from step to step.
    #[serde(default)]
    pub mean_pressure_gradient: Option<f64>,
    #[serde(default)]
    pub mean_pressure_gradient_stderr: Option<f64>,
    /// Mean fraction of the particles between plugs.
    pub particles_between_plugs: Option<f64>,
    #[serde(default)]
    pub particles_between_plugs_stderr: Option<f64>,
    /// Mean 3-D voidage inside plugs, as the gas sees it.
    pub plug_voidage: Option<f64>,
    #[serde(default)]
    pub plug_voidage_stderr: Option<f64>,
    /// Domain-mean 3-D voidage.
    pub mean_voidage: Option<f64>,
    #[serde(default)]
    pub mean_voidage_stderr: Option<f64>,
    /// U_p of the frictionless 1-D plug model with this run's plug voidage and mean
    /// solids fraction, for the driver in use (docs/model.md §6.2).
    pub plug_velocity_model: Option<f64>,
    #[serde(default)]
    pub plug_velocity_model_stderr: Option<f64>,
    /// The particles' buoyant weight along the pipe over its volume,
    /// `N m g cos(theta) (1 - rho_g/rho_p) / (W H d_p)` [Pa/m] (`theta` the inclination,
    /// `rho_g = 0` without gas).
    #[serde(default)]
    pub weight_gradient: Option<f64>,
    /// Minus the side walls' mean axial force on the particles over the pipe's
    /// volume [Pa/m], over the analysis window (the whole run without one): the
    /// share of `G` the walls take, `mean_pressure_gradient ~ weight_gradient +
    /// wall_friction_gradient` at steady state.
    #[serde(default)]
    pub wall_friction_gradient: Option<f64>,
    #[serde(default)]
    pub wall_friction_gradient_stderr: Option<f64>,
    /// Why there are no plug figures, when there are none.
    pub plug_analysis_note: Option<String>,
    pub final_kinetic_energy: Option<f64>,
    pub collisions: u64,
    /// Largest overlap seen, as a fraction of d_p.
    pub max_overlap: f64,
    pub wall_time: f64,
    pub particle_steps_per_second: f64,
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
        if let (Some(up), Some(lp)) = (self.plug_velocity, self.plug_length) {
            s.push_str(&format!(", U_p = {up:.3} m/s, plug length {lp:.3} m"));
        }
        if self.particles > 0 {
            s.push_str(&format!(
                ", {:.3e} particle-steps/s",
                self.particle_steps_per_second
            ));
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
    run_to_end(case, options, |total| {
        Progress::new(options.progress, total)
    })
}

/// [`run`] with its progress on `bar` (one line of an `indicatif::MultiProgress`, so
/// that runs in parallel each show their own), labelled `label`; `options.progress` is
/// not consulted.
pub fn run_with_bar(
    case: &Case,
    options: &RunOptions,
    bar: indicatif::ProgressBar,
    label: &str,
) -> Result<Summary, RunError> {
    if case.pipe.shape.solid().is_some() {
        // A 3-D run in a sweep: its summary's slice figures make the sweep's row.
        let summary = three_d::run3d_with(case, options, |total| Progress::on(bar, total, label))?;
        return Ok(summary.figures);
    }
    run_to_end(case, options, |total| Progress::on(bar, total, label))
}

/// Starts the run, steps it to the end under the progress bar `progress(total_steps)`
/// makes, and writes its summary.
fn run_to_end(
    case: &Case,
    options: &RunOptions,
    progress: impl FnOnce(u64) -> Progress,
) -> Result<Summary, RunError> {
    let mut session = start(case, options)?;
    let total = session.schedule.total_steps;
    let progress = progress(total);
    let advanced = session.advance(total, &progress);
    progress.finish();
    advanced?;
    session.finish()
}

/// Runs a checked case up to step `stop` only and leaves a checkpoint there, as a
/// run stopped at that moment would (continue it with [`resume`]).
pub fn run_until(case: &Case, options: &RunOptions, stop: u64) -> Result<(), RunError> {
    let mut session = start(case, options)?;
    let progress = Progress::new(options.progress, session.schedule.total_steps);
    session.advance(stop, &progress)?;
    progress.finish();
    session.save_checkpoint()
}

/// Builds the simulation, then prepares the folder and writes `case.toml` and the
/// first row.
fn start<'a>(case: &'a Case, options: &RunOptions) -> Result<Session<'a>, RunError> {
    if case.pipe.shape.solid().is_some() {
        return Err(RunError::Case(CaseError::Invalid {
            section: "pipe",
            key: "shape",
            value: format!("{:?}", case.pipe.shape).to_lowercase(),
            allowed: "the slice's session runs `slice` cases; a 3-D case runs with `run3d` (as `plugflow run` and sweeps call it)".into(),
        }));
    }
    // Build everything before touching the folder: a case that cannot start writes nothing.
    let simulation = Simulation::new(&crate::case::build::setup(case))?;
    let analysis = plug_analysis(case);
    prepare_folder(options)?;
    let dir = &options.dir;
    let folder = crate::output::checkpoint::folder(dir);
    crate::output::checkpoint::remove_all(dir).map_err(io_error(&folder))?;
    // A replaced run's summary must not outlive it (it would pass for this run's).
    let summary = dir.join("summary.json");
    if summary.exists() {
        std::fs::remove_file(&summary).map_err(io_error(&summary))?;
    }
    let case_path = dir.join("case.toml");
    write_atomic(&case_path, case.to_toml().as_bytes()).map_err(io_error(&case_path))?;
    Session::start(case, dir, simulation, analysis)
}

/// The slice's `what` (its resume, as sweeps call it) refuses a 3-D run folder.
fn refuse_three_d(case: &Case, what: &str) -> Result<(), RunError> {
    if case.pipe.shape.solid().is_none() {
        return Ok(());
    }
    Err(RunError::Case(CaseError::Invalid {
        section: "pipe",
        key: "shape",
        value: format!("{:?}", case.pipe.shape).to_lowercase(),
        allowed: format!(
            "the slice's {what} takes `slice` runs; a 3-D run resumes with `plugflow resume DIR`"
        ),
    }))
}

/// Whether the run folder `dir` holds a 3-D run (its `case.toml` reads and names a
/// 3-D shape).
pub fn folder_is_three_d(dir: &Path) -> bool {
    Case::load(Some(&dir.join("case.toml")), &[])
        .is_ok_and(|case| case.pipe.shape.solid().is_some())
}

/// Steps of a whole run of `case`.
pub fn total_steps(case: &Case) -> u64 {
    session::Schedule::of(case).total_steps
}

/// Plug analysis for runs with particles in a periodic pipe.
fn plug_analysis(case: &Case) -> Option<ConveyingAnalysis> {
    if case.particles.count == 0 || case.pipe.axial != AxialBoundary::Periodic {
        return None;
    }
    let mut settings = PlugSettings::for_particle_diameter(case.particles.diameter);
    settings.threshold = case.analysis.threshold;
    ConveyingAnalysis::new(
        case.pipe.width,
        case.pipe.height,
        case.particles.diameter,
        settings,
    )
    .ok()
}

/// One output: the time-series row with the plugs of this moment when analysed, and
/// what the recorder keeps (ParaView files, picture data).
fn observe(
    simulation: &mut Simulation,
    mut analysis: Option<&mut ConveyingAnalysis>,
    recorder: &mut Recorder,
) -> Result<Row, RunError> {
    let row = plug_row(simulation, analysis.as_deref_mut());
    let profile = analysis.as_deref().map(|a| (a.profile(), a.bin_height()));
    recorder
        .observe(
            simulation,
            profile,
            row.pressure_gradient,
            row.plug_particle_velocity,
        )
        .map_err(|source| RunError::Io {
            path: recorder.dir().to_path_buf(),
            source,
        })?;
    Ok(row.row)
}

/// A time-series row and the mean axial velocity of the particles in plugs.
struct PlugRow {
    row: Row,
    pressure_gradient: f64,
    plug_particle_velocity: f64,
}

fn plug_row(simulation: &mut Simulation, analysis: Option<&mut ConveyingAnalysis>) -> PlugRow {
    let mut row = simulation.sample();
    let mut plug_particle_velocity = f64::NAN;
    if let (Some(analysis), Some(particles)) = (analysis, simulation.particles()) {
        let gas = match (simulation.gas_state(), simulation.cell_voidage()) {
            (Some(g), Some(eps)) => Some((simulation.grid(), eps, g.driving_gradient)),
            _ => None,
        };
        let means = (row.wall_axial_force, row.mean_pressure_gradient);
        if let Ok(snapshot) = analysis.record(row.time, &particles.y, &particles.vy, gas, means) {
            let n = snapshot.plugs.len();
            row.plug_count = n as f64;
            row.mean_plug_length = if n > 0 {
                snapshot.plugs.iter().map(|p| p.length).sum::<f64>() / n as f64
            } else {
                0.0
            };
            let members: usize = snapshot.plugs.iter().map(|p| p.particle_count).sum();
            if members > 0 {
                let momentum: f64 = snapshot
                    .plugs
                    .iter()
                    .map(|p| p.mean_velocity * p.particle_count as f64)
                    .sum();
                plug_particle_velocity = momentum / members as f64;
            }
        }
    }
    PlugRow {
        pressure_gradient: row.pressure_gradient,
        row,
        plug_particle_velocity,
    }
}

/// The measured U_p drawn through the longest plug track, at its first point inside
/// the analysis window.
fn plug_line(analysis: &ConveyingAnalysis, summary: &Summary) -> Option<PlugLine> {
    plug_line_through(analysis, summary.plug_velocity?, summary.analysis_window?)
}

/// A line of slope `velocity` through the longest track at its first point in `window`.
fn plug_line_through(
    analysis: &ConveyingAnalysis,
    velocity: f64,
    window: [f64; 2],
) -> Option<PlugLine> {
    let track = analysis
        .tracker()
        .tracks()
        .iter()
        .max_by_key(|t| t.times.len())?;
    let k = track.times.iter().position(|&t| t >= window[0])?;
    Some(PlugLine {
        time: track.times[k],
        position: track.centres[k],
        velocity,
    })
}

/// Tallies over the whole run.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
struct RunTally {
    g_sum: f64,
    g_rows: usize,
    collisions: u64,
    max_overlap: f64,
    /// Sum of `wall_axial_force` over the rows, and their number.
    wall_force_sum: f64,
    wall_rows: usize,
    /// Sum of `mean_pressure_gradient` over the rows, and their number.
    #[serde(default)]
    mean_g_sum: f64,
    #[serde(default)]
    mean_g_rows: usize,
}

impl RunTally {
    fn add(&mut self, row: &Row) {
        self.add_figures(
            row.pressure_gradient,
            row.wall_axial_force,
            row.mean_pressure_gradient,
            row.collisions,
            row.max_overlap,
        );
    }

    /// One output's G, side walls' axial force, mean G over its steps, collisions and
    /// largest overlap (the non-finite ones left out).
    fn add_figures(
        &mut self,
        g: f64,
        wall_force: f64,
        mean_g: f64,
        collisions: u64,
        max_overlap: f64,
    ) {
        if g.is_finite() {
            self.g_sum += g;
            self.g_rows += 1;
        }
        if wall_force.is_finite() {
            self.wall_force_sum += wall_force;
            self.wall_rows += 1;
        }
        if mean_g.is_finite() {
            self.mean_g_sum += mean_g;
            self.mean_g_rows += 1;
        }
        self.collisions += collisions;
        if max_overlap.is_finite() {
            self.max_overlap = self.max_overlap.max(max_overlap);
        }
    }
}

/// What a run's summary is made from beside its case, plug analysis and tally.
#[derive(Debug, Clone, Copy)]
struct RunEnd {
    simulated_time: f64,
    steps: u64,
    /// The pipe's volume \[m^3\]: `W H d_p` for the slice.
    volume: f64,
    final_kinetic_energy: f64,
    wall_time: f64,
}

fn summarise(
    case: &Case,
    analysis: Option<&ConveyingAnalysis>,
    tally: &RunTally,
    end: RunEnd,
) -> Summary {
    let particles = case.particles.count;
    let volume = end.volume;
    let window = match case.analysis.window_start {
        WindowStartCase::Time(t) => WindowStart::Given(t),
        WindowStartCase::Word(_) => WindowStart::Automatic,
    };
    let stats = analysis.map(|a| a.statistics(window));
    let (plugs, note) = match stats {
        Some(Ok(s)) => (Some(s), None),
        Some(Err(e)) => (None, Some(e.to_string())),
        None => (
            None,
            Some("no plug analysis: needs particles in a periodic pipe".to_string()),
        ),
    };
    let batches = match (analysis, plugs) {
        (Some(a), Some(p)) => a.batch_statistics(p.analysis_window),
        _ => Vec::new(),
    };
    let stderr =
        |f: &dyn Fn(&ConveyingStatistics) -> f64| batch_standard_error(batches.iter().map(f));
    let ug = case.gas.superficial_velocity;
    let run_mean_g = (tally.g_rows > 0).then(|| tally.g_sum / tally.g_rows as f64);
    let finite = |x: f64| x.is_finite().then_some(x);
    let model = |p: &ConveyingStatistics| {
        plug_model_velocity(case, p.plug_voidage, p.mean_voidage).unwrap_or(f64::NAN)
    };
    let run_mean_wall =
        (tally.wall_rows > 0).then(|| tally.wall_force_sum / tally.wall_rows as f64);
    let wall_force = plugs
        .and_then(|p| finite(p.wall_axial_force))
        .or(run_mean_wall);
    Summary {
        particles,
        superficial_gas_velocity: ug,
        simulated_time: end.simulated_time,
        steps: end.steps,
        analysis_window: plugs.map(|p| p.analysis_window),
        plug_velocity: plugs.map(|p| p.plug_velocity),
        plug_velocity_stderr: stderr(&|p| p.plug_velocity),
        plug_velocity_particles: plugs.map(|p| p.plug_velocity_particles),
        plug_velocity_particles_stderr: stderr(&|p| p.plug_velocity_particles),
        plug_length: plugs.map(|p| p.plug_length),
        plug_length_stderr: stderr(&|p| p.plug_length),
        plug_count: plugs.map(|p| p.plug_count),
        plug_count_stderr: stderr(&|p| p.plug_count),
        slip_velocity: plugs.map(|p| ug - p.plug_velocity),
        slip_velocity_stderr: stderr(&|p| p.plug_velocity),
        pressure_gradient: plugs
            .and_then(|p| finite(p.pressure_gradient))
            .or(run_mean_g),
        pressure_gradient_stderr: stderr(&|p| p.pressure_gradient),
        mean_pressure_gradient: plugs
            .and_then(|p| finite(p.mean_pressure_gradient))
            .or((tally.mean_g_rows > 0).then(|| tally.mean_g_sum / tally.mean_g_rows as f64)),
        mean_pressure_gradient_stderr: stderr(&|p| p.mean_pressure_gradient),
        particles_between_plugs: plugs.map(|p| p.particles_between_plugs),
        particles_between_plugs_stderr: stderr(&|p| p.particles_between_plugs),
        plug_voidage: plugs.and_then(|p| finite(p.plug_voidage)),
        plug_voidage_stderr: stderr(&|p| p.plug_voidage),
        mean_voidage: plugs.and_then(|p| finite(p.mean_voidage)),
        mean_voidage_stderr: stderr(&|p| p.mean_voidage),
        plug_velocity_model: plugs.and_then(|p| finite(model(&p))),
        plug_velocity_model_stderr: stderr(&model),
        weight_gradient: (particles > 0).then(|| weight_gradient(case, volume)),
        wall_friction_gradient: wall_force.map(|f| (0.0 - f) / volume),
        wall_friction_gradient_stderr: stderr(&|p| (0.0 - p.wall_axial_force) / volume),
        plug_analysis_note: note,
        final_kinetic_energy: finite(end.final_kinetic_energy),
        collisions: tally.collisions,
        max_overlap: tally.max_overlap,
        wall_time: end.wall_time,
        particle_steps_per_second: particles as f64 * end.steps as f64 / end.wall_time.max(1e-9),
    }
}

/// The pipe's volume, `W H d_p` for the slice \[m^3\].
fn pipe_volume(case: &Case) -> f64 {
    case.pipe.width * case.pipe.height * case.particles.diameter
}

/// The particles' buoyant weight over the pipe's volume `V`,
/// `N m g cos(theta) (1 - rho_g/rho_p) / V` [Pa/m] (its axial part in a pipe
/// inclined by theta); `rho_g = 0` without gas.
fn weight_gradient(case: &Case, volume: f64) -> f64 {
    let p = &case.particles;
    let mass = p.density * std::f64::consts::PI * p.diameter.powi(3) / 6.0;
    let gas_density = if case.gas_is_solved() {
        case.gas.density
    } else {
        0.0
    };
    let axial_gravity = case.pipe.gravity_components().0;
    p.count as f64 * mass * axial_gravity * (1.0 - gas_density / p.density) / volume
}

/// U_p of the frictionless 1-D model (docs/model.md §6.2) for this run's plug voidage and
/// mean solids fraction, under the driver in use (none for a fixed pressure gradient).
fn plug_model_velocity(case: &Case, plug_voidage: f64, mean_voidage: f64) -> Option<f64> {
    if !(plug_voidage.is_finite() && mean_voidage.is_finite()) {
        return None;
    }
    let held = match case.gas.drive {
        DriveKind::SuperficialVelocity => HeldFlux::GasSuperficial,
        DriveKind::MixtureFlux => HeldFlux::Mixture,
        DriveKind::PressureGradient => return None,
    };
    let u_mf = minimum_fluidization_velocity(
        plug_voidage,
        case.particles.diameter,
        case.particles.density,
        case.gas.density,
        case.gas.viscosity,
        case.pipe.gravity_components().0,
    );
    Some(plug_velocity(
        held,
        case.gas.superficial_velocity,
        u_mf,
        1.0 - mean_voidage,
    ))
}

/// The terminal progress bar: simulated time, ETA and the live figures.
struct Progress {
    bar: Option<indicatif::ProgressBar>,
}

impl Progress {
    fn new(enabled: bool, total_steps: u64) -> Self {
        if enabled {
            Progress::on(indicatif::ProgressBar::new(total_steps), total_steps, "")
        } else {
            Progress { bar: None }
        }
    }

    /// Shows the run on `bar`, its lines headed by `label` (if not empty).
    fn on(bar: indicatif::ProgressBar, total_steps: u64, label: &str) -> Self {
        let template = if label.is_empty() {
            "{bar:30} {percent:>3}% eta {eta} | {msg}"
        } else {
            "{prefix:<12} {bar:30} {percent:>3}% eta {eta} | {msg}"
        };
        bar.set_style(indicatif::ProgressStyle::with_template(template).expect("valid template"));
        bar.set_length(total_steps);
        bar.set_prefix(label.to_string());
        Progress { bar: Some(bar) }
    }

    /// Whether a bar is shown (the live figures are worked out only then).
    pub(crate) fn is_shown(&self) -> bool {
        self.bar.is_some()
    }

    /// A resumed run's bar starts where the run stopped.
    fn start_at(&self, steps: u64) {
        if let Some(bar) = &self.bar {
            bar.set_position(steps);
            bar.reset_eta();
        }
    }

    /// Shows the step, the time and the live figures (`plug_velocity`: the tracked
    /// plugs' recent velocity, if any).
    fn update(&self, steps: u64, row: &Row, plug_velocity: Option<f64>) {
        if let Some(bar) = &self.bar {
            bar.set_position(steps);
            let mut msg = format!("t = {:.3} s", row.time);
            if let Some(u) = plug_velocity {
                msg.push_str(&format!(", U_p = {u:.2} m/s"));
            }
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_weight_gradient_of_the_papers_case_is_its_buoyant_weight_over_the_pipe() {
        // N m g (1 - rho_g/rho_p)/(W H d_p): 2700 x 1.27235e-5 kg x 9.81 m/s^2
        // x (1 - 1.205/900) / (0.06 x 0.9 x 0.003 m^3) = 2077.50 Pa/m.
        let volume = pipe_volume(&Case::default());
        let g = weight_gradient(&Case::default(), volume);
        assert!((g - 2077.4988).abs() < 1e-3, "{g}");
        // Without gas there is no buoyancy.
        let mut alone = Case::default();
        alone.gas.coupling = crate::case::CouplingMode::None;
        assert!((weight_gradient(&alone, volume) / g - 1.0 / (1.0 - 1.205 / 900.0)).abs() < 1e-12);
    }
}
