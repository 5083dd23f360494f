//! Golden files: runs made before friction and rotation were added (plugflow at commit
//! b25ff88), which the frictionless model must still give bit for bit: the paper's
//! case (0.05 s, every default), a closed box of 300 particles settling under the
//! contact solve (0.1 s, islands not sleeping, which that build did not have) and the
//! same box under the event-driven scheme (0.1 s). Made with
//! `plugflow run --set time.duration=0.05 --set output.vtk_every=0` and, for the
//! boxes, `--set gas.coupling=none --set pipe.axial=closed --set pipe.height=0.1
//! --set grid.ny=10 --set particles.count=300 --set particles.initial=random
//! --set time.duration=0.1 --set output.vtk_every=0` with
//! `collisions.resting_contacts=contact-solve` or `collisions.scheme=event-driven`.
//!
//! Tolerance: none. Every column those files have (later columns are new) and every
//! figure of their `summary.json` but the wall time must be equal as written. Replace
//! a golden file only with a change of the model, and say which in its commit.

use plugflow::case::Case;
use std::path::{Path, PathBuf};

fn golden(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/golden")
        .join(name)
}

/// Runs the golden case `name` (its `case.toml`, with `overrides`) into a scratch folder.
fn run_again(name: &str, overrides: &[&str]) -> PathBuf {
    let text = std::fs::read_to_string(golden(name).join("case.toml")).unwrap();
    let overrides: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    let case = Case::from_toml_with_overrides(&text, &overrides).unwrap();
    let dir = std::env::temp_dir().join(format!("plugflow-golden-{name}-{}", std::process::id()));
    let options = plugflow::run::RunOptions {
        dir: dir.clone(),
        overwrite: true,
        progress: false,
        threads: 1,
    };
    plugflow::run::run(&case, &options).unwrap();
    dir
}

/// Every line of `old` is the start of the same line of `new`, field by field.
fn assert_columns_kept(old: &Path, new: &Path) {
    let (old_text, new_text) = (
        std::fs::read_to_string(old).unwrap(),
        std::fs::read_to_string(new).unwrap(),
    );
    let (old_lines, new_lines): (Vec<&str>, Vec<&str>) =
        (old_text.lines().collect(), new_text.lines().collect());
    assert_eq!(old_lines.len(), new_lines.len(), "{}", new.display());
    for (k, (a, b)) in old_lines.iter().zip(&new_lines).enumerate() {
        let (a, b): (Vec<&str>, Vec<&str>) = (a.split(',').collect(), b.split(',').collect());
        assert_eq!(a[..], b[..a.len()], "{} line {}", new.display(), k + 1);
    }
}

/// Every figure of the old `summary.json` (but timings) is in the new one, equal.
fn assert_figures_kept(old: &Path, new: &Path) {
    let read = |p: &Path| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
    };
    let (old, new) = (read(old), read(new));
    for (key, value) in old.as_object().unwrap() {
        if key == "wall_time" || key == "particle_steps_per_second" {
            continue;
        }
        assert_eq!(&new[key], value, "summary.json {key}");
    }
}

fn check(name: &str, overrides: &[&str]) {
    let dir = run_again(name, overrides);
    for file in ["timeseries.csv", "particles.csv"] {
        assert_columns_kept(&golden(name).join(file), &dir.join(file));
    }
    // The new columns follow the old ones.
    let header = |f: &str| {
        let text = std::fs::read_to_string(dir.join(f)).unwrap();
        text.lines().next().unwrap().to_string()
    };
    assert!(header("particles.csv").ends_with(",omega"));
    assert!(header("timeseries.csv").ends_with(
        ",rotational_kinetic_energy,wall_axial_force,floor_force,mean_pressure_gradient"
    ));
    assert_figures_kept(
        &golden(name).join("summary.json"),
        &dir.join("summary.json"),
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn the_papers_case_is_what_it_was_before_friction() {
    check("paper-k1", &[]);
}

#[test]
fn the_contact_solve_without_friction_is_what_it_was() {
    check("box-cs", &["collisions.sleep=false"]);
}

#[test]
fn the_event_driven_scheme_without_friction_is_what_it_was() {
    check("box-ed", &[]);
}
