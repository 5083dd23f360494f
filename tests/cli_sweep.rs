//! `plugflow sweep`: a case over a grid of key values, in parallel, into one table; each
//! run is the run `plugflow run` would make, a finished run is never run twice, a
//! stopped one is resumed, and a bad grid writes nothing.

mod sweep_support;

use plugflow::run::{self, RunOptions, Summary};
use plugflow::sweep::{self, Axis, Status, SweepOptions};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::Command;
use sweep_support::{kill_between_runs, physics, plugflow, rows, scratch, summary};

/// A short coupled case: 300 particles from the packed bed, 0.02 s.
const BASE: [&str; 8] = [
    "--set",
    "particles.count=300",
    "--set",
    "time.duration=0.02",
    "--set",
    "output.vtk_every=0",
    "--set",
    "output.checkpoint_every=0.01",
];

#[test]
fn a_sweep_runs_every_combination_and_tables_each_runs_summary() {
    let out = scratch("grid");
    let out_arg = out.to_str().unwrap();
    let mut args = vec!["sweep", "--quiet", "--out", out_arg];
    args.extend(BASE);
    args.extend([
        "--vary",
        "gas.superficial_velocity=2.1,2.9",
        "--vary",
        "particles.restitution=0.8,0.9",
    ]);
    let first = plugflow(&args);
    assert!(
        first.status.success(),
        "{}",
        String::from_utf8_lossy(&first.stderr)
    );
    let csv_text = std::fs::read_to_string(out.join("sweep.csv")).unwrap();
    let table = rows(&csv_text);
    let labels: Vec<&str> = table.iter().map(|r| r["run"].as_str()).collect();
    assert_eq!(
        labels,
        [
            "gas.superficial_velocity=2.1,particles.restitution=0.8",
            "gas.superficial_velocity=2.1,particles.restitution=0.9",
            "gas.superficial_velocity=2.9,particles.restitution=0.8",
            "gas.superficial_velocity=2.9,particles.restitution=0.9",
        ]
    );
    let mut gradient = HashMap::new();
    for row in &table {
        assert_eq!(row["status"], "ran");
        let s = summary(&out.join(&row["run"]));
        // Each column is the run's own summary.json, to the last bit.
        for key in [
            "superficial_gas_velocity",
            "pressure_gradient",
            "max_overlap",
            "final_kinetic_energy",
            "mean_voidage",
        ] {
            let from_table: f64 = row[key].parse().unwrap();
            assert_eq!(Some(from_table), s[key].as_f64(), "{} {key}", row["run"]);
        }
        assert_eq!(row["collisions"], s["collisions"].to_string());
        assert_eq!(
            row["superficial_gas_velocity"].parse::<f64>().unwrap(),
            row["gas.superficial_velocity"].parse::<f64>().unwrap()
        );
        let g: f64 = row["pressure_gradient"].parse().unwrap();
        gradient.insert(row["run"].clone(), g);
    }
    // The packed bed takes a larger driving gradient to pass more gas (Ergun).
    for e in ["0.8", "0.9"] {
        let g =
            |u: &str| gradient[&format!("gas.superficial_velocity={u},particles.restitution={e}")];
        assert!(
            g("2.9") > g("2.1"),
            "e = {e}: G {} vs {}",
            g("2.9"),
            g("2.1")
        );
    }

    // A run of the sweep is the run `plugflow run` makes of the same case.
    let single = scratch("single");
    let mut run_args = vec!["run", "--quiet", "--out", single.to_str().unwrap()];
    run_args.extend(BASE);
    run_args.extend([
        "--set",
        "gas.superficial_velocity=2.9",
        "--set",
        "particles.restitution=0.8",
    ]);
    assert!(plugflow(&run_args).status.success());
    assert_eq!(
        physics(summary(&single)),
        physics(summary(
            &out.join("gas.superficial_velocity=2.9,particles.restitution=0.8")
        ))
    );

    // Started again, the sweep takes every finished run as it is.
    let before: Vec<Vec<u8>> = (labels.iter())
        .map(|l| std::fs::read(out.join(l).join("summary.json")).unwrap())
        .collect();
    let again = plugflow(&args);
    assert!(again.status.success());
    let table_again = rows(&std::fs::read_to_string(out.join("sweep.csv")).unwrap());
    for (row, (old, bytes)) in table_again.iter().zip(table.iter().zip(&before)) {
        assert_eq!(row["status"], "reused");
        let mut row = row.clone();
        row.insert("status".into(), "ran".into());
        assert_eq!(&row, old, "the reused figures are the table's first ones");
        let now = std::fs::read(out.join(&row["run"]).join("summary.json")).unwrap();
        assert_eq!(
            &now, bytes,
            "{}: a finished run is not run again",
            row["run"]
        );
    }
    let markdown = std::fs::read_to_string(out.join("sweep.md")).unwrap();
    assert_eq!(markdown.lines().count(), 2 + 4, "{markdown}");
    let _ = std::fs::remove_dir_all(&out);
    let _ = std::fs::remove_dir_all(&single);
}

