//! A 3-D run gives the same files, bit for bit, on 1, 2, 3 and 4 threads, and when
//! it is stopped on one count and resumed on another (issue 18, item 1): the particle
//! step's tasks are fixed by the data (blocks of slots, chunks of the neighbour list,
//! groups of cells), never by the thread count, and their findings and sums are
//! gathered in task order.
//!
//! The loads are chosen to have many tasks of each kind: 45 000 spheres (eleven blocks
//! of the kick and the flight, six cell groups of the list's build, some sixty chunks
//! of pairs) collapsing from a dense packing, where collisions and overlaps abound and
//! the slightest difference would grow step by step; and the coupled gas with 6000.

use plugflow::case::Case;
use plugflow::run::{self, RunOptions};
use std::path::{Path, PathBuf};

mod folder_support;
use folder_support::TIMING;

fn scratch(name: &str) -> PathBuf {
    let dir =
        std::env::temp_dir().join(format!("plugflow-threads3d-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

fn case(sets: &[&str]) -> Case {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    Case::from_toml_with_overrides("", &sets).unwrap()
}

/// 45 000 spheres packed at the bottom of a 0.6 m round pipe, no gas, 120 steps.
fn spheres_alone() -> Case {
    case(&[
        "pipe.shape=round",
        "pipe.height=0.6",
        "grid.ny=30",
        "gas.coupling=none",
        "particles.count=45000",
        "time.duration=0.0012",
        "output.every=0.0002",
        "output.vtk_every=0.0006",
        "output.checkpoint_every=0.0005",
    ])
}

/// 6000 spheres in a 0.2 m round pipe with the gas at 2.9 m/s, 90 steps, a gas step
/// of three particle steps.
fn coupled() -> Case {
    case(&[
        "pipe.shape=round",
        "pipe.height=0.2",
        "grid.ny=10",
        "particles.count=6000",
        "time.duration=0.0009",
        "time.particle_substeps=3",
        "output.every=0.0003",
        "output.vtk_every=0.0009",
        "output.checkpoint_every=0.0005",
    ])
}

fn options(dir: &Path, threads: usize) -> RunOptions {
    RunOptions {
        dir: dir.to_path_buf(),
        overwrite: false,
        progress: false,
        threads,
    }
}

/// The run folders hold the same files, byte for byte, but for the summary's timing
/// figures and thread count.
fn assert_same_files(one: &Path, other: &Path, what: &str) {
    let without = [&TIMING[..], &["threads"]].concat();
    let compared = folder_support::assert_same_files(one, other, &without, what);
    assert!(compared >= 8, "{what}: {compared} files");
}

fn threads_in_summary(dir: &Path) -> u64 {
    let text = std::fs::read_to_string(dir.join("summary.json")).unwrap();
    let summary: serde_json::Value = serde_json::from_str(&text).unwrap();
    summary["threads"].as_u64().unwrap()
}

fn check(name: &str, case: &Case, stop: u64) {
    let one = scratch(&format!("{name}-1"));
    run::run3d(case, &options(&one, 1)).unwrap();
    assert_eq!(threads_in_summary(&one), 1);
    for threads in [2, 3, 4] {
        let many = scratch(&format!("{name}-{threads}"));
        run::run3d(case, &options(&many, threads)).unwrap();
        assert_same_files(&one, &many, &format!("{name}, {threads} threads"));
        assert_eq!(threads_in_summary(&many), threads as u64);
        let _ = std::fs::remove_dir_all(&many);
    }
    // Stopped on three threads, resumed on two.
    let resumed = scratch(&format!("{name}-resumed"));
    run::run3d_until(case, &options(&resumed, 3), stop).unwrap();
    run::resume3d(&resumed, false, 2).unwrap();
    assert_same_files(
        &one,
        &resumed,
        &format!("{name}, stopped on 3, resumed on 2"),
    );
    for dir in [one, resumed] {
        let _ = std::fs::remove_dir_all(dir);
    }
}

#[test]
fn spheres_alone_give_the_same_files_on_any_thread_count() {
    check("alone", &spheres_alone(), 70);
}

#[test]
fn the_coupled_run_gives_the_same_files_on_any_thread_count() {
    check("coupled", &coupled(), 55);
}
