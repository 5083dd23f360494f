//! The designer's figures of a conveying run: plugs detected and tracked at every
//! output, with the gas figures recorded beside them, averaged over an analysis
//! window that leaves out the start-up transient.

use serde::{Deserialize, Serialize};

use super::plugs::{PlugDetector, PlugSettings, PlugSnapshot};
use super::statistics::standard_deviation;
use super::tracking::{PlugTracker, TrackerSettings, WindowStart};
use super::AnalysisError;
use crate::grid::Grid;
use crate::grid3d::Grid3;

/// What the gas and the walls look like at one output.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GasRecord {
    /// Mean axial force of the side walls on the particles over the output interval
    /// \[N\] (`timeseries.csv`'s `wall_axial_force`).
    pub wall_axial_force: f64,
    /// Mean G over the output interval's gas steps [Pa/m].
    pub mean_pressure_gradient: f64,
    /// Mean driving gradient G [Pa/m].
    pub pressure_gradient: f64,
    /// Mean 3-D cell voidage inside plugs (NaN without plugs) \[-\].
    pub plug_voidage: f64,
    /// Domain-mean 3-D cell voidage \[-\].
    pub mean_voidage: f64,
}

/// Run-level statistics over the analysis window.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ConveyingStatistics {
    /// [t0, t1] \[s\].
    pub analysis_window: [f64; 2],
    /// U_p from the distance plugs travel (fit of tracked centres) [m/s].
    pub plug_velocity: f64,
    /// Mean axial velocity of the particles inside plugs [m/s].
    pub plug_velocity_particles: f64,
    /// Mean plug length \[m\].
    pub plug_length: f64,
    /// Mean number of plugs.
    pub plug_count: f64,
    /// Mean fraction of the particles between plugs \[-\].
    pub particles_between_plugs: f64,
    /// Mean G over the window [Pa/m] (NaN without gas).
    pub pressure_gradient: f64,
    /// Mean 3-D voidage inside plugs, as the gas sees it \[-\].
    pub plug_voidage: f64,
    /// Domain-mean 3-D voidage \[-\].
    pub mean_voidage: f64,
    /// Mean axial force of the side walls on the particles \[N\].
    pub wall_axial_force: f64,
    /// Mean G over every gas step of the window [Pa/m] (NaN without gas).
    pub mean_pressure_gradient: f64,
}

/// Batches of the analysis window for the standard errors of its figures (batch
/// means: each figure over each batch; its standard error is their standard deviation
/// over `sqrt(batches)`). Five batches of a window of some five plug transits keep a
/// batch about one transit long.
pub const BATCHES: usize = 5;

/// What one output looked like, kept (in single precision, 6e-8 m at H = 0.9 m) so
/// that the plugs can be detected again with other settings without re-running.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct SavedOutput {
    y: Vec<f32>,
    velocity_y: Vec<f32>,
    voidage: Vec<f32>,
}

/// Plug detection, tracking and the gas records of one run.
#[derive(Debug, Clone)]
pub struct ConveyingAnalysis {
    detector: PlugDetector,
    tracker: PlugTracker,
    times: Vec<f64>,
    gas: Vec<GasRecord>,
    outputs: Vec<SavedOutput>,
}

/// What a [`ConveyingAnalysis`] has gathered, to continue it after a restart: the
/// detector's settings (its profile workspace is recomputed at every output), the
/// tracker and the gas records.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ConveyingAnalysisState {
    pub settings: PlugSettings,
    tracker: PlugTracker,
    times: Vec<f64>,
    gas: Vec<GasRecord>,
    outputs: Vec<SavedOutput>,
}

impl ConveyingAnalysis {
    /// A copy of what has been gathered so far.
    pub fn state(&self) -> ConveyingAnalysisState {
        ConveyingAnalysisState {
            settings: self.detector.settings(),
            tracker: self.tracker.clone(),
            times: self.times.clone(),
            gas: self.gas.clone(),
            outputs: self.outputs.clone(),
        }
    }

