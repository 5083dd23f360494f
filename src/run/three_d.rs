//! A run of a 3-D case (`pipe.shape = "square"` or `"round"`): the coupled 3-D step
//! from a close-packed start, with a time series, ParaView files of the spheres and a
//! summary with the slice's plug figures, pictures, and checkpoints to resume from
//! (docs/running.md, "Three dimensions").

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use serde::{Deserialize, Serialize};

use super::resume::newest_valid;
use super::{
    io_error, prepare_folder, summarise, Progress, RunEnd, RunError, RunOptions, RunTally, Summary,
};
use crate::analysis::conveying::{open_volume_voidages, ConveyingAnalysis, ConveyingAnalysisState};
use crate::analysis::plugs::PlugSettings;
use crate::analysis::slugs::{self, SlugPipe, SlugRecord, SlugStatistics};
use crate::case::{Case, CouplingMode, DriveKind};
use crate::output::checkpoint;
use crate::output::vtk::{
    write_gas3_vtr, write_spheres_vtp, GasFields3, PvdCollection, SphereFrame,
};
use crate::output::write_atomic;
use crate::simulation3::{Simulation3, Simulation3Error, Simulation3State};

/// `summary.json` of a 3-D run: the slice's figures ([`Summary`], the same names, the
/// pipe's own volume and open cross-section in every average), with the shape and
/// the gas's share of the axial balance.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Summary3 {
    /// `square` or `round`.
    pub shape: String,
    #[serde(flatten)]
    pub figures: Summary,
    /// Minus the walls' mean axial shear on the gas over the pipe's volume [Pa/m]
    /// (the whole run): the rest of `G` beside the spheres' weight, the walls' share
    /// and the gas's weight `rho_g g`. Absent with the spheres alone (no gas).
    pub gas_wall_shear_gradient: Option<f64>,
    /// The gas's weight along the pipe, `rho_g g cos(theta)` [Pa/m]; absent with the
    /// spheres alone.
    pub gas_weight_gradient: Option<f64>,
    /// Wall time per simulated second.
    pub wall_seconds_per_simulated_second: f64,
    /// Threads the particle step ran on (`--threads`; the last start or resume's).
    #[serde(default = "one_thread")]
    pub threads: usize,
    /// With `drive = "superficial-velocity"`: the void-weighted mean gas velocity
    /// `<eps v>/<eps> = U_g / (1 - N V_p / V)` [m/s], the one Lethe's flow control holds
    /// (the mean voidage of a periodic pipe is fixed by its spheres).
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub gas_interstitial_velocity: Option<f64>,
    /// A horizontal pipe's slug as Lethe measures it (`analysis/slugs.rs`), over the
    /// analysis window (else the run's second half); absent in a pipe inclined less
    /// than 45 degrees or without a slug.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub slug: Option<SlugStatistics>,
}

fn one_thread() -> usize {
    1
}

/// Largest step displacement of a sphere, in diameters, past which a 3-D run warns.
/// Lethe's slug case at a step of 5e-4 s moved its fastest sphere 0.15 d_p a step and
/// gave `G` within 3 % and the spheres' velocity within 1 % of a step of 5e-5 s
/// (docs/lethe-slug.md, "Steps").
pub const WARN_STEP_DISPLACEMENT: f64 = 0.2;

/// Inclination from the vertical from which a 3-D run measures its slug and writes
/// `slugs.csv` (degrees): a pipe in which the particles lie along the wall.
pub const SLUG_INCLINATION: f64 = 45.0;

impl Summary3 {
    /// One line for the terminal.
    pub fn brief(&self) -> String {
        format!(
            "{} pipe, {} spheres: {}; {:.0} s of wall time per simulated second",
            self.shape,
            self.figures.particles,
            self.figures.brief(),
            self.wall_seconds_per_simulated_second
        )
    }
}

/// What a 3-D checkpoint holds besides the case: enough to continue the run and write
/// the same files as a run that was never stopped.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Run3State {
    simulation: Simulation3State,
    analysis: Option<ConveyingAnalysisState>,
    outputs: Outputs3,
    /// Wall time spent on the run so far \[s\].
    wall_time: f64,
}

