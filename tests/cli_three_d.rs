//! `plugflow run` of the 3-D shapes (issue 16): a short coupled run writes its folder
//! (case, time series, ParaView spheres, summary), and what the 3-D path cannot run yet
//! is refused with exit status 2, naming the key, writing nothing.

use std::path::PathBuf;
use std::process::Command;

fn plugflow() -> Command {
    Command::new(env!("CARGO_BIN_EXE_plugflow"))
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("plugflow-3d-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

#[test]
fn a_short_round_pipe_run_writes_its_folder() {
    // 3000 spheres close-packed at the bottom of a 0.1 m round pipe, gas at 2.9 m/s,
    // 2 ms: the gas pushes the bed up (G above the bed's weight), every row written.
    let out = scratch("round");
    let status = plugflow()
        .args(["run", "--quiet", "--out"])
        .arg(&out)
        .args([
            "--set",
            "pipe.shape=round",
            "--set",
            "pipe.height=0.1",
            "--set",
            "grid.ny=5",
            "--set",
            "particles.count=3000",
            "--set",
            "time.duration=0.002",
            "--set",
            "output.every=0.0005",
            "--set",
            "output.vtk_every=0.001",
        ])
        .status()
        .unwrap();
    assert!(status.success());
    for file in [
        "case.toml",
        "timeseries.csv",
        "summary.json",
        "particles.pvd",
        "gas.pvd",
    ] {
        assert!(out.join(file).exists(), "{file}");
    }
    let frames = std::fs::read_dir(out.join("vtk")).unwrap().count();
    assert_eq!(frames, 6, "the start and two frames, spheres and gas");
    let series = std::fs::read_to_string(out.join("timeseries.csv")).unwrap();
    assert_eq!(
        series.lines().count(),
        1 + 4,
        "a header and one row every 0.5 ms"
    );
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["shape"], "round");
    assert_eq!(summary["particles"], 3000);
    assert_eq!(summary["steps"], 200);
    let g = summary["mean_pressure_gradient"].as_f64().unwrap();
    let weight = summary["weight_gradient"].as_f64().unwrap();
    // The weight gradient is the buoyant N m g (1 - rho_g/rho_p) / V of the round
    // pipe, by hand: 3000 spheres of 900 kg/m^3 and 3 mm in pi 0.03^2 0.1 m^3.
    let by_hand = 3000.0 * 900.0 * std::f64::consts::PI * 0.003f64.powi(3) / 6.0
        * 9.81
        * (1.0 - 1.205 / 900.0)
        / (std::f64::consts::PI * 0.03 * 0.03 * 0.1);
    assert!(
        (weight / by_hand - 1.0).abs() < 1e-12,
        "{weight} against {by_hand}"
    );
    assert!(
        g > weight,
        "the gas pushes the bed through: G = {g}, weight {weight}"
    );
    // The bed rises: the last row's mean axial velocity of the spheres.
    let last = series
        .lines()
        .last()
        .unwrap()
        .split(',')
        .collect::<Vec<_>>();
    let header = series
        .lines()
        .next()
        .unwrap()
        .split(',')
        .collect::<Vec<_>>();
    let column = header
        .iter()
        .position(|&c| c == "mean_particle_vy")
        .unwrap();
    assert!(last[column].parse::<f64>().unwrap() > 0.0, "{last:?}");
    assert_eq!(
        summary["gas_weight_gradient"].as_f64().unwrap(),
        1.205 * 9.81
    );
    // Every output's solids profile, for the space-time diagram: bins of about one
    // diameter over the 0.1 m pipe, each a solids fraction.
    let profiles = std::fs::read_to_string(out.join("solids_profile.csv")).unwrap();
    assert_eq!(profiles.lines().count(), 1 + 4);
    let bins = profiles.lines().next().unwrap().split(',').count() - 1;
    assert!((30..=34).contains(&bins), "{bins} bins");
    for line in profiles.lines().skip(1) {
        let values: Vec<f64> = line.split(',').map(|v| v.parse().unwrap()).collect();
        assert_eq!(values.len(), 1 + bins);
        assert!(
            values[1..].iter().all(|&f| (0.0..0.75).contains(&f)),
            "{line}"
        );
    }
    // The pictures, drawn at the end and again by `plot` from the run's own files.
    let pictures = [
        "snapshots.png",
        "cross_sections.png",
        "spacetime.png",
        "pressure_gradient.png",
    ];
    for picture in pictures {
        assert!(out.join(picture).exists(), "{picture}");
        std::fs::remove_file(out.join(picture)).unwrap();
    }
    let plot = plugflow().arg("plot").arg(&out).output().unwrap();
    assert!(
        plot.status.success(),
        "{}",
        String::from_utf8_lossy(&plot.stderr)
    );
    for picture in pictures {
        assert!(out.join(picture).exists(), "plot: {picture}");
    }
    // The run ends with a checkpoint: resume finds nothing left to run and writes the
    // same summary again.
    let before = std::fs::read_to_string(out.join("timeseries.csv")).unwrap();
    let result = plugflow().arg("resume").arg(&out).output().unwrap();
    let stderr = String::from_utf8_lossy(&result.stderr);
    assert!(result.status.success(), "resume: {stderr}");
    let after = std::fs::read_to_string(out.join("timeseries.csv")).unwrap();
    assert_eq!(before, after, "a finished run's series is kept as it is");
    let again: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(again["steps"], 200);
    assert_eq!(
        again["mean_pressure_gradient"],
        summary["mean_pressure_gradient"]
    );
    std::fs::remove_dir_all(&out).unwrap();
}

#[test]
fn a_3d_run_without_paraview_frames_still_draws_its_space_time_diagram() {
    // output.vtk_every = 0: no frames (as in the slice), the profiles and G(t) drawn.
    let out = scratch("no-frames");
    let status = plugflow()
        .args(["run", "--quiet", "--out"])
        .arg(&out)
        .args(["--set", "pipe.shape=square", "--set", "pipe.height=0.1"])
        .args(["--set", "grid.ny=5", "--set", "particles.count=2000"])
        .args([
            "--set",
            "time.duration=0.001",
            "--set",
            "output.every=0.0005",
        ])
        .args(["--set", "output.vtk_every=0"])
        .status()
        .unwrap();
    assert!(status.success());
    assert!(!out.join("vtk").exists() && !out.join("particles.pvd").exists());
    for file in [
        "spacetime.png",
        "pressure_gradient.png",
        "solids_profile.csv",
    ] {
        assert!(out.join(file).exists(), "{file}");
    }
    assert!(!out.join("snapshots.png").exists());
    std::fs::remove_dir_all(&out).unwrap();
}

fn assert_refused(name: &str, sets: &[&str], key: &str) {
    let out = scratch(name);
    let mut command = plugflow();
    command.args(["run", "--quiet", "--out"]).arg(&out);
    for set in sets {
        command.args(["--set", set]);
    }
    let result = command.output().unwrap();
    let stderr = String::from_utf8_lossy(&result.stderr);
    assert_eq!(result.status.code(), Some(2), "{sets:?}: {stderr}");
    assert!(stderr.contains(key), "{sets:?} should name {key}: {stderr}");
    assert!(!out.exists(), "{sets:?} wrote {}", out.display());
}

#[test]
fn what_the_3d_path_cannot_run_yet_is_refused() {
    assert_refused(
        "flight",
        &["pipe.shape=round", "collisions.flight=ballistic"],
        "flight",
    );
    assert_refused(
        "sliding-wall",
        &["pipe.shape=round", "pipe.wall_velocity=0.1"],
        "wall_velocity",
    );
    assert_refused(
        "poured-too-many",
        &[
            "pipe.shape=round",
            "particles.initial=poured",
            "particles.count=60000",
        ],
        "count",
    );
    // A random start holds at most a solids fraction of 0.3 of the pipe: 60 000
    // spheres of 3 mm in the 0.06 m x 0.9 m round pipe.
    assert_refused(
        "random-too-many",
        &[
            "pipe.shape=round",
            "particles.initial=random",
            "particles.count=60000",
        ],
        "count",
    );
    // Walls slide for the spheres alone; a closed pipe has no gas.
    assert_refused(
        "sliding-wall",
        &["pipe.shape=round", "pipe.wall_velocity=0.1"],
        "wall_velocity",
    );
    assert_refused(
        "closed-gas",
        &["pipe.shape=round", "pipe.axial=closed"],
        "axial",
    );
    assert_refused(
        "too-many",
        &["pipe.shape=square", "particles.count=900000"],
        "count",
    );
    assert_refused("nz-cells", &["pipe.shape=round", "grid.nz=40"], "nz");
    assert_refused("slice-nz", &["grid.nz=6"], "nz");
    assert_refused("shape", &["pipe.shape=oval"], "shape");
}

#[test]
fn a_sweep_runs_3d_cases_and_tabulates_them() {
    // Two short round-pipe runs at two gas velocities, one per core: sweep.csv has
    // both, each with its own summary's pressure gradient, the faster gas the larger.
    let out = scratch("sweep");
    let result = plugflow()
        .args(["sweep", "--quiet", "--out"])
        .arg(&out)
        .args(["--set", "pipe.shape=round", "--set", "pipe.height=0.1"])
        .args(["--set", "grid.ny=5", "--set", "particles.count=3000"])
        .args([
            "--set",
            "time.duration=0.001",
            "--set",
            "output.every=0.0005",
        ])
        .args(["--set", "output.vtk_every=0"])
        .args(["--vary", "gas.superficial_velocity=2.1,2.9"])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&result.stderr);
    assert!(result.status.success(), "{stderr}");
    let table = std::fs::read_to_string(out.join("sweep.csv")).unwrap();
    let mut rows = csv_rows(&table);
    assert_eq!(rows.len(), 2, "{table}");
    let g: Vec<f64> = rows
        .iter_mut()
        .map(|row| row["pressure_gradient"].parse().unwrap())
        .collect();
    for (row, g) in rows.iter().zip(&g) {
        let folder = out.join(&row["run"]);
        let summary: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(folder.join("summary.json")).unwrap())
                .unwrap();
        assert_eq!(summary["shape"], "round");
        assert_eq!(summary["pressure_gradient"].as_f64().unwrap(), *g);
    }
    assert!(g[1] > g[0], "{g:?}");
    std::fs::remove_dir_all(&out).unwrap();
}