    /// Continues this analysis (new, of the same pipe and particles) from a saved
    /// state; refuses one made with other settings.
    pub fn restore(&mut self, state: ConveyingAnalysisState) -> Result<(), AnalysisError> {
        let settings = self.detector.settings();
        if state.settings != settings {
            return Err(AnalysisError::SettingsChanged(format!(
                "saved {:?}, now {settings:?}",
                state.settings
            )));
        }
        self.tracker = state.tracker;
        self.times = state.times;
        self.gas = state.gas;
        self.outputs = state.outputs;
        Ok(())
    }

    /// Continues an analysis from a saved state, for the same pipe and particles.
    pub fn from_state(
        width: f64,
        height: f64,
        diameter: f64,
        state: ConveyingAnalysisState,
    ) -> Result<Self, AnalysisError> {
        Ok(ConveyingAnalysis {
            detector: PlugDetector::new(width, height, diameter, state.settings)?,
            tracker: state.tracker,
            times: state.times,
            gas: state.gas,
            outputs: state.outputs,
        })
    }

    /// For a pipe of width W and periodic length H \[m\] with particles of diameter d_p.
    pub fn new(
        width: f64,
        height: f64,
        diameter: f64,
        settings: PlugSettings,
    ) -> Result<Self, AnalysisError> {
        Ok(ConveyingAnalysis {
            detector: PlugDetector::new(width, height, diameter, settings)?,
            tracker: PlugTracker::new(height, TrackerSettings::for_pipe_length(height))?,
            times: Vec::new(),
            gas: Vec::new(),
            outputs: Vec::new(),
        })
    }

    /// For spheres in a 3-D pipe of cross-section `area` \[m^2\] and periodic length
    /// `height` \[m\] ([`PlugDetector::for_spheres`]); its outputs are recorded with
    /// [`ConveyingAnalysis::record_spheres`].
    pub fn for_spheres(
        area: f64,
        height: f64,
        diameter: f64,
        settings: PlugSettings,
    ) -> Result<Self, AnalysisError> {
        Ok(ConveyingAnalysis {
            detector: PlugDetector::for_spheres(area, height, diameter, settings)?,
            tracker: PlugTracker::new(height, TrackerSettings::for_pipe_length(height))?,
            times: Vec::new(),
            gas: Vec::new(),
            outputs: Vec::new(),
        })
    }

    /// The same run analysed again with a plug threshold of `threshold` (2-D solids
    /// fraction of a plug bin), replaying every saved output. `grid` is the gas grid
    /// (for the plug voidage), if the gas was solved.
    pub fn with_threshold(
        &self,
        grid: Option<&Grid>,
        threshold: f64,
    ) -> Result<Self, AnalysisError> {
        let mut settings = self.detector.settings();
        settings.threshold = threshold;
        let (w, h) = (self.detector.width(), self.detector.height());
        let mut again = ConveyingAnalysis::new(w, h, self.detector.diameter(), settings)?;
        let widen = |v: &[f32]| v.iter().map(|&x| f64::from(x)).collect::<Vec<f64>>();
        for ((time, gas), saved) in self.times.iter().zip(&self.gas).zip(&self.outputs) {
            let voidage = widen(&saved.voidage);
            let gas_view = grid
                .filter(|_| !voidage.is_empty())
                .map(|g| (g, voidage.as_slice(), gas.pressure_gradient));
            let (y, velocity_y) = (widen(&saved.y), widen(&saved.velocity_y));
            let means = (gas.wall_axial_force, gas.mean_pressure_gradient);
            again.record(*time, &y, &velocity_y, gas_view, means)?;
        }
        Ok(again)
    }

    /// Detects and tracks the plugs of one output, and records the gas and the wall
    /// force beside them. `gas` is `(grid, cell voidage, G)` when the gas is solved;
    /// `means` are the output interval's mean axial force of the side walls on the
    /// particles \[N\] and mean G over its gas steps [Pa/m].
    pub fn record(
        &mut self,
        time: f64,
        y: &[f64],
        velocity_y: &[f64],
        gas: Option<(&Grid, &[f64], f64)>,
        means: (f64, f64),
    ) -> Result<PlugSnapshot, AnalysisError> {
        let (wall_axial_force, mean_pressure_gradient) = means;
        let snapshot = self.detector.detect(time, y, velocity_y);
        self.tracker.record(&snapshot)?;
        let record = match gas {
            Some((grid, voidage, g)) => GasRecord {
                wall_axial_force,
                mean_pressure_gradient,
                pressure_gradient: g,
                plug_voidage: plug_voidage(grid, voidage, &snapshot),
                mean_voidage: voidage.iter().sum::<f64>() / voidage.len() as f64,
            },
            None => GasRecord {
                wall_axial_force,
                mean_pressure_gradient: f64::NAN,
                pressure_gradient: f64::NAN,
                plug_voidage: f64::NAN,
                mean_voidage: f64::NAN,
            },
        };
        let voidage = gas.map_or(Vec::new(), |(_, v, _)| narrow(v));
        self.keep(time, y, velocity_y, voidage, record);
        Ok(snapshot)
    }

