//! Bad input is refused before any work: exit status 2, a message naming the key, and
//! nothing written to the run folder (issue: foundation, "what it must show" 5).

use std::path::PathBuf;
use std::process::Command;

fn plugflow() -> Command {
    Command::new(env!("CARGO_BIN_EXE_plugflow"))
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("plugflow-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

/// Runs `plugflow run` with `args` into a fresh folder; asserts status 2, the key in
/// the message, no panic, and that the folder was not created.
fn assert_refused(name: &str, args: &[&str], key: &str) {
    let out = scratch(name);
    let result = plugflow()
        .arg("run")
        .args(args)
        .arg("--out")
        .arg(&out)
        .arg("--quiet")
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&result.stderr);
    assert_eq!(
        result.status.code(),
        Some(2),
        "{args:?}: status {:?}, stderr {stderr}",
        result.status
    );
    assert!(
        stderr.contains(key),
        "{args:?}: message should name {key:?}: {stderr}"
    );
    assert!(
        !stderr.contains("panicked") && !stderr.contains("RUST_BACKTRACE"),
        "{stderr}"
    );
    assert!(
        !out.exists(),
        "{args:?}: the run folder must not be written"
    );
}

#[test]
fn every_kind_of_bad_input_exits_2_naming_the_key() {
    let cases: &[(&[&str], &str)] = &[
        (&["--set", "gas.densty=1"], "densty"),
        (&["--set", "gas.density=air"], "gas.density"),
        (&["--set", "gas.viscosity=0"], "viscosity"),
        (&["--set", "gas.density=nan"], "density"),
        (&["--set", "pipe.width=-0.06"], "width"),
        (&["--set", "particles.diameter=inf"], "diameter"),
        (&["--set", "particles.density=0"], "density"),
        (&["--set", "particles.restitution=1.2"], "restitution"),
        (&["--set", "particles.restitution=0"], "restitution"),
        (&["--set", "grid.nx=40"], "nx"),
        (&["--set", "particles.count=1000000"], "count"),
        (&["--set", "time.step=0.01"], "step"),
        (&["--set", "collisions.scheme=soft"], "collisions.scheme"),
        (&["--set", "coupling.drag=stokes"], "coupling.drag"),
        (
            &["--set", "collisions.resting_contacts=glue"],
            "collisions.resting_contacts",
        ),
        (
            &["--set", "collisions.contact_sweeps=-1"],
            "collisions.contact_sweeps",
        ),
        (
            &[
                "--set",
                "collisions.resting_contacts=contact-solve",
                "--set",
                "collisions.contact_sweeps=0",
            ],
            "contact_sweeps",
        ),
        (
            &[
                "--set",
                "collisions.resting_contacts=contact-solve",
                "--set",
                "collisions.flight=ballistic",
            ],
            "resting_contacts",
        ),
        (&["--set", "particles.friction=-0.3"], "friction"),
        (
            &["--set", "particles.wall_tangential_restitution=2"],
            "wall_tangential_restitution",
        ),
        (
            &[
                "--set",
                "particles.initial=poured",
                "--set",
                "pipe.gravity=0",
            ],
            "initial",
        ),
        (&["--set", "pipe.wall_velocity=0.1"], "wall_velocity"),
        (&["--set", "pipe.inclination=120"], "inclination"),
        (&["--set", "pipe.inclination=-5"], "inclination"),
        (&["--set", "nonsense"], "--set"),
        (&["--threads", "0"], "'0' for '--threads"),
        (&["--threads", "two"], "'two' for '--threads"),
    ];
    for (i, (args, key)) in cases.iter().enumerate() {
        assert_refused(&format!("k{i}"), args, key);
    }
}

#[test]
fn a_bad_case_file_exits_2_and_names_the_key() {
    let dir = scratch("file");
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("bad.toml");
    std::fs::write(&path, "[particles]\ncount = 2700\nrestitution = 2.0\n").unwrap();
    assert_refused("file-run", &[path.to_str().unwrap()], "restitution");
    let missing = dir.join("missing.toml");
    assert_refused("missing-run", &[missing.to_str().unwrap()], "missing.toml");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A case of `shape` whose `count` spheres start `initial`, with a pour region below
/// the plane through `x = 0.01` of `normal`, in a horizontal pipe.
fn region_case(count: usize, initial: &str, normal: &str, shape: &str) -> String {
    format!(
        "[pipe]\nshape = \"{shape}\"\nwidth = 0.03\nheight = 0.06\ninclination = 90\n\
         [grid]\nnx = 5\nny = 10\n\
         [particles]\ncount = {count}\ndiameter = 0.003\ninitial = \"{initial}\"\n\
         [[particles.pour_region]]\nplanes = [{{ point = [0.01, 0.0, 0.0], normal = {normal} }}]\n\
         [collisions]\nresting_contacts = \"contact-solve\"\n"
    )
}

#[test]
fn a_bad_pour_region_exits_2_and_names_the_key() {
    let dir = scratch("region");
    std::fs::create_dir_all(&dir).unwrap();
    let bad = [
        (
            "not-poured",
            region_case(100, "random", "[1.0, 0.0, 0.0]", "round"),
            "pour_region",
        ),
        (
            "zero-normal",
            region_case(100, "poured", "[0.0, 0.0, 0.0]", "round"),
            "pour_region",
        ),
        (
            "slice",
            region_case(100, "poured", "[1.0, 0.0, 0.0]", "slice"),
            "pour_region",
        ),
        // The layer holds about 2.1e-4 m^2 x 0.06 m: some 530 spheres at a fraction 0.6.
        (
            "too-many",
            region_case(2000, "poured", "[1.0, 0.0, 0.0]", "round"),
            "particles.pour_region",
        ),
    ];
    for (name, text, key) in bad {
        let path = dir.join(format!("{name}.toml"));
        std::fs::write(&path, text).unwrap();
        assert_refused(name, &[path.to_str().unwrap()], key);
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn print_case_gives_the_resolved_case_with_overrides() {
    let result = plugflow()
        .args([
            "run",
            "--print-case",
            "--set",
            "gas.superficial_velocity=2.1",
        ])
        .output()
        .unwrap();
    assert!(result.status.success());
    let text = String::from_utf8(result.stdout).unwrap();
    let table: toml::Table = text.parse().unwrap();
    assert_eq!(table["gas"]["superficial_velocity"].as_float(), Some(2.1));
    assert_eq!(table["particles"]["count"].as_integer(), Some(2700));
    assert_eq!(table["grid"]["ny"].as_integer(), Some(45));
}

#[test]
fn a_finished_run_is_not_overwritten() {
    let out = scratch("occupied");
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(out.join("summary.json"), "{}").unwrap();
    let result = plugflow()
        .args([
            "run",
            "--quiet",
            "--set",
            "particles.count=0",
            "--set",
            "time.duration=1e-4",
            "--out",
        ])
        .arg(&out)
        .output()
        .unwrap();
    assert_eq!(result.status.code(), Some(2));
    assert_eq!(
        std::fs::read_to_string(out.join("summary.json")).unwrap(),
        "{}"
    );
    std::fs::remove_dir_all(&out).unwrap();
}
