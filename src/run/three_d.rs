//! A run of a 3-D case (`pipe.shape = "square"` or `"round"`): the coupled 3-D step
//! from a close-packed start, with a time series, ParaView files of the spheres and a
//! summary with the slice's plug figures, and pictures (docs/running.md, "Three
//! dimensions"). Checkpoints are not there yet.

use std::fmt::Write as _;
use std::time::Instant;

use serde::{Deserialize, Serialize};

use super::{
    io_error, prepare_folder, summarise, Progress, RunEnd, RunError, RunOptions, RunTally, Summary,
};
use crate::analysis::conveying::{open_volume_voidages, ConveyingAnalysis};
use crate::analysis::plugs::PlugSettings;
use crate::case::Case;
use crate::output::vtk::{
    write_gas3_vtr, write_spheres_vtp, GasFields3, PvdCollection, SphereFrame,
};
use crate::output::write_atomic;
use crate::simulation3::Simulation3;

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
    /// and the gas's weight `rho_g g`.
    pub gas_wall_shear_gradient: f64,
    /// The gas's weight along the pipe, `rho_g g cos(theta)` [Pa/m].
    pub gas_weight_gradient: f64,
    /// Wall time per simulated second.
    pub wall_seconds_per_simulated_second: f64,
}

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

/// Runs a checked 3-D case to the end and writes its run folder: `case.toml`,
/// `timeseries.csv` (rewritten whole at each output, atomically), `particles.pvd` and
/// `gas.pvd` with `vtk/`, `solids_profile.csv`, `summary.json` and its pictures
/// (docs/running.md, "Three dimensions").
pub fn run3d(case: &Case, options: &RunOptions) -> Result<Summary3, RunError> {
    let (setup, spheres) = crate::case::build::setup3(case).map_err(RunError::Case)?;
    let mut sim = Simulation3::new(&setup, spheres)?;
    prepare_folder(options)?;
    let dir = &options.dir;
    let case_path = dir.join("case.toml");
    write_atomic(&case_path, case.to_toml().as_bytes()).map_err(io_error(&case_path))?;
    let vtk = dir.join("vtk");

    let dt = case.time.step;
    let total = (case.time.duration / dt).round() as u64;
    let every = ((case.output.every / dt).round() as u64).max(1);
    // `output.vtk_every = 0`: no ParaView frames (as in the slice), so no side views
    // or cross-sections either.
    let vtk_every =
        (case.output.vtk_every > 0.0).then(|| ((case.output.vtk_every / dt).round() as u64).max(1));
    let progress = Progress::new(options.progress, total);
    let mut series = String::from(
        "time,pressure_gradient,mean_pressure_gradient,gas_superficial_velocity,mean_particle_vy,wall_axial_force,gas_wall_shear,plug_count,mean_plug_length,pair_collisions,wall_collisions,max_overlap\n",
    );
    let mut pvd = PvdCollection::new();
    let mut gas_pvd = PvdCollection::new();
    let mut analysis = plug_analysis(case, sim.pipe());
    let mut tally = RunTally::default();
    let mut profiles = super::plot3d::Profiles::default();
    let mut interval = Interval::default();
    let mut shear_sum = 0.0;
    let mass = setup.particles.mass();
    let n = sim.spheres().len();
    if vtk_every.is_some() {
        std::fs::create_dir_all(&vtk).map_err(io_error(&vtk))?;
        write_frame(&sim, &vtk, 0, (&mut pvd, &mut gas_pvd), dir)?;
    }
    let started = Instant::now();
    for step in 1..=total {
        if super::stop_requested() {
            return Err(RunError::Stopped {
                dir: dir.clone(),
                time: sim.time(),
            });
        }
        let (report, stats, budget) = sim.step(dt)?;
        interval.add(report.driving_gradient, budget.gas.wall_shear, &stats);
        shear_sum += budget.gas.wall_shear;
        if step % every == 0 || step == total {
            let mean_vy = sim.spheres().momentum()[1] / n as f64;
            let wall_force = mass * interval.side_wall_axial / (interval.steps as f64 * dt);
            let mean_g = interval.g_sum / interval.steps as f64;
            let shear = interval.shear_sum / interval.steps as f64;
            tally.add_figures(
                report.driving_gradient,
                wall_force,
                mean_g,
                interval.pairs + interval.walls,
                interval.max_overlap,
            );
            let snapshot = analysis
                .as_mut()
                .and_then(|a| observe(a, &sim, report.driving_gradient, (wall_force, mean_g)).ok());
            if let (Some(a), true) = (&analysis, snapshot.is_some()) {
                profiles.add(sim.time(), a.profile());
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
                series,
                "{},{},{mean_g},{},{mean_vy},{wall_force},{shear},{plugs},{length},{},{},{}",
                sim.time(),
                report.driving_gradient,
                report.superficial_velocity,
                interval.pairs,
                interval.walls,
                interval.max_overlap
            );
            interval = Interval::default();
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
        if vtk_every.is_some_and(|every| step % every == 0 || step == total) {
            write_frame(&sim, &vtk, step, (&mut pvd, &mut gas_pvd), dir)?;
            profiles.write(dir)?;
        } else if step == total {
            profiles.write(dir)?;
        }
    }
    progress.finish();
    let wall_seconds = started.elapsed().as_secs_f64();
    let duration = sim.time();
    let volume = sim.pipe().volume();
    let end = RunEnd {
        simulated_time: duration,
        steps: total,
        volume,
        final_kinetic_energy: mass * sim.spheres().kinetic_energy(sim.diameter() / 2.0).0,
        wall_time: wall_seconds,
    };
    let figures = summarise(case, analysis.as_ref(), &tally, end);
    let (axial_gravity, _) = case.pipe.gravity_components();
    let summary = Summary3 {
        shape: format!("{:?}", sim.pipe().shape).to_lowercase(),
        figures,
        gas_wall_shear_gradient: -shear_sum / total.max(1) as f64 / volume,
        gas_weight_gradient: case.gas.density * axial_gravity,
        wall_seconds_per_simulated_second: wall_seconds / duration.max(f64::MIN_POSITIVE),
    };
    let path = dir.join("summary.json");
    let json = serde_json::to_string_pretty(&summary).expect("a summary serialises");
    write_atomic(&path, json.as_bytes()).map_err(io_error(&path))?;
    super::plot3d::plot3d(dir, case)?;
    Ok(summary)
}

/// What the steps of one output interval add up to.
#[derive(Debug, Default)]
struct Interval {
    steps: u64,
    g_sum: f64,
    shear_sum: f64,
    /// Axial momentum the side walls gave the spheres, per unit sphere mass [m/s].
    side_wall_axial: f64,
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
    let series = [(pvd, name, "particles.pvd"), (gas_pvd, gas_name, "gas.pvd")];
    for (collection, file, collection_name) in series {
        collection.add(sim.time(), format!("vtk/{file}"));
        let path = dir.join(collection_name);
        collection.write(&path).map_err(io_error(&path))?;
    }
    Ok(())
}

/// Plug detection and tracking in the 3-D pipe (docs/model.md §7 with the 3-D profile
/// of [`crate::analysis::plugs`]). `analysis.threshold` is the slice's 2-D solids
/// fraction; in 3-D it is compared with `3/2 phi_3d`, the 2-D fraction of spheres in a
/// slab one diameter thick (`V_p = (2/3) A_p d_p`), so the same key means the same
/// packing in both.
fn plug_analysis(case: &Case, pipe: &crate::pipe3d::Pipe3) -> Option<ConveyingAnalysis> {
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
    analysis.record_spheres(
        sim.time(),
        (&s.y, &s.vy),
        pressure_gradient,
        means,
        |snapshot| open_volume_voidages(grid, voidage, snapshot),
    )
}
