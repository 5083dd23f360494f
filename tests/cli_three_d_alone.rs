//! 3-D runs without the coupled gas (issue 16, "what to build": the slice's couplings
//! and closed pipes in 3-D), from the command line: the gas alone in the round pipe
//! against Hagen-Poiseuille; one-way, a gas the spheres do not change and a sphere
//! that falls at the drag law's terminal velocity; the spheres alone in a closed
//! column, their weight carried by the floor and the walls.

use std::collections::HashMap;
use std::path::PathBuf;
use std::process::Command;

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("plugflow-3d-alone-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

/// Runs `plugflow run` with `sets` into a fresh folder; returns the folder.
fn run(name: &str, sets: &[&str]) -> PathBuf {
    let out = scratch(name);
    let mut command = Command::new(env!("CARGO_BIN_EXE_plugflow"));
    command.args(["run", "--quiet", "--out"]).arg(&out);
    for set in sets {
        command.args(["--set", set]);
    }
    let result = command.output().unwrap();
    let stderr = String::from_utf8_lossy(&result.stderr);
    assert!(result.status.success(), "{sets:?}: {stderr}");
    out
}

/// `timeseries.csv` as rows of named columns.
fn series(dir: &std::path::Path) -> Vec<HashMap<String, f64>> {
    let text = std::fs::read_to_string(dir.join("timeseries.csv")).unwrap();
    let mut lines = text.lines();
    let names: Vec<&str> = lines.next().unwrap().split(',').collect();
    lines
        .map(|line| {
            let values = line.split(',').map(|v| v.parse::<f64>().unwrap());
            names.iter().map(|n| n.to_string()).zip(values).collect()
        })
        .collect()
}

fn summary(dir: &std::path::Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap()
}

#[test]
fn the_gas_alone_in_the_round_pipe_is_hagen_poiseuille_at_the_grids_first_order_error() {
    // No spheres, air without gravity held at 0.01 m/s through a 6 cm round pipe on
    // 10 x 10 cells across; 200 s is 20 of the viscous times R^2 / (5.78 nu), so the
    // flow is developed. Hagen-Poiseuille: G = 32 mu U / D^2.
    let dir = run(
        "poiseuille",
        &[
            "pipe.shape=round",
            "particles.count=0",
            "pipe.gravity=0",
            "pipe.height=0.03",
            "grid.nx=10",
            "grid.ny=3",
            "gas.superficial_velocity=0.01",
            "gas.tolerance=1e-11",
            "time.step=0.2",
            "time.duration=200",
            "output.every=10",
            "output.vtk_every=100",
        ],
    );
    let rows = series(&dir);
    let (last, before) = (&rows[rows.len() - 1], &rows[rows.len() - 2]);
    let g = last["pressure_gradient"];
    assert!(
        (g / before["pressure_gradient"] - 1.0).abs() < 1e-9,
        "developed"
    );
    let exact = 32.0 * 1.8e-5 * 0.01 / (0.06 * 0.06);
    // The velocity the gradient drives, against Hagen-Poiseuille: the solver's cut-cell
    // wall is first order, 12.75 % too fast on 10 cells (tests/gas3d.rs, a fixed
    // gradient); the same figure here, through the case file and the run.
    let error = exact / g - 1.0;
    assert!((error - 0.1275).abs() < 5e-4, "{error}");
    assert!(last["mean_particle_vy"].is_nan(), "no spheres");
    let s = summary(&dir);
    assert!(s["plug_velocity"].is_null(), "no plugs without spheres");
    assert_eq!(s["gas_interstitial_velocity"].as_f64(), Some(0.01));
    assert!(dir.join("gas.pvd").exists());
}

/// A short run of the paper's round pipe cut to 0.1 m, with `more` settings.
fn short_round_pipe<'a>(more: &[&'a str]) -> Vec<&'a str> {
    let mut sets = vec![
        "pipe.shape=round",
        "pipe.height=0.1",
        "grid.ny=5",
        "time.duration=0.02",
        "output.every=0.002",
        "output.vtk_every=0",
    ];
    sets.extend_from_slice(more);
    sets
}

