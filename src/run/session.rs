//! A run in progress: the simulation, the plug analysis and what the run folder is
//! built from, stepped to a given step, saved to and restored from checkpoints.

use super::{
    io_error, observe, pipe_volume, plug_analysis, plug_line, summarise, Progress, RunEnd,
    RunError, RunTally, Summary,
};
use crate::analysis::conveying::{ConveyingAnalysis, ConveyingAnalysisState};
use crate::case::Case;
use crate::output::checkpoint::{self, Checkpoint};
use crate::output::recorder::{Recorder, RecorderState};
use crate::output::timeseries::{Row, TimeSeriesWriter};
use crate::output::{binary, write_atomic};
use crate::simulation::{Simulation, SimulationError, SimulationState};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Window of the live plug velocity on the progress bar \[s\].
const LIVE_WINDOW: f64 = 0.1;

/// Everything a checkpoint holds besides the case: enough to continue the run and
/// write the same outputs as a run that was never stopped.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunState {
    pub simulation: SimulationState,
    pub analysis: Option<ConveyingAnalysisState>,
    pub recorder: RecorderState,
    tally: RunTally,
    /// The last time-series row (the summary's final kinetic energy).
    last: Row,
    /// Bytes of `timeseries.csv` written up to this state.
    pub series_length: u64,
    /// Wall time spent on the run so far \[s\].
    pub wall_time: f64,
}

/// Step counts of a case's time loop.
#[derive(Debug, Clone, Copy)]
pub(super) struct Schedule {
    pub total_steps: u64,
    steps_per_output: u64,
    /// 0: checkpoints only at the end.
    steps_per_checkpoint: u64,
}

impl Schedule {
    pub fn of(case: &Case) -> Schedule {
        let steps = |interval: f64| (interval / case.time.step).round() as u64;
        Schedule {
            total_steps: steps(case.time.duration),
            steps_per_output: steps(case.output.every).max(1),
            steps_per_checkpoint: if case.output.checkpoint_every > 0.0 {
                steps(case.output.checkpoint_every).max(1)
            } else {
                0
            },
        }
    }

    fn output_due(&self, steps: u64) -> bool {
        steps.is_multiple_of(self.steps_per_output) || steps == self.total_steps
    }

    /// A checkpoint on the way (the one at the end is written by `finish`).
    fn checkpoint_due(&self, steps: u64) -> bool {
        self.steps_per_checkpoint > 0
            && steps.is_multiple_of(self.steps_per_checkpoint)
            && steps != self.total_steps
    }
}

/// A run between its first and last step.
pub(super) struct Session<'a> {
    case: &'a Case,
    dir: PathBuf,
    pub schedule: Schedule,
    simulation: Simulation,
    analysis: Option<ConveyingAnalysis>,
    recorder: Recorder,
    series: TimeSeriesWriter,
    tally: RunTally,
    last: Row,
    /// Wall time of earlier sessions of this run \[s\].
    earlier_wall_time: f64,
    started: Instant,
    /// Step of the last checkpoint written (None: none yet in this session).
    checkpointed: Option<u64>,
}

/// A row before the first sample (replaced by it at once).
fn unsampled_row() -> Row {
    let nan = f64::NAN;
    Row {
        time: 0.0,
        mean_particle_vx: nan,
        mean_particle_vy: nan,
        kinetic_energy: nan,
        collisions: 0,
        max_overlap: nan,
        pair_collisions: 0,
        wall_collisions: 0,
        pressure_gradient: nan,
        superficial_gas_velocity: nan,
        gas_iterations: nan,
        mass_residual: nan,
        plug_count: nan,
        mean_plug_length: nan,
        rotational_kinetic_energy: nan,
        wall_axial_force: nan,
        floor_force: nan,
        mean_pressure_gradient: nan,
    }
}

fn recorder_for(case: &Case, dir: &Path) -> Recorder {
    let vtk_stride = if case.output.vtk_every > 0.0 {
        ((case.output.vtk_every / case.output.every).round() as u64).max(1)
    } else {
        0
    };
    Recorder::new(dir, case.time.duration, vtk_stride)
}

