//! The paper's case end to end (docs/model.md §1.2, §8; issue "two-way coupling", items
//! 2 and 4).
//!
//! `plug_forms_and_fills_the_cross_section` is the short run of the default suite:
//! from the packed bed at rest, the gas at U_g = 2.9 m/s lifts the bed as one plug
//! that fills the pipe's width and moves up. The long validations (statistically
//! steady plug flow against the 1-D model and the paper) are `#[ignore]`d: run them
//! with `cargo test --release --test coupled_plug -- --ignored` (several minutes).

use plugflow::analysis::conveying::ConveyingAnalysis;
use plugflow::analysis::plugs::PlugSettings;
use plugflow::case::{build, Case};
use plugflow::simulation::Simulation;

fn paper_case(overrides: &[&str]) -> Case {
    let o: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    Case::from_toml_with_overrides("", &o).unwrap()
}

#[test]
fn plug_forms_and_fills_the_cross_section() {
    let case = paper_case(&[]);
    let mut sim = Simulation::new(&build::setup(&case)).unwrap();
    let d = case.particles.diameter;
    let mut analysis = ConveyingAnalysis::new(
        case.pipe.width,
        case.pipe.height,
        d,
        PlugSettings::for_particle_diameter(d),
    )
    .unwrap();
    let steps_per_output = 1000;
    let mut last = None;
    for _ in 0..15 {
        for _ in 0..steps_per_output {
            sim.step().unwrap();
        }
        let p = sim.particles().unwrap();
        let g = sim.gas_state().unwrap().driving_gradient;
        let eps = sim.cell_voidage().unwrap();
        last = Some(
            analysis
                .record(
                    sim.time(),
                    &p.y,
                    &p.vy,
                    Some((sim.grid(), eps, g)),
                    (0.0, g),
                )
                .unwrap(),
        );
    }
    let snapshot = last.unwrap();
    println!("t = {:.3} s: {:?}", snapshot.time, snapshot.plugs);
    // One plug, 0.15-0.45 m long (docs/model.md §8: 20-35 cm), that fills the
    // cross-section: its bins hold more than 70 % solids by area (random dense disks:
    // ~0.82).
    assert!(
        !snapshot.plugs.is_empty(),
        "no plug at t = {}",
        snapshot.time
    );
    let plug = snapshot
        .plugs
        .iter()
        .max_by(|a, b| a.length.total_cmp(&b.length))
        .unwrap();
    assert!(
        plug.length > 0.15 && plug.length < 0.45,
        "plug length {}",
        plug.length
    );
    assert!(
        plug.solids_fraction > 0.7,
        "plug solids fraction {}",
        plug.solids_fraction
    );
    // It is being conveyed upward: its particles move up at more than 1 m/s.
    assert!(
        plug.mean_velocity > 1.0,
        "plug particles' velocity {}",
        plug.mean_velocity
    );
    let stats = analysis
        .statistics(plugflow::analysis::tracking::WindowStart::Given(0.05))
        .unwrap();
    println!("{stats:?}");
    assert!(
        stats.plug_velocity > 1.0,
        "tracked plug velocity {}",
        stats.plug_velocity
    );
    // Overlaps stay small: the hard spheres do not interpenetrate.
    let row = sim.sample();
    assert!(
        row.max_overlap < 0.05,
        "largest overlap {} d_p",
        row.max_overlap
    );
}

/// Runs the paper's case for `duration` seconds and returns its summary.
fn run_summary(overrides: &[&str], name: &str) -> plugflow::run::Summary {
    let case = paper_case(overrides);
    let dir = std::env::temp_dir().join(format!("plugflow-long-{}-{name}", std::process::id()));
    let options = plugflow::run::RunOptions {
        dir: dir.clone(),
        overwrite: true,
        progress: false,
        threads: 1,
    };
    let summary = plugflow::run::run(&case, &options).unwrap();
    let _ = std::fs::remove_dir_all(&dir);
    summary
}

/// Statistically steady plug flow, N = 2700, U_g = 2.9 m/s (docs/model.md §6.2, §8):
/// - 20-32 % of the particles between plugs, raining off the plug's back: what the
///   model gives on the paper's grid (the rain study of docs/results.md: 26.5 % over
///   2.5 s, 22-28 % over every reading of the paper, 0.2 % between seeds; the paper's
///   "almost none" needs cells no taller than a particle);
/// - U_p within 15 % of the frictionless 1-D model with the run's own plug voidage and
///   mean solids fraction, and within 20 % of the paper's 2.8 m/s;
/// - the mean G over every gas step balances the weight of particles and gas within
///   3 % (N m g / (W H d_p) = 2080.3 Pa/m, gas 11.8 Pa/m times the mean voidage;
///   measured over 2.5 s: 0.0 %). The mean of G at the output instants is a noisy
///   sample of a G that fluctuates from step to step by 60 % of its mean.
#[test]
#[ignore = "long validation (minutes): cargo test --release --test coupled_plug -- --ignored"]
fn steady_plug_flow_matches_the_plug_model_and_the_paper() {
    let s = run_summary(&["time.duration=4.0", "output.vtk_every=0"], "steady");
    println!("{}", serde_json::to_string_pretty(&s).unwrap());
    let up = s.plug_velocity.unwrap();
    let model = s.plug_velocity_model.unwrap();
    let between = s.particles_between_plugs.unwrap();
    assert!((0.20..0.32).contains(&between), "{between} between plugs");
    assert!(
        (up - model).abs() / model < 0.15,
        "U_p {up} vs 1-D model {model}"
    );
    assert!((up - 2.8).abs() / 2.8 < 0.20, "U_p {up} vs the paper's 2.8");
    let weight = 2080.3 + 11.8 * s.mean_voidage.unwrap();
    let g = s.mean_pressure_gradient.unwrap();
    assert!(
        (g - weight).abs() / weight < 0.03,
        "mean G {g} vs weight {weight}"
    );
}

