//! Comparing two 3-D run folders file by file (resumed runs, thread counts).

use std::path::Path;

/// The summary's timing figures, which no two runs share.
pub const TIMING: [&str; 3] = [
    "wall_time",
    "particle_steps_per_second",
    "wall_seconds_per_simulated_second",
];

/// Every file of the folder and its `vtk/` but the checkpoints and pictures, by name;
/// `summary.json` without the fields `without` (each must be there).
pub fn outputs(dir: &Path, without: &[&str]) -> Vec<(String, Vec<u8>)> {
    let mut files = Vec::new();
    for folder in [dir.to_path_buf(), dir.join("vtk")] {
        for entry in std::fs::read_dir(&folder).unwrap().flatten() {
            let path = entry.path();
            let name = path.strip_prefix(dir).unwrap().display().to_string();
            if path.is_dir() || name.ends_with(".png") {
                continue;
            }
            let mut bytes = std::fs::read(&path).unwrap();
            if name == "summary.json" {
                let mut s: serde_json::Value = serde_json::from_slice(&bytes).unwrap();
                let map = s.as_object_mut().unwrap();
                for field in without {
                    assert!(map.remove(*field).is_some(), "{field}");
                }
                bytes = serde_json::to_vec(&s).unwrap();
            }
            files.push((name, bytes));
        }
    }
    files.sort();
    files
}

/// Asserts that two run folders hold the same [`outputs`], byte for byte (`what` says
/// which comparison failed); returns how many files were compared.
pub fn assert_same_files(one: &Path, other: &Path, without: &[&str], what: &str) -> usize {
    let (a, b) = (outputs(one, without), outputs(other, without));
    assert_eq!(
        a.iter().map(|f| &f.0).collect::<Vec<_>>(),
        b.iter().map(|f| &f.0).collect::<Vec<_>>(),
        "{what}"
    );
    for ((name, x), (_, y)) in a.iter().zip(&b) {
        assert!(x == y, "{what}: {name} differs");
    }
    a.len()
}