impl<'a> Session<'a> {
    /// A new run: writes the first row (t = 0) and, if checkpoints are taken on the
    /// way, a checkpoint of the start. `case.toml` is written by the caller.
    pub fn start(
        case: &'a Case,
        dir: &Path,
        simulation: Simulation,
        analysis: Option<ConveyingAnalysis>,
    ) -> Result<Session<'a>, RunError> {
        let series_path = dir.join("timeseries.csv");
        let series = TimeSeriesWriter::create(&series_path).map_err(io_error(&series_path))?;
        let mut session = Session {
            case,
            dir: dir.to_path_buf(),
            schedule: Schedule::of(case),
            simulation,
            analysis,
            recorder: recorder_for(case, dir),
            series,
            tally: RunTally::default(),
            last: unsampled_row(),
            earlier_wall_time: 0.0,
            started: Instant::now(),
            checkpointed: None,
        };
        session.output()?;
        if session.schedule.steps_per_checkpoint > 0 {
            session.save_checkpoint()?;
        }
        Ok(session)
    }

    /// Builds a session from a checkpoint's state without touching any file; `open`
    /// then cuts `timeseries.csv` back to the checkpoint.
    pub fn restore(case: &'a Case, dir: &Path, state: RunState) -> Result<Restored<'a>, RunError> {
        let mut simulation = Simulation::for_restore(&crate::case::build::setup(case))?;
        simulation.restore(state.simulation)?;
        let mismatch = |what: &str| {
            RunError::Simulation(SimulationError::StateMismatch(format!(
                "plug analysis {what}"
            )))
        };
        let analysis = match (plug_analysis(case), state.analysis) {
            (Some(_), Some(saved)) => Some(
                ConveyingAnalysis::from_state(
                    case.pipe.width,
                    case.pipe.height,
                    case.particles.diameter,
                    saved,
                )
                .map_err(|e| mismatch(&e.to_string()))?,
            ),
            (None, None) => None,
            _ => return Err(mismatch("present in one of checkpoint and case only")),
        };
        let mut recorder = recorder_for(case, dir);
        recorder.restore(state.recorder);
        Ok(Restored {
            case,
            dir: dir.to_path_buf(),
            simulation,
            analysis,
            recorder,
            tally: state.tally,
            last: state.last,
            series_length: state.series_length,
            wall_time: state.wall_time,
        })
    }

    /// Steps to `stop` (at most the end), writing outputs and checkpoints as due.
    pub fn advance(&mut self, stop: u64, progress: &Progress) -> Result<(), RunError> {
        let stop = stop.min(self.schedule.total_steps);
        while self.simulation.steps() < stop {
            self.simulation.step()?;
            let steps = self.simulation.steps();
            if self.schedule.output_due(steps) {
                self.output()?;
                self.tally.add(&self.last);
                if progress.is_shown() {
                    progress.update(steps, &self.last, self.live_plug_velocity());
                }
            }
            if self.schedule.checkpoint_due(steps) {
                self.save_checkpoint()?;
            }
            if super::stop_requested() && steps < stop {
                self.save_checkpoint()?;
                return Err(RunError::Stopped {
                    dir: self.dir.clone(),
                    time: self.simulation.time(),
                });
            }
        }
        Ok(())
    }

    /// Plug velocity over the last [`LIVE_WINDOW`] s: the mean least-squares slope of
    /// the active plug tracks with at least five points there (for the progress bar).
    fn live_plug_velocity(&self) -> Option<f64> {
        let tracker = self.analysis.as_ref()?.tracker();
        let now = self.last.time;
        let (sum, count) = tracker
            .tracks()
            .iter()
            .filter(|track| track.active)
            .filter_map(|track| track.velocity_in(now - LIVE_WINDOW, now, 5))
            .fold((0.0, 0), |(sum, count), v| (sum + v, count + 1));
        (count > 0).then(|| sum / count as f64)
    }

    /// One output: analysis, recorder and a time-series row.
    fn output(&mut self) -> Result<(), RunError> {
        self.last = observe(
            &mut self.simulation,
            self.analysis.as_mut(),
            &mut self.recorder,
        )?;
        let path = self.dir.join("timeseries.csv");
        self.series.write(&self.last).map_err(io_error(&path))
    }

    fn wall_time(&self) -> f64 {
        self.earlier_wall_time + self.started.elapsed().as_secs_f64()
    }

    /// The state a checkpoint holds now.
    pub fn state(&self) -> RunState {
        RunState {
            simulation: self.simulation.state(),
            analysis: self.analysis.as_ref().map(|a| a.state()),
            recorder: self.recorder.state(),
            tally: self.tally.clone(),
            last: self.last,
            series_length: self.series.len(),
            wall_time: self.wall_time(),
        }
    }

    /// Writes a checkpoint of now (once per step) and keeps the newest ones.
    pub fn save_checkpoint(&mut self) -> Result<(), RunError> {
        let step = self.simulation.steps();
        if self.checkpointed == Some(step) {
            return Ok(());
        }
        write_checkpoint(&self.dir, self.case, step, &self.state())?;
        self.checkpointed = Some(step);
        Ok(())
    }

    /// The end of the run: the last checkpoint, pictures, `particles.csv`, `summary.json`.
    pub fn finish(mut self) -> Result<Summary, RunError> {
        self.save_checkpoint()?;
        let (case, dir) = (self.case, self.dir.clone());
        let end = RunEnd {
            simulated_time: self.simulation.time(),
            steps: self.simulation.steps(),
            volume: pipe_volume(case),
            final_kinetic_energy: self.last.kinetic_energy,
            wall_time: self.wall_time(),
        };
        let summary = summarise(case, self.analysis.as_ref(), &self.tally, end);
        let line = self.analysis.as_ref().and_then(|a| plug_line(a, &summary));
        self.recorder
            .write_pictures(
                case.pipe.width,
                case.pipe.height,
                self.simulation.particle_diameter(),
                line,
            )
            .map_err(|e| RunError::Io {
                path: dir.clone(),
                source: std::io::Error::other(e.to_string()),
            })?;
        if let Some(p) = self.simulation.particles() {
            let path = dir.join("particles.csv");
            let csv = crate::output::particles_csv(p);
            write_atomic(&path, &csv).map_err(io_error(&path))?;
        }
        let summary_path = dir.join("summary.json");
        let json = serde_json::to_string_pretty(&summary).expect("summary serializes");
        write_atomic(&summary_path, json.as_bytes()).map_err(io_error(&summary_path))?;
        Ok(summary)
    }
}

