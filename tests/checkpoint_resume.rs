//! Checkpoint and resume continue a run bit-identically (issue "What users look at
//! and rely on": checkpoints).
//!
//! The hard-sphere collisions and the SIMPLER iteration are chaotic in their inputs:
//! one flipped bit in a position, a last-collision time, the gas's extrapolation
//! history or the drive's G grows to a visible difference within a few hundred
//! steps. So a resumed run that matches an uninterrupted one bit for bit after
//! thousands of steps carries the whole state.

use plugflow::case::Case;
use plugflow::output::{binary, checkpoint};
use plugflow::run::{self, RunOptions, RunState};
use plugflow::simulation::Simulation;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("plugflow-ckpt-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

/// A short coupled plug-conveying case: 300 particles, 0.04 s (4000 steps).
fn small_case() -> Case {
    let set: Vec<String> = [
        "particles.count=300",
        "time.duration=0.04",
        "output.every=0.002",
        "output.vtk_every=0.01",
        "output.checkpoint_every=0.007",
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

/// The state in the newest checkpoint of a run folder, wall time cleared.
fn final_state(dir: &Path) -> RunState {
    let case_path = dir.join("case.toml");
    let case = Case::load(Some(&case_path), &[]).unwrap();
    let newest = checkpoint::list(dir).unwrap()[0].clone();
    let c = checkpoint::read(&newest, &case.to_toml(), &case_path).unwrap();
    let mut state: RunState = binary::from_bytes(&c.payload).unwrap();
    state.wall_time = 0.0;
    state
}

/// Every file of a run folder but the checkpoints and summary.json, by relative path.
fn output_files(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    let mut files = BTreeMap::new();
    let mut folders = vec![dir.to_path_buf()];
    while let Some(folder) = folders.pop() {
        for entry in std::fs::read_dir(&folder).unwrap() {
            let path = entry.unwrap().path();
            let relative = path.strip_prefix(dir).unwrap().to_path_buf();
            if path.is_dir() {
                if relative != Path::new("checkpoints") {
                    folders.push(path);
                }
            } else if relative != Path::new("summary.json") {
                files.insert(relative, std::fs::read(&path).unwrap());
            }
        }
    }
    files
}

fn summary_without_timing(dir: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(dir.join("summary.json")).unwrap();
    let mut summary: serde_json::Value = serde_json::from_str(&text).unwrap();
    let map = summary.as_object_mut().unwrap();
    map.remove("wall_time").unwrap();
    map.remove("particle_steps_per_second").unwrap();
    summary
}

#[test]
fn stopped_and_resumed_run_writes_the_same_outputs_as_a_straight_run() {
    let case = small_case();
    let straight = scratch("straight");
    run::run(&case, &options(&straight)).unwrap();

    // Stop between two outputs and off the checkpoint interval, so that the
    // simulation's tallies since the last row and the run's tallies carry over.
    let resumed = scratch("resumed");
    let stop = 2000 + 37;
    run::run_until(&case, &options(&resumed), stop).unwrap();
    assert!(!resumed.join("summary.json").exists());
    assert_eq!(final_state(&resumed).simulation.steps, stop);
    run::resume(&resumed, false).unwrap();

    let (a, b) = (final_state(&straight), final_state(&resumed));
    assert_eq!(a.simulation.steps, 4000);
    // Bit for bit: the binary encoding writes each f64 as its 8 bytes.
    same_bits(
        &a.simulation.particles,
        &b.simulation.particles,
        "final particles",
    );
    same_bits(&a.simulation.gas, &b.simulation.gas, "final gas");
    same_bits(&a, &b, "whole run state (analysis, recorder, tallies)");

    let (fa, fb) = (output_files(&straight), output_files(&resumed));
    assert_eq!(
        fa.keys().collect::<Vec<_>>(),
        fb.keys().collect::<Vec<_>>(),
        "same files"
    );
    for (name, bytes) in &fa {
        assert!(bytes == &fb[name], "{} differs", name.display());
    }
    assert!(fa.contains_key(Path::new("timeseries.csv")));
    assert_eq!(
        summary_without_timing(&straight),
        summary_without_timing(&resumed)
    );
    let _ = std::fs::remove_dir_all(&straight);
    let _ = std::fs::remove_dir_all(&resumed);
}

/// The library API alone: a simulation restored from another's state steps exactly
/// as the original, for both collision schemes and both flights, and in the middle of
/// a gas step with particle sub-steps.
#[test]
fn restored_simulation_steps_bit_identically() {
    for scheme in [
        [
            "collisions.scheme=simplified",
            "collisions.flight=kick-drift",
        ],
        [
            "collisions.scheme=event-driven",
            "collisions.flight=ballistic",
        ],
        // Restored 7 particle steps into a gas step of 10: the held forces carry over.
        ["collisions.scheme=simplified", "time.particle_substeps=10"],
    ] {
        let mut set: Vec<String> = scheme.iter().map(|s| s.to_string()).collect();
        set.push("particles.count=300".into());
        let case = Case::from_toml_with_overrides("", &set).unwrap();
        let setup = plugflow::case::build::setup(&case);
        let (mut original, mut copy) = restored_and_stepped(&setup, 297, |_| ());
        let what = format!("{scheme:?}");
        same_bits(&original.state(), &copy.state(), &what);
        same_bits(&original.sample(), &copy.sample(), &what);
    }
}

/// The contact solve (`collisions.resting_contacts = "contact-solve"`) warm-starts
/// from the last step's impulses, so they are part of the state: a packed bed of 300
/// particles alone in a closed box, restored after 1500 steps, steps bit-identically.
#[test]
fn restored_simulation_with_the_contact_solve_steps_bit_identically() {
    for inclination in ["0", "30"] {
        restored_contact_solve_steps_bit_identically(inclination);
    }
}

/// The bed of [`restored_simulation_with_the_contact_solve_steps_bit_identically`] in a
/// pipe inclined by `inclination` degrees (leaning on its lower wall, its islands
/// asleep with wall impulses scaled to its forcing).
fn restored_contact_solve_steps_bit_identically(inclination: &str) {
    let set: Vec<String> = [
        "collisions.resting_contacts=contact-solve",
        "particles.count=300",
        "pipe.axial=closed",
        "pipe.height=0.1",
        "grid.ny=15",
        "gas.coupling=none",
    ]
    .iter()
    .map(|s| s.to_string())
    .chain([format!("pipe.inclination={inclination}")])
    .collect();
    let case = Case::from_toml_with_overrides("", &set).unwrap();
    let setup = plugflow::case::build::setup(&case);
    let (original, copy) = restored_and_stepped(&setup, 1500, |state| {
        // Its impulses are in the warm start, or kept by its sleeping islands.
        let warm = (state.contact_impulses.as_ref()).is_some_and(|j| !j.is_empty());
        let asleep = (state.sleep.as_ref()).is_some_and(|s| s.sleepers() > 0);
        assert!(warm || asleep, "{inclination} degrees: a bed in contact");
    });
    same_bits(&original.state(), &copy.state(), "contact solve");
}

/// An inclined pipe with friction, gas and particles coupled: the state (spins, the
/// gas across and along) restored after 1000 steps steps bit-identically.
#[test]
fn restored_inclined_frictional_coupled_simulation_steps_bit_identically() {
    let set: Vec<String> = [
        "pipe.inclination=45",
        "particles.friction=0.3",
        "particles.wall_friction=0.3",
        "particles.count=600",
        "pipe.height=0.2",
        "grid.ny=10",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    let case = Case::from_toml_with_overrides("", &set).unwrap();
    let setup = plugflow::case::build::setup(&case);
    let (original, copy) = restored_and_stepped(&setup, 1000, |_| ());
    let spin = original
        .particles()
        .unwrap()
        .omega
        .iter()
        .any(|&w| w != 0.0);
    assert!(spin, "friction spins the particles");
    same_bits(
        &original.state(),
        &copy.state(),
        "inclined, frictional, coupled",
    );
}

/// A simulation of `setup` stepped `before` steps, its state (first shown to `check`)
/// restored into a fresh one, then both stepped 300 steps more: `(original, copy)`.
fn restored_and_stepped(
    setup: &plugflow::simulation::SimulationSetup,
    before: usize,
    check: impl Fn(&plugflow::simulation::SimulationState),
) -> (Simulation, Simulation) {
    let mut original = Simulation::new(setup).unwrap();
    for _ in 0..before {
        original.step().unwrap();
    }
    let state = original.state();
    check(&state);
    let mut copy = Simulation::new(setup).unwrap();
    copy.restore(state).unwrap();
    for _ in 0..300 {
        original.step().unwrap();
        copy.step().unwrap();
    }
    (original, copy)
}

#[test]
fn state_of_another_set_up_is_refused() {
    let case =
        |n: &str| Case::from_toml_with_overrides("", &[format!("particles.count={n}")]).unwrap();
    let small = Simulation::new(&plugflow::case::build::setup(&case("200"))).unwrap();
    let mut large = Simulation::new(&plugflow::case::build::setup(&case("300"))).unwrap();
    let e = large.restore(small.state()).unwrap_err();
    assert!(e.is_bad_input());
    assert!(e.to_string().contains("300 particles"), "{e}");
}

/// Asserts that two values have the same bytes in the checkpoint encoding, which
/// writes every f64 as its 8 IEEE bytes (so NaN equals NaN, and 0.0 differs from -0.0).
fn same_bits<T: serde::Serialize>(a: &T, b: &T, what: &str) {
    let (a, b) = (binary::to_bytes(a).unwrap(), binary::to_bytes(b).unwrap());
    let first = a.iter().zip(&b).position(|(x, y)| x != y);
    assert!(
        a.len() == b.len() && first.is_none(),
        "{what}: {} and {} bytes, first difference at byte {first:?}",
        a.len(),
        b.len()
    );
}

/// A new run over an old one (`--overwrite`) removes the old run's checkpoints, so
/// `resume` cannot pick up a later state of the run it replaced.
#[test]
fn overwriting_run_leaves_none_of_the_old_checkpoints() {
    let case = small_case();
    let dir = scratch("overwrite");
    run::run_until(&case, &options(&dir), 2500).unwrap();
    let replacing = RunOptions {
        overwrite: true,
        ..options(&dir)
    };
    run::run_until(&case, &replacing, 800).unwrap();
    assert_eq!(final_state(&dir).simulation.steps, 800);
    for path in checkpoint::list(&dir).unwrap() {
        let name = path.file_name().unwrap().to_string_lossy().to_string();
        let step: u64 = name[5..17].parse().unwrap();
        assert!(step <= 800, "old checkpoint {name} left");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