fn granular_grid() -> (Vec<sweep::SweepRun>, Vec<Axis>) {
    let overrides: Vec<String> = [
        "gas.coupling=\"none\"",
        "particles.count=400",
        "particles.initial=\"random\"",
        "particles.initial_speed=0.5",
        "time.duration=0.03",
        "output.vtk_every=0",
        "output.checkpoint_every=0.01",
    ]
    .map(String::from)
    .to_vec();
    let axes = vec![Axis::parse("particles.restitution=0.7,0.95").unwrap()];
    (sweep::grid("", &overrides, &axes).unwrap(), axes)
}

fn without_speed(mut s: Summary) -> Summary {
    s.wall_time = 0.0;
    s.particle_steps_per_second = 0.0;
    s
}

#[test]
fn a_stopped_run_of_a_sweep_is_resumed_to_the_result_it_would_have_had() {
    let out = scratch("resume");
    let (runs, axes) = granular_grid();
    let stopped = &runs[1];
    let options = |dir: PathBuf| RunOptions {
        dir,
        overwrite: false,
        progress: false,
        threads: 1,
    };
    // Stopped at 0.015 s, after its first checkpoint (0.01 s).
    run::run_until(&stopped.case, &options(out.join(&stopped.label)), 1500).unwrap();
    assert!(!out.join(&stopped.label).join("summary.json").exists());
    let whole = run::run(&stopped.case, &options(scratch("whole"))).unwrap();

    let sweep_options = SweepOptions {
        dir: out.clone(),
        overwrite: false,
        jobs: 2,
        progress: false,
    };
    let results = sweep::run_sweep(runs, &axes, &sweep_options).unwrap();
    assert_eq!(results[0].status, Status::Ran);
    assert_eq!(results[1].status, Status::Resumed);
    let resumed = results[1].summary.clone().unwrap();
    assert!(resumed.collisions > 0);
    assert_eq!(without_speed(resumed), without_speed(whole));
    // Less elastic gas cools faster (Haff): the table's figures are each run's own.
    let energy = |i: usize| results[i].summary.as_ref().unwrap().final_kinetic_energy;
    assert!(energy(0).unwrap() < energy(1).unwrap());
    let _ = std::fs::remove_dir_all(&out);
    let _ = std::fs::remove_dir_all(scratch("whole"));
}