/// What a 3-D run has gathered for its files so far.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct Outputs3 {
    tally: RunTally,
    profiles: super::plot3d::Profiles,
    interval: Interval,
    /// Sum over the steps of the gas's axial wall shear \[N\].
    shear_sum: f64,
    /// `timeseries.csv` as written so far.
    series: String,
    pvd: PvdCollection,
    gas_pvd: PvdCollection,
    /// The slug at each output (a horizontal pipe; else empty).
    slugs: Vec<SlugRecord>,
}

/// Step counts of a 3-D case's time loop.
#[derive(Debug, Clone, Copy)]
struct Schedule3 {
    dt: f64,
    total: u64,
    every: u64,
    /// `output.vtk_every = 0`: no ParaView frames (as in the slice), so no side views
    /// or cross-sections either.
    vtk_every: Option<u64>,
    /// `output.checkpoint_every = 0`: a checkpoint at the end only.
    checkpoint_every: Option<u64>,
}

impl Schedule3 {
    fn of(case: &Case) -> Schedule3 {
        let dt = case.time.step;
        let steps = |interval: f64| ((interval / dt).round() as u64).max(1);
        let positive = |interval: f64| (interval > 0.0).then(|| steps(interval));
        Schedule3 {
            dt,
            total: (case.time.duration / dt).round() as u64,
            every: steps(case.output.every),
            vtk_every: positive(case.output.vtk_every),
            checkpoint_every: positive(case.output.checkpoint_every),
        }
    }

    fn due(every: Option<u64>, step: u64, total: u64) -> bool {
        every.is_some_and(|every| step.is_multiple_of(every) || step == total)
    }
}

/// A 3-D run between its first and last step.
struct Run3<'a> {
    case: &'a Case,
    dir: PathBuf,
    schedule: Schedule3,
    mass: f64,
    sim: Simulation3,
    analysis: Option<ConveyingAnalysis>,
    out: Outputs3,
    earlier_wall_time: f64,
    started: Instant,
    /// Step of the last checkpoint written.
    checkpointed: Option<u64>,
    /// Whether the fast-sphere warning was given.
    warned_fast: bool,
    /// Threads the particle step runs on.
    threads: usize,
}

const SERIES_HEADER: &str = "time,pressure_gradient,mean_pressure_gradient,gas_superficial_velocity,mean_particle_vy,wall_axial_force,gas_wall_shear,plug_count,mean_plug_length,pair_collisions,wall_collisions,max_overlap,floor_force\n";

/// Runs a checked 3-D case to the end and writes its run folder: `case.toml`,
/// `timeseries.csv` (rewritten whole at each output, atomically), `particles.pvd` and
/// `gas.pvd` with `vtk/`, `solids_profile.csv`, checkpoints, `summary.json` and its
/// pictures (docs/running.md, "Three dimensions").
pub fn run3d(case: &Case, options: &RunOptions) -> Result<Summary3, RunError> {
    run3d_with(case, options, |total| {
        Progress::new(options.progress, total)
    })
}

/// [`run3d`] with its progress shown by `progress(total steps)`.
pub(super) fn run3d_with(
    case: &Case,
    options: &RunOptions,
    progress: impl FnOnce(u64) -> Progress,
) -> Result<Summary3, RunError> {
    let mut run = Run3::start(case, options)?;
    let progress = progress(run.schedule.total);
    let advanced = run.advance(run.schedule.total, &progress);
    progress.finish();
    advanced?;
    run.finish()
}

/// Runs a checked 3-D case up to step `stop` only and leaves a checkpoint there, as a
/// run stopped at that moment would (continue it with [`resume3d`]).
pub fn run3d_until(case: &Case, options: &RunOptions, stop: u64) -> Result<(), RunError> {
    let mut run = Run3::start(case, options)?;
    let progress = Progress::new(options.progress, run.schedule.total);
    run.advance(stop, &progress)?;
    progress.finish();
    run.save_checkpoint()
}

/// Continues the 3-D run in `dir` from its newest valid checkpoint to the end of its
/// case, its particle step on `threads`. Everything is checked before anything in
/// the folder changes.
pub fn resume3d(dir: &Path, progress: bool, threads: usize) -> Result<Summary3, RunError> {
    resume3d_with(dir, threads, |total| Progress::new(progress, total))
}

