//! A run of a 3-D case (`pipe.shape = "square"` or `"round"`): the coupled 3-D step
//! from a close-packed start, with a time series, ParaView files of the spheres and a
//! summary (docs/running.md, "Three dimensions"). Checkpoints, pictures and the plug
//! analysis of the slice are not there yet.

use std::fmt::Write as _;
use std::time::Instant;

use serde::{Deserialize, Serialize};

use super::{io_error, prepare_folder, Progress, RunError, RunOptions};
use crate::case::Case;
use crate::output::vtk::{write_spheres_vtp, PvdCollection, SphereFrame};
use crate::output::write_atomic;
use crate::simulation3::Simulation3;

/// `summary.json` of a 3-D run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Summary3 {
    /// `square` or `round`.
    pub shape: String,
    /// Spheres.
    pub particles: usize,
    /// Simulated time \[s\].
    pub duration: f64,
    /// Steps taken.
    pub steps: u64,
    /// Mean driving pressure gradient G over the run [Pa/m].
    pub mean_pressure_gradient: f64,
    /// The spheres' weight per unit pipe volume, `N m g_axial / V` [Pa/m].
    pub weight_gradient: f64,
    /// Mean axial velocity of the spheres over the second half of the run [m/s].
    pub mean_particle_velocity: f64,
    /// Gas superficial velocity at the end [m/s].
    pub gas_superficial_velocity: f64,
    /// Pair and wall collisions.
    pub pair_collisions: u64,
    pub wall_collisions: u64,
    /// Largest overlap found / d_p.
    pub max_overlap: f64,
    /// The plugs over the analysis window (`analysis.window_start`), when any could be
    /// tracked: their velocity U_p, length, the particles' mean velocity in them, the
    /// fraction of particles between them.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub plugs: Option<crate::analysis::tracking::PlugStatistics>,
    /// Wall time of the stepping \[s\].
    pub wall_seconds: f64,
    /// Wall time per simulated second.
    pub wall_seconds_per_simulated_second: f64,
}

impl Summary3 {
    /// One line for the terminal.
    pub fn brief(&self) -> String {
        format!(
            "{} pipe, {} spheres, {:.3} s: <v_p> = {:.3} m/s, mean G = {:.0} Pa/m (weight {:.0}), {:.0} s of wall time per simulated second",
            self.shape,
            self.particles,
            self.duration,
            self.mean_particle_velocity,
            self.mean_pressure_gradient,
            self.weight_gradient,
            self.wall_seconds_per_simulated_second
        )
    }
}

/// Runs a checked 3-D case to the end and writes its run folder: `case.toml`,
/// `timeseries.csv` (rewritten whole at each output, atomically), `particles.pvd` with
/// `vtk/spheres_*.vtp`, `summary.json`.
pub fn run3d(case: &Case, options: &RunOptions) -> Result<Summary3, RunError> {
    let (setup, spheres) = crate::case::build::setup3(case)
        .map_err(|e| RunError::Case(crate::case::CaseError::Parse(format!("[grid]: {e}"))))?;
    let mut sim = Simulation3::new(&setup, spheres)?;
    prepare_folder(options)?;
    let dir = &options.dir;
    let case_path = dir.join("case.toml");
    write_atomic(&case_path, case.to_toml().as_bytes()).map_err(io_error(&case_path))?;
    let vtk = dir.join("vtk");
    std::fs::create_dir_all(&vtk).map_err(io_error(&vtk))?;

    let dt = case.time.step;
    let total = (case.time.duration / dt).round() as u64;
    let every = ((case.output.every / dt).round() as u64).max(1);
    let vtk_every = ((case.output.vtk_every / dt).round() as u64).max(1);
    let progress = Progress::new(options.progress, total);
    let mut series = String::from(
        "time,pressure_gradient,gas_superficial_velocity,mean_particle_vy,pair_collisions,wall_collisions,max_overlap\n",
    );
    let mut pvd = PvdCollection::new();
    let mut plugs = Plugs3::new(case, sim.pipe());
    let (mut g_sum, mut v_sum, mut v_count) = (0.0, 0.0, 0u64);
    let (mut pairs, mut walls, mut overlap) = (0u64, 0u64, 0.0f64);
    let (mut since_pairs, mut since_walls) = (0u64, 0u64);
    let mass = setup.particles.mass();
    let n = sim.spheres().len();
    write_frame(&sim, &vtk, 0, &mut pvd, dir)?;
    let started = Instant::now();
    for step in 1..=total {
        if super::stop_requested() {
            return Err(RunError::Stopped {
                dir: dir.clone(),
                time: sim.time(),
            });
        }
        let (report, stats, _) = sim.step(dt)?;
        g_sum += report.driving_gradient;
        since_pairs += stats.pair_collisions;
        since_walls += stats.wall_collisions;
        overlap = overlap.max(stats.max_overlap);
        let mean_vy = sim.spheres().momentum()[1] / n as f64;
        if 2 * step > total {
            v_sum += mean_vy;
            v_count += 1;
        }
        if step % every == 0 || step == total {
            let _ = writeln!(
                series,
                "{},{},{},{},{since_pairs},{since_walls},{}",
                sim.time(),
                report.driving_gradient,
                report.superficial_velocity,
                mean_vy,
                stats.max_overlap
            );
            plugs.record(&sim);
            pairs += since_pairs;
            walls += since_walls;
            (since_pairs, since_walls) = (0, 0);
            let path = dir.join("timeseries.csv");
            write_atomic(&path, series.as_bytes()).map_err(io_error(&path))?;
            if let Some(bar) = &progress.bar {
                bar.set_position(step);
                bar.set_message(format!(
                    "t = {:.3} s, G = {:.0} Pa/m, <v_p> = {mean_vy:.3} m/s",
                    sim.time(),
                    report.driving_gradient
                ));
            }
        }
        if step % vtk_every == 0 || step == total {
            write_frame(&sim, &vtk, step, &mut pvd, dir)?;
        }
    }
    progress.finish();
    let wall_seconds = started.elapsed().as_secs_f64();
    let duration = sim.time();
    let (axial_gravity, _) = case.pipe.gravity_components();
    let summary = Summary3 {
        shape: format!("{:?}", sim.pipe().shape).to_lowercase(),
        particles: n,
        duration,
        steps: total,
        mean_pressure_gradient: g_sum / total.max(1) as f64,
        weight_gradient: n as f64 * mass * axial_gravity / sim.pipe().volume(),
        mean_particle_velocity: if v_count > 0 {
            v_sum / v_count as f64
        } else {
            f64::NAN
        },
        gas_superficial_velocity: sim.gas_solver().superficial_flux(&sim.gas().v),
        pair_collisions: pairs + since_pairs,
        wall_collisions: walls + since_walls,
        max_overlap: overlap,
        plugs: plugs.statistics(case),
        wall_seconds,
        wall_seconds_per_simulated_second: wall_seconds / duration.max(f64::MIN_POSITIVE),
    };
    let path = dir.join("summary.json");
    let json = serde_json::to_string_pretty(&summary).expect("a summary serialises");
    write_atomic(&path, json.as_bytes()).map_err(io_error(&path))?;
    Ok(summary)
}