/// The rows of a CSV table as maps from its header.
fn csv_rows(table: &str) -> Vec<std::collections::HashMap<String, String>> {
    let mut lines = table.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    lines
        .map(|line| {
            header
                .iter()
                .zip(line.split(','))
                .map(|(k, v)| (k.to_string(), v.to_string()))
                .collect()
        })
        .collect()
}

#[test]
fn a_3d_case_runs_with_the_event_driven_scheme() {
    // The short round-pipe bed of the first test, 1 ms, with each scheme: the gas's
    // pressure gradient is the bed's to a few per cent either way, and the schemes do
    // differ (every collision in time order against one a sphere a sub-step).
    let run = |scheme: &str| {
        let out = scratch(&format!("scheme-{scheme}"));
        let result = plugflow()
            .args(["run", "--quiet", "--out"])
            .arg(&out)
            .args(["--set", "pipe.shape=round", "--set", "pipe.height=0.1"])
            .args(["--set", "grid.ny=5", "--set", "particles.count=3000"])
            .args([
                "--set",
                "time.duration=0.001",
                "--set",
                "output.every=0.0005",
            ])
            .args(["--set", "output.vtk_every=0"])
            .args(["--set", &format!("collisions.scheme={scheme}")])
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&result.stderr);
        assert!(result.status.success(), "{scheme}: {stderr}");
        let case = std::fs::read_to_string(out.join("case.toml")).unwrap();
        assert!(case.contains(&format!("scheme = \"{scheme}\"")), "{case}");
        let summary: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap())
                .unwrap();
        std::fs::remove_dir_all(&out).unwrap();
        assert_eq!(summary["steps"], 100);
        summary["mean_pressure_gradient"].as_f64().unwrap()
    };
    let (simplified, event_driven) = (run("simplified"), run("event-driven"));
    eprintln!("G: simplified {simplified}, event-driven {event_driven}");
    assert!((event_driven / simplified - 1.0).abs() < 0.05);
    assert!(event_driven != simplified);
}