    /// [`ConveyingAnalysis::record`] for spheres in a 3-D pipe: `voidages` gives the
    /// plug and the mean voidage of this output's plugs (the cells' voidage averaged
    /// over their open volumes). The cells' voidage is not kept, so a 3-D analysis
    /// cannot be replayed with another threshold.
    pub fn record_spheres(
        &mut self,
        time: f64,
        (y, velocity_y): (&[f64], &[f64]),
        pressure_gradient: f64,
        means: (f64, f64),
        voidages: impl FnOnce(&PlugSnapshot) -> (f64, f64),
    ) -> Result<PlugSnapshot, AnalysisError> {
        let (wall_axial_force, mean_pressure_gradient) = means;
        let snapshot = self.detector.detect(time, y, velocity_y);
        self.tracker.record(&snapshot)?;
        let (plug_voidage, mean_voidage) = voidages(&snapshot);
        let record = GasRecord {
            wall_axial_force,
            mean_pressure_gradient,
            pressure_gradient,
            plug_voidage,
            mean_voidage,
        };
        self.keep(time, y, velocity_y, Vec::new(), record);
        Ok(snapshot)
    }

    fn keep(
        &mut self,
        time: f64,
        y: &[f64],
        velocity_y: &[f64],
        voidage: Vec<f32>,
        gas: GasRecord,
    ) {
        self.outputs.push(SavedOutput {
            y: narrow(y),
            velocity_y: narrow(velocity_y),
            voidage,
        });
        self.times.push(time);
        self.gas.push(gas);
    }

    /// Cross-section solids fraction per bin of the last recorded output.
    pub fn profile(&self) -> &[f64] {
        self.detector.profile()
    }

    /// Bin height of the solids profile \[m\].
    pub fn bin_height(&self) -> f64 {
        self.detector.bin_height()
    }

    /// The tracker (tracks and per-output summaries).
    pub fn tracker(&self) -> &PlugTracker {
        &self.tracker
    }

    /// Statistics over the window from `start` (a time, or the detected end of the
    /// start-up transient) to the last output.
    pub fn statistics(&self, start: WindowStart) -> Result<ConveyingStatistics, AnalysisError> {
        self.statistics_until(start, None)
    }

    /// Statistics over the window from `start` to `end` (the last output if `None`).
    pub fn statistics_until(
        &self,
        start: WindowStart,
        end: Option<f64>,
    ) -> Result<ConveyingStatistics, AnalysisError> {
        let plugs = self.tracker.statistics_until(start, end)?;
        let window = [plugs.window_start, plugs.window_end];
        let in_window = || {
            self.times
                .iter()
                .zip(&self.gas)
                .filter(move |(t, _)| **t >= window[0] && **t <= window[1])
                .map(|(_, g)| *g)
        };
        let mean_of = |f: fn(&GasRecord) -> f64| {
            let values: Vec<f64> = in_window()
                .map(|g| f(&g))
                .filter(|v| v.is_finite())
                .collect();
            if values.is_empty() {
                f64::NAN
            } else {
                values.iter().sum::<f64>() / values.len() as f64
            }
        };
        Ok(ConveyingStatistics {
            analysis_window: window,
            plug_velocity: plugs.plug_velocity,
            plug_velocity_particles: plugs.particle_velocity_in_plugs,
            plug_length: plugs.mean_plug_length,
            plug_count: plugs.mean_plug_count,
            particles_between_plugs: plugs.between_fraction,
            pressure_gradient: mean_of(|g| g.pressure_gradient),
            plug_voidage: mean_of(|g| g.plug_voidage),
            mean_voidage: mean_of(|g| g.mean_voidage),
            wall_axial_force: mean_of(|g| g.wall_axial_force),
            mean_pressure_gradient: mean_of(|g| g.mean_pressure_gradient),
        })
    }