/// The threads of a run's particle step.
fn threads_for(count: usize) -> Result<crate::parallel::Threads, RunError> {
    crate::parallel::Threads::new(count).map_err(|source| RunError::Threads { count, source })
}

/// [`resume3d`] with its progress shown by `progress(total steps)`.
pub(super) fn resume3d_with(
    dir: &Path,
    threads: usize,
    progress: impl FnOnce(u64) -> Progress,
) -> Result<Summary3, RunError> {
    let case_path = dir.join("case.toml");
    let case = Case::load(Some(&case_path), &[])?;
    let state = newest_valid(dir, &case, &case_path, |s: &Run3State| s.simulation.steps)?;
    let mut run = Run3::restore(&case, dir, state, threads)?;
    super::resume::remove_stale_temporaries(dir);
    let bar = progress(run.schedule.total);
    bar.start_at(run.sim.steps());
    let advanced = run.advance(run.schedule.total, &bar);
    bar.finish();
    advanced?;
    run.finish()
}

/// The plug analysis of a 3-D run's newest checkpoint (for `plugflow analyze`).
pub(super) fn analysis_of_checkpoint(
    dir: &Path,
    case: &Case,
) -> Result<Option<ConveyingAnalysis>, RunError> {
    let case_path = dir.join("case.toml");
    let state = newest_valid(dir, case, &case_path, |s: &Run3State| s.simulation.steps)?;
    restored_analysis(case, state.analysis)
}

fn restored_analysis(
    case: &Case,
    saved: Option<ConveyingAnalysisState>,
) -> Result<Option<ConveyingAnalysis>, RunError> {
    let pipe = crate::case::build::pipe3(case);
    let mismatch = |what: String| {
        RunError::Simulation3(Simulation3Error::StateMismatch(format!(
            "plug analysis: {what}"
        )))
    };
    match (plug_analysis(case, &pipe), saved) {
        (Some(mut fresh), Some(saved)) => {
            fresh.restore(saved).map_err(|e| mismatch(e.to_string()))?;
            Ok(Some(fresh))
        }
        (None, None) => Ok(None),
        _ => Err(mismatch(
            "present in one of checkpoint and case only".into(),
        )),
    }
}

impl<'a> Run3<'a> {
    /// A new run: builds everything, then clears the folder's old checkpoints and
    /// summary, writes `case.toml`, the first frame and (with checkpoints on the way)
    /// a checkpoint of the start.
    fn start(case: &'a Case, options: &RunOptions) -> Result<Run3<'a>, RunError> {
        let (setup, spheres) = crate::case::build::setup3(case).map_err(RunError::Case)?;
        let mut sim = Simulation3::new(&setup, spheres)?;
        sim.set_threads(threads_for(options.threads)?);
        prepare_folder(options)?;
        let dir = &options.dir;
        let folder = checkpoint::folder(dir);
        checkpoint::remove_all(dir).map_err(io_error(&folder))?;
        let summary = dir.join("summary.json");
        if summary.exists() {
            std::fs::remove_file(&summary).map_err(io_error(&summary))?;
        }
        let case_path = dir.join("case.toml");
        write_atomic(&case_path, case.to_toml().as_bytes()).map_err(io_error(&case_path))?;
        let analysis = plug_analysis(case, sim.pipe());
        let mut run = Run3 {
            case,
            dir: dir.clone(),
            schedule: Schedule3::of(case),
            mass: setup.particles.mass(),
            sim,
            analysis,
            out: Outputs3 {
                tally: RunTally::default(),
                profiles: super::plot3d::Profiles::default(),
                interval: Interval::default(),
                shear_sum: 0.0,
                series: String::from(SERIES_HEADER),
                pvd: PvdCollection::new(),
                gas_pvd: PvdCollection::new(),
                slugs: Vec::new(),
            },
            earlier_wall_time: 0.0,
            started: Instant::now(),
            checkpointed: None,
            warned_fast: false,
            threads: options.threads.max(1),
        };
        if run.schedule.vtk_every.is_some() {
            let vtk = run.dir.join("vtk");
            std::fs::create_dir_all(&vtk).map_err(io_error(&vtk))?;
            run.write_frame(0)?;
        }
        if run.schedule.checkpoint_every.is_some() {
            run.save_checkpoint()?;
        }
        Ok(run)
    }

    /// A run rebuilt from a checkpoint's state, touching no file.
    fn restore(
        case: &'a Case,
        dir: &Path,
        state: Run3State,
        threads: usize,
    ) -> Result<Run3<'a>, RunError> {
        let setup = crate::case::build::simulation_setup3(case).map_err(RunError::Case)?;
        let mut sim = Simulation3::restore(&setup, state.simulation)?;
        sim.set_threads(threads_for(threads)?);
        let analysis = restored_analysis(case, state.analysis)?;
        Ok(Run3 {
            case,
            dir: dir.to_path_buf(),
            schedule: Schedule3::of(case),
            mass: setup.particles.mass(),
            checkpointed: Some(sim.steps()),
            warned_fast: false,
            threads: threads.max(1),
            sim,
            analysis,
            out: state.outputs,
            earlier_wall_time: state.wall_time,
            started: Instant::now(),
        })
    }