#[test]
fn one_way_the_spheres_feel_the_gas_and_the_gas_does_not_feel_them() {
    // 300 spheres at random in the gas at 2.9 m/s, one-way: the gas's G, mean G and
    // superficial velocity are those of the gas alone, to the bit, while the spheres
    // fall slower than -g t, held back by the drag.
    let one_way = run(
        "one-way",
        &short_round_pipe(&[
            "gas.coupling=one-way",
            "particles.count=300",
            "particles.initial=random",
        ]),
    );
    let alone = run("gas-alone", &short_round_pipe(&["particles.count=0"]));
    let (a, b) = (series(&one_way), series(&alone));
    assert_eq!(a.len(), 10);
    for (x, y) in a.iter().zip(&b) {
        for column in [
            "pressure_gradient",
            "mean_pressure_gradient",
            "gas_superficial_velocity",
        ] {
            assert_eq!(x[column].to_bits(), y[column].to_bits(), "{column}");
        }
    }
    let last = &a[a.len() - 1];
    let free_fall = -9.81 * last["time"];
    assert!(last["mean_particle_vy"] > 0.9 * free_fall, "{last:?}");
    assert!(last["mean_particle_vy"] < 0.5 * free_fall, "{last:?}");
    // The void-weighted gas velocity of a gas that fills the pipe is its own.
    assert_eq!(
        summary(&one_way)["gas_interstitial_velocity"].as_f64(),
        Some(2.9)
    );
}

#[test]
fn one_way_a_sphere_falls_through_still_air_to_its_terminal_velocity() {
    // One sphere of the paper's (3 mm, 900 kg/m^3) released from rest in still air
    // (`superficial_velocity = 0`), cells of 3 cm across so that the voidage it sees
    // is 0.9992. docs/model.md's settling figures (PHYSICS-NOTES §1a): u_t = 8.156 m/s
    // (Schiller-Naumann, capped at Cd = 0.44 above Re = 1000; without the cap 9.058);
    // Cd = 0.44 from rest gives v = u_t tanh(t / 0.8325 s) = 8.116 m/s at 2.5 s.
    let dir = run(
        "terminal",
        &[
            "pipe.shape=round",
            "grid.nx=2",
            "gas.coupling=one-way",
            "gas.superficial_velocity=0",
            "particles.count=1",
            "particles.initial=random",
            "time.step=5e-5",
            "time.particle_substeps=10",
            "time.duration=4",
            "output.every=0.5",
            "output.vtk_every=0",
        ],
    );
    let rows = series(&dir);
    let at = |t: f64| {
        let row = rows.iter().find(|r| (r["time"] - t).abs() < 1e-6).unwrap();
        -row["mean_particle_vy"]
    };
    // Measured: 8.1125 at 2.5 s and 8.1524 at 4 s (the voidage's Wen-Yu factor
    // 0.9992^-2.65 lowers u_t by 0.1 %).
    assert!((at(2.5) / 8.116 - 1.0).abs() < 3e-3, "{}", at(2.5));
    assert!((at(4.0) / 8.156 - 1.0).abs() < 3e-3, "{}", at(4.0));
}

/// 800 spheres poured into a closed round column 3 cm across and 10 cm tall, gas off,
/// friction 0.3 between spheres and `wall_friction` at the wall, contact solve with
/// sleep, 20 ms after the pour.
fn column(name: &str, wall_friction: &str) -> PathBuf {
    let wall = format!("particles.wall_friction={wall_friction}");
    run(
        name,
        &[
            "pipe.shape=round",
            "pipe.width=0.03",
            "pipe.height=0.1",
            "pipe.axial=closed",
            "grid.nx=3",
            "grid.ny=5",
            "gas.coupling=none",
            "particles.count=800",
            "particles.initial=poured",
            "particles.friction=0.3",
            &wall,
            "collisions.resting_contacts=contact-solve",
            "collisions.sleep=true",
            "time.step=1e-4",
            "time.duration=0.02",
            "output.every=0.01",
            "output.vtk_every=0",
        ],
    )
}