/// `vtk/spheres_<step>.vtp`, added to `particles.pvd` (rewritten).
fn write_frame(
    sim: &Simulation3,
    vtk: &std::path::Path,
    step: u64,
    pvd: &mut PvdCollection,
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
    let pvd_path = dir.join("particles.pvd");
    pvd.write(&pvd_path).map_err(io_error(&pvd_path))
}

/// Plug detection and tracking in the 3-D pipe (docs/model.md §7 with the 3-D profile
/// of [`crate::analysis::plugs`]). `analysis.threshold` is the slice's 2-D solids
/// fraction; in 3-D it is compared with `3/2 phi_3d`, the 2-D fraction of spheres in a
/// slab one diameter thick (`V_p = (2/3) A_p d_p`), so the same key means the same
/// packing in both.
struct Plugs3 {
    detector: Option<crate::analysis::plugs::PlugDetector>,
    tracker: Option<crate::analysis::tracking::PlugTracker>,
}

impl Plugs3 {
    fn new(case: &Case, pipe: &crate::pipe3d::Pipe3) -> Self {
        use crate::analysis::plugs::{PlugDetector, PlugSettings};
        use crate::analysis::tracking::{PlugTracker, TrackerSettings};
        let d = case.particles.diameter;
        let mut settings = PlugSettings::for_particle_diameter(d);
        settings.threshold = case.analysis.threshold * 2.0 / 3.0;
        let detector =
            PlugDetector::for_spheres(pipe.cross_section(), pipe.height, d, settings).ok();
        let tracker =
            PlugTracker::new(pipe.height, TrackerSettings::for_pipe_length(pipe.height)).ok();
        Plugs3 { detector, tracker }
    }

    fn record(&mut self, sim: &Simulation3) {
        if let (Some(detector), Some(tracker)) = (&mut self.detector, &mut self.tracker) {
            let s = sim.spheres();
            let snapshot = detector.detect(sim.time(), &s.y, &s.vy);
            if tracker.record(&snapshot).is_err() {
                self.tracker = None;
            }
        }
    }

    fn statistics(&self, case: &Case) -> Option<crate::analysis::tracking::PlugStatistics> {
        use crate::analysis::tracking::WindowStart;
        use crate::case::WindowStartCase;
        let start = match case.analysis.window_start {
            WindowStartCase::Time(t) => WindowStart::Given(t),
            WindowStartCase::Word(_) => WindowStart::Automatic,
        };
        let stats = self.tracker.as_ref()?.statistics(start).ok()?;
        stats.plug_velocity.is_finite().then_some(stats)
    }
}