    fn wall_time(&self) -> f64 {
        self.earlier_wall_time + self.started.elapsed().as_secs_f64()
    }

    /// Steps to `stop` (at most the end), writing outputs, frames and checkpoints as
    /// due; on a stop request, a checkpoint of the step reached and [`RunError::Stopped`].
    fn advance(&mut self, stop: u64, progress: &Progress) -> Result<(), RunError> {
        let Schedule3 { dt, total, .. } = self.schedule;
        let stop = stop.min(total);
        while self.sim.steps() < stop {
            let (report, stats, budget) = self.sim.step(dt)?;
            let step = self.sim.steps();
            self.warn_on_fast_spheres(dt);
            self.out
                .interval
                .add(report.driving_gradient, budget.gas.wall_shear, &stats);
            self.out.shear_sum += budget.gas.wall_shear;
            if step.is_multiple_of(self.schedule.every) || step == total {
                self.output(&report, step, progress)?;
            }
            if Schedule3::due(self.schedule.vtk_every, step, total) {
                self.write_frame(step)?;
                self.out.profiles.write(&self.dir)?;
            } else if step == total {
                self.out.profiles.write(&self.dir)?;
            }
            if Schedule3::due(self.schedule.checkpoint_every, step, total) && step != total {
                self.save_checkpoint()?;
            }
            if super::stop_requested() && step < stop {
                self.save_checkpoint()?;
                return Err(RunError::Stopped {
                    dir: self.dir.clone(),
                    time: self.sim.time(),
                });
            }
        }
        Ok(())
    }