#[test]
fn a_bad_sweep_exits_2_naming_what_is_wrong_and_writes_nothing() {
    let cases: &[(&[&str], &str)] = &[
        (&["--vary", "gas.superficial_velocity"], "--vary"),
        (&["--vary", "gas.superficial_velocity=2.1,,2.9"], "empty"),
        (
            &["--vary", "particles.restitution=0.9,1.5"],
            "particles.restitution=1.5",
        ),
        (
            &[
                "--vary",
                "particles.count=10",
                "--vary",
                "particles.count=20",
            ],
            "particles.count",
        ),
        (
            &[
                "--vary",
                "particles.count=10,20",
                "--set",
                "particles.count=30",
            ],
            "particles.count",
        ),
        (&["--vary", "particles.cuont=10,20"], "cuont"),
        (&["--set", "particles.count=10"], "--vary"),
    ];
    for (i, (args, needle)) in cases.iter().enumerate() {
        let out = scratch(&format!("bad-{i}"));
        let mut all = vec!["sweep", "--quiet", "--out", out.to_str().unwrap()];
        all.extend(args.iter());
        let result = plugflow(&all);
        let stderr = String::from_utf8_lossy(&result.stderr);
        assert_eq!(result.status.code(), Some(2), "{args:?}: {stderr}");
        assert!(
            stderr.contains(needle),
            "{args:?} should name {needle}: {stderr}"
        );
        assert!(!stderr.contains("panicked"), "{stderr}");
        assert!(!out.exists(), "{args:?}: nothing may be written");
    }

    // A run folder that holds a run of another case is left alone, and no run starts.
    let out = scratch("occupied");
    let (runs, axes) = granular_grid();
    let options = RunOptions {
        dir: out.join(&runs[1].label),
        overwrite: false,
        progress: false,
        threads: 1,
    };
    run::run(&runs[0].case, &options).unwrap();
    let held = std::fs::read(options.dir.join("summary.json")).unwrap();
    let sweep_options = SweepOptions {
        dir: out.clone(),
        overwrite: false,
        jobs: 1,
        progress: false,
    };
    let refused = sweep::run_sweep(runs.clone(), &axes, &sweep_options).unwrap_err();
    assert_eq!(refused.exit_status(), 2);
    assert!(refused.to_string().contains(&runs[1].label), "{refused}");
    assert_eq!(
        std::fs::read(options.dir.join("summary.json")).unwrap(),
        held
    );
    assert!(!out.join(&runs[0].label).exists(), "no run may start");
    assert!(!out.join("sweep.csv").exists());
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn a_sweep_killed_mid_run_loses_nothing_finished_and_resumes_the_rest() {
    let out = scratch("killed");
    let sweep_args = |out: &Path| {
        let mut command = Command::new(env!("CARGO_BIN_EXE_plugflow"));
        command
            .args(["sweep", "--quiet", "--jobs", "1", "--out"])
            .arg(out);
        command.args(["--set", "particles.count=300", "--set", "time.duration=0.2"]);
        command.args([
            "--set",
            "output.vtk_every=0",
            "--set",
            "output.checkpoint_every=0.01",
        ]);
        command.args(["--vary", "particles.restitution=0.8,0.9"]);
        command
    };
    let labels = ["particles.restitution=0.8", "particles.restitution=0.9"];
    let mut child = sweep_args(&out).spawn().unwrap();
    let stopped = kill_between_runs(&mut child, &out, labels, "sweep");
    let finished = 1 - stopped;
    let kept = std::fs::read(out.join(labels[finished]).join("summary.json")).unwrap();
    assert!(!out.join(labels[stopped]).join("summary.json").exists());

    let again = sweep_args(&out).output().unwrap();
    assert!(
        again.status.success(),
        "{}",
        String::from_utf8_lossy(&again.stderr)
    );
    let table = rows(&std::fs::read_to_string(out.join("sweep.csv")).unwrap());
    assert_eq!(table[finished]["status"], "reused");
    assert_eq!(table[stopped]["status"], "resumed");
    assert_eq!(
        std::fs::read(out.join(labels[finished]).join("summary.json")).unwrap(),
        kept
    );
    // The resumed run ends as the run never interrupted.
    let lone = scratch("killed-lone");
    let mut run_args = vec!["run", "--quiet", "--out", lone.to_str().unwrap()];
    run_args.extend(["--set", "particles.count=300", "--set", "time.duration=0.2"]);
    run_args.extend([
        "--set",
        "output.vtk_every=0",
        "--set",
        "output.checkpoint_every=0.01",
    ]);
    run_args.extend(["--set", labels[stopped]]); // the label is the setting
    assert!(plugflow(&run_args).status.success());
    assert_eq!(
        physics(summary(&lone)),
        physics(summary(&out.join(labels[stopped])))
    );
    assert_eq!(
        std::fs::read(lone.join("timeseries.csv")).unwrap(),
        std::fs::read(out.join(labels[stopped]).join("timeseries.csv")).unwrap()
    );
    let _ = std::fs::remove_dir_all(&out);
    let _ = std::fs::remove_dir_all(&lone);
}

#[test]
fn a_run_replaced_and_stopped_is_resumed_not_taken_for_the_old_finished_one() {
    let out = scratch("replaced");
    let (runs, axes) = granular_grid();
    let options = |overwrite| SweepOptions {
        dir: out.clone(),
        overwrite,
        jobs: 2,
        progress: false,
    };
    sweep::run_sweep(runs, &axes, &options(false)).unwrap();
    // The same label, now 0.06 s long, run with --overwrite and stopped at 0.045 s.
    let longer: Vec<String> = [
        "gas.coupling=\"none\"",
        "particles.count=400",
        "particles.initial=\"random\"",
        "particles.initial_speed=0.5",
        "time.duration=0.06",
        "output.vtk_every=0",
        "output.checkpoint_every=0.01",
    ]
    .map(String::from)
    .to_vec();
    let axis = vec![Axis::parse("particles.restitution=0.7").unwrap()];
    let runs = sweep::grid("", &longer, &axis).unwrap();
    let folder = out.join(&runs[0].label);
    let run_options = RunOptions {
        dir: folder.clone(),
        overwrite: true,
        progress: false,
        threads: 1,
    };
    run::run_until(&runs[0].case, &run_options, 4500).unwrap();
    assert!(
        !folder.join("summary.json").exists(),
        "the old summary is gone"
    );
    let whole = run::run(
        &runs[0].case,
        &RunOptions {
            dir: scratch("replaced-whole"),
            overwrite: false,
            progress: false,
            threads: 1,
        },
    )
    .unwrap();
    let results = sweep::run_sweep(runs, &axis, &options(false)).unwrap();
    assert_eq!(results[0].status, Status::Resumed);
    let resumed = results[0].summary.clone().unwrap();
    assert_eq!(resumed.steps, 6000);
    assert_eq!(without_speed(resumed), without_speed(whole));
    let _ = std::fs::remove_dir_all(&out);
    let _ = std::fs::remove_dir_all(scratch("replaced-whole"));
}