    /// The statistics of each of [`BATCHES`] equal batches of `window` (those that can
    /// be computed: a batch without a plug track long enough gives none).
    pub fn batch_statistics(&self, window: [f64; 2]) -> Vec<ConveyingStatistics> {
        let length = (window[1] - window[0]) / BATCHES as f64;
        (0..BATCHES)
            .filter_map(|b| {
                let start = window[0] + b as f64 * length;
                let end = if b + 1 == BATCHES {
                    window[1]
                } else {
                    start + length
                };
                self.statistics_until(WindowStart::Given(start), Some(end))
                    .ok()
            })
            .collect()
    }
}

/// Standard error of a window mean from its batch values (batch means): the sample
/// standard deviation of the finite values over the square root of their number;
/// `None` with fewer than two.
pub fn batch_standard_error(values: impl Iterator<Item = f64>) -> Option<f64> {
    let finite: Vec<f64> = values.filter(|v| v.is_finite()).collect();
    (finite.len() >= 2).then(|| standard_deviation(&finite) / (finite.len() as f64).sqrt())
}

/// Single precision, for the saved outputs.
fn narrow(v: &[f64]) -> Vec<f32> {
    v.iter().map(|&x| x as f32).collect()
}

/// Whether an axial position `y` lies inside one of the snapshot's plugs, in a
/// periodic pipe of length `height`.
pub fn inside_a_plug(snapshot: &PlugSnapshot, y: f64, height: f64) -> bool {
    snapshot
        .plugs
        .iter()
        .any(|p| (y - p.start).rem_euclid(height) < p.length)
}

/// The 3-D grid's voidage as the gas sees it: the mean over the cells whose centres
/// lie inside a plug, and over every cell, each cell weighted by its open volume
/// (NaN for the plugs when there are none).
pub fn open_volume_voidages(grid: &Grid3, voidage: &[f64], snapshot: &PlugSnapshot) -> (f64, f64) {
    let (mut all, mut plugs) = ([0.0; 2], [0.0; 2]);
    for j in 0..grid.ny {
        let inside = inside_a_plug(snapshot, (j as f64 + 0.5) * grid.dy, grid.height);
        for k in 0..grid.nz {
            for i in 0..grid.nx {
                let cell = grid.cell(i, k, j);
                let open = grid.open_volume(cell);
                all[0] += open * voidage[cell];
                all[1] += open;
                if inside {
                    plugs[0] += open * voidage[cell];
                    plugs[1] += open;
                }
            }
        }
    }
    let plug = if plugs[1] > 0.0 {
        plugs[0] / plugs[1]
    } else {
        f64::NAN
    };
    (plug, all[0] / all[1])
}

/// Mean cell voidage over the cells whose centres lie inside a plug (NaN if none).
fn plug_voidage(grid: &Grid, voidage: &[f64], snapshot: &PlugSnapshot) -> f64 {
    let (mut sum, mut cells) = (0.0, 0usize);
    for j in 0..grid.ny {
        let yc = (j as f64 + 0.5) * grid.dy;
        if inside_a_plug(snapshot, yc, grid.height) {
            for i in 0..grid.nx {
                sum += voidage[grid.cell(i, j)];
                cells += 1;
            }
        }
    }
    if cells == 0 {
        f64::NAN
    } else {
        sum / cells as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_batch_standard_error_is_the_spread_over_the_root_of_the_batches() {
        // Batches 1, 2, 3, 4, 5: sample standard deviation sqrt(2.5), over sqrt(5).
        let se = batch_standard_error([1.0, 2.0, f64::NAN, 3.0, 4.0, 5.0].into_iter());
        assert!((se.unwrap() - (2.5f64 / 5.0).sqrt()).abs() < 1e-15);
        assert_eq!(batch_standard_error([1.0, f64::NAN].into_iter()), None);
    }
}