    /// One output: the analysis, a time-series row (the file rewritten whole).
    fn output(
        &mut self,
        report: &crate::gas3d::GasStepReport3,
        step: u64,
        progress: &Progress,
    ) -> Result<(), RunError> {
        let (dt, n) = (self.schedule.dt, self.sim.spheres().len());
        let interval = std::mem::take(&mut self.out.interval);
        let mean_vy = self.sim.spheres().momentum()[1] / n as f64;
        let wall_force = self.mass * interval.side_wall_axial / (interval.steps as f64 * dt);
        // A closed pipe's floor: the axial force it gave the spheres [N].
        let floor_force = if self.sim.pipe().is_periodic() {
            f64::NAN
        } else {
            self.mass * interval.floor_axial / (interval.steps as f64 * dt)
        };
        let mean_g = interval.g_sum / interval.steps as f64;
        let shear = match self.sim.gas_is_solved() {
            true => interval.shear_sum / interval.steps as f64,
            false => f64::NAN,
        };
        self.out.tally.add_figures(
            report.driving_gradient,
            wall_force,
            mean_g,
            interval.pairs + interval.walls,
            interval.max_overlap,
        );
        let sim = &self.sim;
        let snapshot = self
            .analysis
            .as_mut()
            .and_then(|a| observe(a, sim, report.driving_gradient, (wall_force, mean_g)).ok());
        if let (Some(a), true) = (&self.analysis, snapshot.is_some()) {
            self.out.profiles.add(sim.time(), a.profile());
        }
        let (plugs, length) = snapshot.map_or((f64::NAN, f64::NAN), |p| {
            let count = p.plugs.len();
            let total: f64 = p.plugs.iter().map(|q| q.length).sum();
            (
                count as f64,
                if count > 0 { total / count as f64 } else { 0.0 },
            )
        });
        let _ = writeln!(
            self.out.series,
            "{},{},{mean_g},{},{mean_vy},{wall_force},{shear},{plugs},{length},{},{},{},{floor_force}",
            sim.time(),
            report.driving_gradient,
            report.superficial_velocity,
            interval.pairs,
            interval.walls,
            interval.max_overlap
        );
        let path = self.dir.join("timeseries.csv");
        write_atomic(&path, self.out.series.as_bytes()).map_err(io_error(&path))?;
        if let Some(pipe) = slug_pipe(self.case) {
            let s = sim.spheres();
            let record = slugs::measure(&pipe, sim.time(), &s.y, [&s.vx, &s.vy, &s.vz]);
            self.out.slugs.push(record);
            let path = self.dir.join("slugs.csv");
            write_atomic(&path, slugs_csv(&self.out.slugs).as_bytes()).map_err(io_error(&path))?;
        }
        if let Some(bar) = &progress.bar {
            bar.set_position(step);
            bar.set_message(format!(
                "t = {:.3} s, G = {:.0} Pa/m, <v_p> = {mean_vy:.3} m/s",
                sim.time(),
                report.driving_gradient
            ));
        }
        Ok(())
    }

    /// The state a checkpoint holds now.
    fn state(&self) -> Run3State {
        Run3State {
            simulation: self.sim.state(),
            analysis: self.analysis.as_ref().map(|a| a.state()),
            outputs: self.out.clone(),
            wall_time: self.wall_time(),
        }
    }

    /// Once a run: a warning on standard error when a sphere moves more than
    /// [`WARN_STEP_DISPLACEMENT`] diameters in one step.
    fn warn_on_fast_spheres(&mut self, dt: f64) {
        if self.warned_fast {
            return;
        }
        let s = self.sim.spheres();
        let fastest = (0..s.len())
            .map(|k| s.vx[k] * s.vx[k] + s.vy[k] * s.vy[k] + s.vz[k] * s.vz[k])
            .fold(0.0, f64::max)
            .sqrt();
        let d = self.sim.diameter();
        if fastest * dt > WARN_STEP_DISPLACEMENT * d {
            self.warned_fast = true;
            eprintln!(
                "plugflow: warning: at t = {:.4} s a sphere moves {:.3} d_p per step ({fastest:.3} m/s); \
                 past {WARN_STEP_DISPLACEMENT} d_p the results depend on time.step = {dt}: \
                 use step <= {:.3e} s",
                self.sim.time(),
                fastest * dt / d,
                0.1 * d / fastest
            );
        }
    }

    /// Writes a checkpoint of now (once per step) and keeps the newest ones.
    fn save_checkpoint(&mut self) -> Result<(), RunError> {
        let step = self.sim.steps();
        if self.checkpointed == Some(step) {
            return Ok(());
        }
        super::session::write_checkpoint(&self.dir, self.case, step, &self.state())?;
        self.checkpointed = Some(step);
        Ok(())
    }