#[test]
fn the_spheres_alone_in_a_closed_column_rest_on_its_floor_and_walls() {
    let mass = 800.0 * 900.0 * std::f64::consts::PI / 6.0 * 0.003f64.powi(3);
    let weight = mass * 9.81;
    for (name, wall_friction) in [("smooth", "0"), ("rough", "0.3")] {
        let dir = column(name, wall_friction);
        let rows = series(&dir);
        let (first, last) = (&rows[0], &rows[1]);
        // The axial momentum balance over the last output interval: floor and walls
        // less the weight give the spheres' change of momentum, to round-off.
        let carried = last["floor_force"] + last["wall_axial_force"];
        let change = mass * (last["mean_particle_vy"] - first["mean_particle_vy"]) / 0.01;
        assert!(
            (carried - weight - change).abs() < 1e-9 * weight,
            "{name}: {carried} - {weight} against {change}"
        );
        assert!(change.abs() < 2e-3 * weight, "{name}: at rest, {change}");
        let share = last["wall_axial_force"] / weight;
        if wall_friction == "0" {
            // A smooth round wall pushes along its radius only.
            assert_eq!(share, 0.0, "{name}");
        } else {
            // Measured: 9.0 % (Janssen's walls, as in the slice's columns).
            assert!((0.03..0.3).contains(&share), "{name}: walls carry {share}");
        }
        assert!(last["pressure_gradient"].is_nan(), "{name}: no gas");
        let s = summary(&dir);
        assert!(s["gas_weight_gradient"].is_null(), "{name}");
        assert!(!dir.join("gas.pvd").exists(), "{name}: no gas written");
    }
}

#[test]
fn a_sliding_wall_sets_a_sphere_lying_on_it_rolling_at_two_sevenths_of_its_speed() {
    // One sphere dropped onto the lower wall of a horizontal square duct whose side
    // walls slide along the axis at V = 0.1 m/s (the spheres alone; impulses in both
    // schemes, and the contact solve). Each impulse acts at the contact point, so the
    // sphere's angular momentum about it, m R v - I w = 0 from rest, is kept; when it
    // stops slipping, v + R w = V, so v = K V / (1 + K) = 2 V / 7 (K = 2/5, the solid
    // sphere's I = K m R^2), and the wall pushes no more along the axis.
    for scheme in ["simplified", "event-driven", "contact-solve"] {
        let scheme_set = match scheme {
            "contact-solve" => "collisions.resting_contacts=contact-solve".to_string(),
            _ => format!("collisions.scheme={scheme}"),
        };
        let dir = run(
            &format!("sliding-{scheme}"),
            &[
                "pipe.shape=square",
                "pipe.width=0.03",
                "pipe.height=0.03",
                "pipe.inclination=90",
                "pipe.wall_velocity=0.1",
                "grid.nx=3",
                "grid.ny=3",
                "gas.coupling=none",
                "particles.count=1",
                "particles.initial=random",
                "particles.friction=0.3",
                "particles.wall_friction=0.3",
                "particles.wall_restitution=0.3",
                &scheme_set,
                "time.step=1e-4",
                "time.duration=0.5",
                "output.every=0.1",
                "output.vtk_every=0",
            ],
        );
        let rows = series(&dir);
        let last = &rows[rows.len() - 1];
        let rolling = 2.0 / 7.0 * 0.1;
        assert!(
            (last["mean_particle_vy"] - rolling).abs() < 1e-12,
            "{scheme}: {last:?}"
        );
        assert_eq!(last["wall_axial_force"], 0.0, "{scheme}");
    }
}
