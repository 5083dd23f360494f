//! A 3-D run stopped at a checkpoint and resumed ends with the same files, bit for
//! bit, as a run never stopped (issue 16, "what to build": checkpoints in 3-D).
//!
//! The dense bed's collisions and the gas's iteration are chaotic in their inputs:
//! a resumed run that matches after hundreds of steps carries the whole state.

use plugflow::case::Case;
use plugflow::run::{self, RunOptions};
use std::path::{Path, PathBuf};
use std::process::Command;

mod folder_support;
use folder_support::TIMING;

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("plugflow-ckpt3-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

/// 3000 spheres close-packed in a 0.1 m round pipe, gas at 2.9 m/s, 4 ms (400
/// steps), a gas step of three particle steps.
fn small_case() -> Case {
    let set: Vec<String> = [
        "pipe.shape=round",
        "pipe.height=0.1",
        "grid.ny=5",
        "particles.count=3000",
        "time.duration=0.004",
        "time.particle_substeps=3",
        "output.every=0.0005",
        "output.vtk_every=0.001",
        "output.checkpoint_every=0.0013",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    Case::from_toml_with_overrides("", &set).unwrap()
}

fn options(dir: &Path) -> RunOptions {
    RunOptions {
        dir: dir.to_path_buf(),
        overwrite: false,
        progress: false,
        threads: 1,
    }
}

/// [`folder_support::assert_same_files`] without the summary's timing figures.
fn assert_same_files(straight: &Path, resumed: &Path) -> usize {
    folder_support::assert_same_files(straight, resumed, &TIMING, "after the resume")
}

#[test]
fn a_3d_run_resumed_from_its_checkpoint_writes_the_same_files() {
    let case = small_case();
    let straight = scratch("straight");
    run::run3d(&case, &options(&straight)).unwrap();
    // Stopped at step 170: inside an output interval (every 50 steps) and between
    // two gas steps (every 3).
    let stopped = scratch("stopped");
    run::run3d_until(&case, &options(&stopped), 170).unwrap();
    let checkpoints = std::fs::read_dir(stopped.join("checkpoints"))
        .unwrap()
        .count();
    assert_eq!(checkpoints, 2, "the newest two: steps 130 and 170");
    let summary = run::resume3d(&stopped, false, 1).unwrap();
    assert_eq!(summary.figures.steps, 400);
    let compared = assert_same_files(&straight, &stopped);
    assert!(compared > 10, "{compared} files compared");
}

#[test]
fn plugflow_resume_and_analyze_take_a_3d_run_folder() {
    let case = small_case();
    let dir = scratch("cli");
    run::run3d_until(&case, &options(&dir), 250).unwrap();
    let plugflow = || Command::new(env!("CARGO_BIN_EXE_plugflow"));
    let status = plugflow()
        .args(["resume", "--quiet"])
        .arg(&dir)
        .status()
        .unwrap();
    assert!(status.success());
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["steps"], 400);
    assert_eq!(summary["shape"], "round");
    // analyze reads the analysis from the newest checkpoint (the end's): over the
    // summary's own window it gives the summary's figures.
    let window = summary["analysis_window"].as_array().unwrap().clone();
    let (t0, t1) = (window[0].as_f64().unwrap(), window[1].as_f64().unwrap());
    let out = plugflow()
        .args(["analyze"])
        .arg(&dir)
        .args(["--window", &t0.to_string(), &t1.to_string()])
        .output()
        .unwrap();
    assert!(out.status.success(), "{out:?}");
    let stats: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for figure in [
        "plug_velocity",
        "plug_length",
        "plug_voidage",
        "mean_voidage",
    ] {
        assert!(summary[figure].is_f64(), "{figure}: {}", summary[figure]);
        assert_eq!(stats[figure], summary[figure], "{figure}");
    }
    // Another threshold is refused for a 3-D run, naming it.
    let out = plugflow()
        .args(["analyze"])
        .arg(&dir)
        .args(["--threshold", "0.4"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2), "{out:?}");
    let text = String::from_utf8_lossy(&out.stderr);
    assert!(text.contains("--threshold 0.4"), "{text}");
}

/// 200 spheres of 3 mm poured into a layer `x <= 0.01 m` of a horizontal 3 cm pipe
/// (`particles.pour_region`, the contact solve with friction and rolling resistance),
/// then 60 coupled steps.
fn poured_case() -> Case {
    let text = "[pipe]\nshape = \"round\"\nwidth = 0.03\nheight = 0.03\ninclination = 90\n\
         [grid]\nnx = 5\nny = 3\n\
         [particles]\ncount = 200\ndiameter = 0.003\ninitial = \"poured\"\n\
         friction = 0.3\nwall_friction = 0.4\nrolling_resistance = 0.2\n\
         [[particles.pour_region]]\nplanes = [{ point = [0.01, 0.0, 0.0], normal = [1.0, 0.0, 0.0] }]\n\
         [collisions]\nresting_contacts = \"contact-solve\"\nsleep = true\n\
         [time]\nstep = 0.0001\nduration = 0.006\n\
         [output]\nevery = 0.001\nvtk_every = 0.002\ncheckpoint_every = 0.0025\n";
    Case::from_toml_with_overrides(text, &[]).expect("a valid case")
}

#[test]
fn a_poured_3d_run_resumed_from_its_checkpoint_writes_the_same_files() {
    // The restored run takes its spheres from the checkpoint alone: the set-up it
    // rebuilds leaves out the start (`build::simulation_setup3`), which for a poured
    // start is the dearest part of a short run.
    let case = poured_case();
    let straight = scratch("poured-straight");
    run::run3d(&case, &options(&straight)).unwrap();
    let stopped = scratch("poured-stopped");
    run::run3d_until(&case, &options(&stopped), 35).unwrap();
    let summary = run::resume3d(&stopped, false, 1).unwrap();
    assert_eq!(summary.figures.steps, 60);
    assert_same_files(&straight, &stopped);
}

#[test]
fn a_3d_run_of_the_spheres_alone_resumed_from_its_checkpoint_writes_the_same_files() {
    // 300 spheres at random falling onto the floor of a closed 3 cm column, gas off
    // (no gas state in the checkpoint to carry; the floor's load in the series).
    let text = "[pipe]\nshape = \"round\"\nwidth = 0.03\nheight = 0.05\naxial = \"closed\"\n\
         [grid]\nnx = 3\nny = 3\n\
         [gas]\ncoupling = \"none\"\n\
         [particles]\ncount = 300\ninitial = \"random\"\nfriction = 0.3\nwall_friction = 0.3\n\
         [time]\nstep = 0.0001\nduration = 0.03\n\
         [output]\nevery = 0.002\nvtk_every = 0.01\ncheckpoint_every = 0.007\n";
    let case = Case::from_toml_with_overrides(text, &[]).expect("a valid case");
    let straight = scratch("alone-straight");
    run::run3d(&case, &options(&straight)).unwrap();
    let stopped = scratch("alone-stopped");
    run::run3d_until(&case, &options(&stopped), 155).unwrap();
    let summary = run::resume3d(&stopped, false, 1).unwrap();
    assert_eq!(summary.figures.steps, 300);
    let compared = assert_same_files(&straight, &stopped);
    assert!(compared > 5, "{compared} files compared");
    let series = std::fs::read_to_string(straight.join("timeseries.csv")).unwrap();
    let last = series.lines().last().unwrap();
    let floor: f64 = last.rsplit(',').next().unwrap().parse().unwrap();
    assert!(floor > 0.0, "the spheres have landed on the floor: {last}");
}