    /// The end: the last checkpoint, `summary.json`, the pictures.
    fn finish(mut self) -> Result<Summary3, RunError> {
        self.save_checkpoint()?;
        let (case, dir) = (self.case, self.dir.clone());
        let wall_seconds = self.wall_time();
        let sim = &self.sim;
        let duration = sim.time();
        let volume = sim.pipe().volume();
        let end = RunEnd {
            simulated_time: duration,
            steps: sim.steps(),
            volume,
            final_kinetic_energy: self.mass * sim.spheres().kinetic_energy(sim.diameter() / 2.0).0,
            wall_time: wall_seconds,
        };
        let figures = summarise(case, self.analysis.as_ref(), &self.out.tally, end);
        let (axial_gravity, _) = case.pipe.gravity_components();
        let window = (figures.analysis_window).unwrap_or([0.5 * duration, duration]);
        let summary = Summary3 {
            shape: format!("{:?}", sim.pipe().shape).to_lowercase(),
            figures,
            gas_wall_shear_gradient: (sim.gas_is_solved())
                .then(|| -self.out.shear_sum / sim.steps().max(1) as f64 / volume),
            gas_weight_gradient: (sim.gas_is_solved()).then_some(case.gas.density * axial_gravity),
            wall_seconds_per_simulated_second: wall_seconds / duration.max(f64::MIN_POSITIVE),
            threads: self.threads,
            gas_interstitial_velocity: interstitial_velocity(case, volume),
            slug: slugs::statistics(&self.out.slugs, case.pipe.height, window),
        };
        let path = dir.join("summary.json");
        let json = serde_json::to_string_pretty(&summary).expect("a summary serialises");
        write_atomic(&path, json.as_bytes()).map_err(io_error(&path))?;
        super::plot3d::plot3d(&dir, case)?;
        Ok(summary)
    }

    /// `vtk/spheres_<step>.vtp` and `vtk/gas_<step>.vtr`, added to `particles.pvd` and
    /// `gas.pvd` (rewritten).
    fn write_frame(&mut self, step: u64) -> Result<(), RunError> {
        let vtk = self.dir.join("vtk");
        write_frame(
            &self.sim,
            &vtk,
            step,
            (&mut self.out.pvd, &mut self.out.gas_pvd),
            &self.dir,
        )
    }
}

/// `U_g / (1 - N V_p / V)` for a run held at the superficial velocity `U_g` in a pipe
/// of volume `volume` (`U_g` one-way or with no spheres).
fn interstitial_velocity(case: &Case, volume: f64) -> Option<f64> {
    let p = &case.particles;
    // One-way the gas fills the pipe (voidage 1).
    let seen = if case.gas.coupling == CouplingMode::TwoWay {
        p.count as f64
    } else {
        0.0
    };
    let solids_fraction = seen * std::f64::consts::PI / 6.0 * p.diameter.powi(3) / volume;
    let held = case.gas.drive == DriveKind::SuperficialVelocity && case.gas_is_solved();
    held.then(|| case.gas.superficial_velocity / (1.0 - solids_fraction))
}

/// What the steps of one output interval add up to.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
struct Interval {
    steps: u64,
    g_sum: f64,
    shear_sum: f64,
    /// Axial momentum the side walls gave the spheres, per unit sphere mass [m/s].
    side_wall_axial: f64,
    /// Axial momentum a closed pipe's floor gave the spheres, per unit sphere mass
    /// [m/s].
    floor_axial: f64,
    pairs: u64,
    walls: u64,
    max_overlap: f64,
}

impl Interval {
    fn add(&mut self, g: f64, shear: f64, stats: &crate::pipe3d::Stats3) {
        self.steps += 1;
        self.g_sum += g;
        self.shear_sum += shear;
        self.side_wall_axial += stats.side_wall_axial;
        self.floor_axial += stats.floor_axial;
        self.pairs += stats.pair_collisions;
        self.walls += stats.wall_collisions;
        self.max_overlap = self.max_overlap.max(stats.max_overlap);
    }
}