#[test]
fn a_horizontal_run_measures_its_slug_as_lethe_does() {
    // A close packing from y = 0 fills the horizontal pipe's section over a few
    // centimetres: a slug, measured at each output (slugs.csv) and over the window.
    let out = scratch("slug");
    let status = plugflow()
        .args(["run", "--quiet", "--out"])
        .arg(&out)
        .args(["--set", "pipe.shape=round", "--set", "pipe.height=0.2"])
        .args(["--set", "pipe.inclination=90", "--set", "grid.ny=10"])
        .args(["--set", "particles.count=6000"])
        .args([
            "--set",
            "time.duration=0.002",
            "--set",
            "output.every=0.00025",
        ])
        .args(["--set", "output.vtk_every=0"])
        .status()
        .unwrap();
    assert!(status.success());
    let rows = csv_rows(&std::fs::read_to_string(out.join("slugs.csv")).unwrap());
    assert_eq!(rows.len(), 8, "one row per output");
    for picture in ["slug_velocities.png", "slug_mass_flow.png"] {
        assert!(out.join(picture).exists(), "{picture}");
    }
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let slug = &summary["slug"];
    let length = slug["slug_length"].as_f64().unwrap();
    // 6000 spheres of 3 mm at a solids fraction near 0.6 fill the 6 cm section over
    // some 5 cm; Lethe's measure takes two slices off each end.
    assert!((0.03..0.06).contains(&length), "slug length {length}");
    // The mass flow is the spheres' axial momentum over H, as in timeseries.csv.
    let series = csv_rows(&std::fs::read_to_string(out.join("timeseries.csv")).unwrap());
    let window = slug["window"].as_array().unwrap();
    let (t0, t1) = (window[0].as_f64().unwrap(), window[1].as_f64().unwrap());
    let kept: Vec<f64> = (series.iter())
        .filter(|r| (t0..=t1).contains(&r["time"].parse::<f64>().unwrap()))
        .map(|r| r["mean_particle_vy"].parse().unwrap())
        .collect();
    let mass = 900.0 * std::f64::consts::PI * 0.003f64.powi(3) / 6.0;
    let flow = 6000.0 * mass * kept.iter().sum::<f64>() / kept.len() as f64 / 0.2;
    let measured = slug["solids_mass_flow"].as_f64().unwrap();
    assert!(
        (measured - flow).abs() <= 1e-9 * flow.abs().max(1e-12),
        "{measured} against {flow}"
    );
    // The void-weighted gas velocity <eps v>/<eps> that Lethe holds: U_g over the
    // mean voidage, 1 - N V_p / V.
    let solids = 6000.0 * std::f64::consts::PI * 0.003f64.powi(3)
        / 6.0
        / (0.25 * std::f64::consts::PI * 0.06 * 0.06 * 0.2);
    let interstitial = summary["gas_interstitial_velocity"].as_f64().unwrap();
    let expected = summary["superficial_gas_velocity"].as_f64().unwrap() / (1.0 - solids);
    assert!(
        (interstitial - expected).abs() < 1e-12 * expected,
        "{interstitial}"
    );
    std::fs::remove_dir_all(&out).unwrap();
}