/// The mean driving gradient balances the weight of particles and gas (docs/model.md
/// §3.4), and what remains is the 2-D/3-D volume mismatch, quantified from the run's own
/// momentum budget: averaged over the steady window,
///   G (sum eps_f V + N V_p) + F_p'(gas) + F_p'(particles) + F_wall = N m g + rho_g g sum eps_f V
/// closes to 1 % (the axial momentum does not drift), while G alone is within 10 % of
/// (N m g + rho_g g <eps> V) / V.
#[test]
#[ignore = "long validation (minutes): cargo test --release --test coupled_plug -- --ignored"]
fn mean_driving_gradient_balances_the_weight_and_the_mismatch_is_the_voidage_map() {
    let case = paper_case(&[]);
    let mut sim = Simulation::new(&build::setup(&case)).unwrap();
    let (start, end) = (1.0, 3.0);
    let steps = |t: f64| (t / case.time.step).round() as usize;
    for _ in 0..steps(start) {
        sim.step().unwrap();
    }
    let volume = sim.grid().volume();
    let (mut g_sum, mut eps_volume, mut pressure, mut wall, mut weight, mut n) =
        (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    for _ in steps(start)..steps(end) {
        sim.step().unwrap();
        let b = sim.axial_budget().unwrap();
        let g = sim.gas_state().unwrap().driving_gradient;
        g_sum += g;
        eps_volume += b.gas.driving / g; // sum eps_f V
        pressure += b.gas.pressure_voidage + b.particle_pressure_perturbation;
        wall += b.gas.wall_shear;
        weight += -(b.gas.gravity + b.particle_gravity);
        n += 1.0;
    }
    let (g, eps_volume, pressure, wall, weight) = (
        g_sum / n,
        eps_volume / n,
        pressure / n,
        wall / n,
        weight / n,
    );
    let solids_volume = case.particles.count as f64 * case.particle_volume();
    let driving = g * (eps_volume + solids_volume);
    let closure = (driving + pressure + wall - weight) / weight;
    let naive = weight / volume;
    println!(
        "G = {g:.1} Pa/m; weight/V = {naive:.1} Pa/m ({:+.2} %); driving volume / V = {:.4}; \
         p' forces = {:.3} % of the weight; wall = {:.4} %; closure {closure:.2e}",
        100.0 * (g - naive) / naive,
        (eps_volume + solids_volume) / volume,
        100.0 * pressure / weight,
        100.0 * wall / weight
    );
    assert!(
        closure.abs() < 0.01,
        "time-averaged budget open by {closure:e}"
    );
    assert!((g - naive).abs() / naive < 0.10, "G {g} vs weight {naive}");
}

/// A gas step of 10 or 20 particle steps (`time.particle_substeps = k`, gas and coupling
/// at k x 1e-5 s) changes the plug velocity of the paper's case by less than 2 % (issue
/// "two-way coupling": the condition for offering a larger gas step). Same case and
/// seed, 2.5 s each, U_p from the distance the plug travels over the analysis window.
#[test]
#[ignore = "long validation (minutes): cargo test --release --test coupled_plug -- --ignored"]
fn particle_substeps_change_the_plug_velocity_by_less_than_two_percent() {
    let base = ["time.duration=2.5", "output.vtk_every=0"];
    let paper = run_summary(&base, "substeps-1");
    let u1 = paper.plug_velocity.unwrap();
    println!(
        "k = 1: U_p {u1:.4} m/s, plug length {:.4} m, wall time {:.0} s",
        paper.plug_length.unwrap(),
        paper.wall_time
    );
    for k in [10, 20] {
        let setting = format!("time.particle_substeps={k}");
        let sub = run_summary(
            &[&base[..], &[setting.as_str()]].concat(),
            &format!("substeps-{k}"),
        );
        let uk = sub.plug_velocity.unwrap();
        println!(
            "k = {k}: U_p {uk:.4} m/s ({:+.2} %), plug length {:.4} m, wall time {:.0} s",
            100.0 * (uk - u1) / u1,
            sub.plug_length.unwrap(),
            sub.wall_time
        );
        assert!(
            (uk - u1).abs() / u1 < 0.02,
            "k = {k}: U_p moved by {:.2} %",
            100.0 * (uk - u1) / u1
        );
    }
}