/// `vtk/spheres_<step>.vtp` and `vtk/gas_<step>.vtr`, added to `particles.pvd` and
/// `gas.pvd` (rewritten).
fn write_frame(
    sim: &Simulation3,
    vtk: &std::path::Path,
    step: u64,
    (pvd, gas_pvd): (&mut PvdCollection, &mut PvdCollection),
    dir: &std::path::Path,
) -> Result<(), RunError> {
    let s = sim.spheres();
    let position: Vec<[f64; 3]> = (0..s.len()).map(|k| s.position(k)).collect();
    let velocity: Vec<[f64; 3]> = (0..s.len()).map(|k| s.velocity(k)).collect();
    let spin: Vec<[f64; 3]> = (0..s.len()).map(|k| s.spin(k)).collect();
    let diameter = vec![sim.diameter(); s.len()];
    let id: Vec<u64> = s.id.iter().map(|&i| i as u64).collect();
    let name = format!("spheres_{step:09}.vtp");
    let path = vtk.join(&name);
    let frame = SphereFrame {
        position: &position,
        velocity: &velocity,
        spin: &spin,
        diameter: &diameter,
        id: &id,
    };
    write_spheres_vtp(&path, &frame).map_err(io_error(&path))?;
    pvd.add(sim.time(), format!("vtk/{name}"));
    let path = dir.join("particles.pvd");
    pvd.write(&path).map_err(io_error(&path))?;
    if !sim.gas_is_solved() {
        return Ok(()); // the spheres alone: no gas to write
    }
    let gas = sim.gas();
    let gas_name = format!("gas_{step:09}.vtr");
    let gas_path = vtk.join(&gas_name);
    let fields = GasFields3 {
        voidage: sim.cell_voidage(),
        u: &gas.u,
        w: &gas.w,
        v: &gas.v,
        pressure: &gas.pressure,
    };
    let grid = sim.gas_solver().grid();
    write_gas3_vtr(&gas_path, grid, &fields).map_err(io_error(&gas_path))?;
    gas_pvd.add(sim.time(), format!("vtk/{gas_name}"));
    let path = dir.join("gas.pvd");
    gas_pvd.write(&path).map_err(io_error(&path))
}

/// The pipe in which a horizontal 3-D run measures its slug (`None` under
/// [`SLUG_INCLINATION`]).
fn slug_pipe(case: &Case) -> Option<SlugPipe> {
    (case.pipe.inclination >= SLUG_INCLINATION).then(|| SlugPipe {
        length: case.pipe.height,
        width: case.pipe.width,
        round: case.pipe.shape == crate::case::PipeShape::Round,
        diameter: case.particles.diameter,
        mass: case.particle_mass(),
    })
}

/// `slugs.csv`: one row per output.
fn slugs_csv(records: &[SlugRecord]) -> String {
    let mut csv = String::from(
        "time,rear,front,slug_length,slug_particle_velocity,solids_mass_flow,stationary_layer_height,stationary_layer_speed\n",
    );
    for r in records {
        let _ = writeln!(
            csv,
            "{},{},{},{},{},{},{},{}",
            r.time,
            r.rear,
            r.front,
            r.length,
            r.particle_velocity,
            r.mass_flow,
            r.layer_height,
            r.layer_speed
        );
    }
    csv
}

/// Plug detection and tracking in the 3-D pipe (docs/model.md §7 with the 3-D profile
/// of [`crate::analysis::plugs`]). `analysis.threshold` is the slice's 2-D solids
/// fraction; in 3-D it is compared with `3/2 phi_3d`, the 2-D fraction of spheres in a
/// slab one diameter thick (`V_p = (2/3) A_p d_p`), so the same key means the same
/// packing in both.
fn plug_analysis(case: &Case, pipe: &crate::pipe3d::Pipe3) -> Option<ConveyingAnalysis> {
    if case.particles.count == 0 || !pipe.is_periodic() {
        return None; // as in the slice: plugs travel through a periodic pipe
    }
    let d = case.particles.diameter;
    let mut settings = PlugSettings::for_particle_diameter(d);
    settings.threshold = case.analysis.threshold * 2.0 / 3.0;
    ConveyingAnalysis::for_spheres(pipe.cross_section(), pipe.height, d, settings).ok()
}

/// Records one output: the plugs, and the gas's voidage in them and overall
/// ([`open_volume_voidages`]).
fn observe(
    analysis: &mut ConveyingAnalysis,
    sim: &Simulation3,
    pressure_gradient: f64,
    means: (f64, f64),
) -> Result<crate::analysis::plugs::PlugSnapshot, crate::analysis::AnalysisError> {
    let s = sim.spheres();
    let (grid, voidage) = (sim.gas_solver().grid(), sim.cell_voidage());
    let solved = sim.gas_is_solved();
    analysis.record_spheres(
        sim.time(),
        (&s.y, &s.vy),
        pressure_gradient,
        means,
        |snapshot| match solved {
            true => open_volume_voidages(grid, voidage, snapshot),
            false => (f64::NAN, f64::NAN),
        },
    )
}