#[test]
fn a_run_whose_spheres_outrun_its_step_says_so_once() {
    // Spheres falling through still gas (no drive) in a periodic pipe: the step passes
    // the check of a fall over the pipe (sqrt(2 g H) = 1.98 m/s, step <= 1.5e-4 s), but
    // the spheres reach 4 m/s, 0.2 d_p a step, no sooner than a free fall would (0.41 s).
    let out = scratch("fast");
    let run = plugflow()
        .args(["run", "--quiet", "--out"])
        .arg(&out)
        .args(["--set", "pipe.shape=round", "--set", "pipe.height=0.2"])
        .args(["--set", "grid.ny=10", "--set", "particles.count=200"])
        .args([
            "--set",
            "gas.drive=pressure-gradient",
            "--set",
            "gas.pressure_gradient=0",
        ])
        .args(["--set", "time.step=1.5e-4", "--set", "time.duration=0.6"])
        .args(["--set", "output.vtk_every=0"])
        .output()
        .unwrap();
    assert!(run.status.success());
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert_eq!(stderr.matches("warning: at t = ").count(), 1, "{stderr}");
    let t: f64 = (stderr.split("at t = ").nth(1).unwrap().split(' ').next())
        .unwrap()
        .parse()
        .unwrap();
    let free_fall = 0.2 * 0.003 / 1.5e-4 / 9.81;
    assert!((free_fall..0.6).contains(&t), "warned at {t} s");
    assert!(stderr.contains("time.step = 0.00015"), "{stderr}");
    std::fs::remove_dir_all(&out).unwrap();
}