/// Writes the checkpoint of `state` at `step` into the run folder `dir` and keeps the
/// newest ones ([`checkpoint::save`]).
pub(super) fn write_checkpoint<T: Serialize>(
    dir: &Path,
    case: &Case,
    step: u64,
    state: &T,
) -> Result<(), RunError> {
    let folder = checkpoint::folder(dir);
    let payload = binary::to_bytes(state).map_err(|e| RunError::Io {
        path: folder.clone(),
        source: std::io::Error::other(e),
    })?;
    let file = Checkpoint {
        case: case.to_toml(),
        step,
        payload,
    };
    checkpoint::save(dir, &file).map_err(io_error(&folder))?;
    Ok(())
}

/// A session rebuilt from a checkpoint, before any file of the folder is touched.
pub(super) struct Restored<'a> {
    case: &'a Case,
    dir: PathBuf,
    simulation: Simulation,
    analysis: Option<ConveyingAnalysis>,
    recorder: Recorder,
    tally: RunTally,
    last: Row,
    pub series_length: u64,
    wall_time: f64,
}

impl<'a> Restored<'a> {
    /// Cuts `timeseries.csv` back to the checkpoint's last row and goes on from there.
    pub fn open(self) -> Result<Session<'a>, RunError> {
        let path = self.dir.join("timeseries.csv");
        let series =
            TimeSeriesWriter::resume(&path, self.series_length).map_err(io_error(&path))?;
        Ok(Session {
            case: self.case,
            schedule: Schedule::of(self.case),
            checkpointed: Some(self.simulation.steps()),
            dir: self.dir,
            simulation: self.simulation,
            analysis: self.analysis,
            recorder: self.recorder,
            series,
            tally: self.tally,
            last: self.last,
            earlier_wall_time: self.wall_time,
            started: Instant::now(),
        })
    }

    /// Steps taken at the checkpoint.
    pub fn steps(&self) -> u64 {
        self.simulation.steps()
    }
}
