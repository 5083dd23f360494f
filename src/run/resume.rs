//! `plugflow resume DIR`: continues a run that stopped or was killed from its newest
//! valid checkpoint. Everything is checked before anything in the folder changes: a
//! refused resume leaves the folder as it was.

use super::session::{RunState, Session};
use super::{Progress, RunError, Summary};
use crate::case::Case;
use crate::output::binary;
use crate::output::checkpoint::{self, Checkpoint, CheckpointError};
use std::path::{Path, PathBuf};

/// Continues the run in `dir` to the end of its case and writes its outputs.
pub fn resume(dir: &Path, progress: bool) -> Result<Summary, RunError> {
    resume_to_end(dir, |total| Progress::new(progress, total))
}

/// [`resume`] with its progress on `bar` (one line of an `indicatif::MultiProgress`),
/// labelled `label`.
pub fn resume_with_bar(
    dir: &Path,
    bar: indicatif::ProgressBar,
    label: &str,
) -> Result<Summary, RunError> {
    if super::folder_is_three_d(dir) {
        let summary =
            super::three_d::resume3d_with(dir, 1, |total| Progress::on(bar, total, label))?;
        return Ok(summary.figures);
    }
    resume_to_end(dir, |total| Progress::on(bar, total, label))
}

fn resume_to_end(dir: &Path, progress: impl FnOnce(u64) -> Progress) -> Result<Summary, RunError> {
    let case_path = dir.join("case.toml");
    let case = Case::load(Some(&case_path), &[])?;
    super::refuse_three_d(&case, "resume")?;
    let state = newest_valid_state(dir, &case, &case_path)?;
    let series_path = dir.join("timeseries.csv");
    check_series(&series_path, state.series_length)?;
    let restored = Session::restore(&case, dir, state)?;
    // From here on the folder changes: the resume has been accepted.
    remove_stale_temporaries(dir);
    let steps = restored.steps();
    let mut session = restored.open()?;
    let total = session.schedule.total_steps;
    let bar = progress(total);
    bar.start_at(steps);
    let advanced = session.advance(total, &bar);
    bar.finish();
    advanced?;
    session.finish()
}

/// The state of the newest checkpoint that reads back whole, is of this case and
/// decodes; older ones are tried when a newer one is damaged. With none usable, the
/// newest one's refusal.
pub(super) fn newest_valid_state(
    dir: &Path,
    case: &Case,
    case_path: &Path,
) -> Result<RunState, RunError> {
    newest_valid(dir, case, case_path, |state: &RunState| {
        state.simulation.steps
    })
}

/// [`newest_valid_state`] for any run's state `T`, whose step count `steps_of` gives.
pub(super) fn newest_valid<T: serde::de::DeserializeOwned>(
    dir: &Path,
    case: &Case,
    case_path: &Path,
    steps_of: fn(&T) -> u64,
) -> Result<T, RunError> {
    let folder = checkpoint::folder(dir);
    let files = checkpoint::list(dir).map_err(|source| CheckpointError::Io {
        path: folder.clone(),
        source,
    })?;
    let case_toml = case.to_toml();
    let mut first_error = None;
    for path in files {
        match read_state(&path, &case_toml, case_path, steps_of) {
            Ok(state) => {
                if let Some(e) = &first_error {
                    eprintln!("plugflow: warning: skipped a newer checkpoint: {e}");
                }
                return Ok(state);
            }
            Err(e) => {
                first_error.get_or_insert(e);
            }
        }
    }
    Err(first_error
        .unwrap_or(CheckpointError::Missing(folder))
        .into())
}

fn read_state<T: serde::de::DeserializeOwned>(
    path: &Path,
    case_toml: &str,
    case_path: &Path,
    steps_of: fn(&T) -> u64,
) -> Result<T, CheckpointError> {
    let Checkpoint { step, payload, .. } = checkpoint::read(path, case_toml, case_path)?;
    let corrupted = |reason: String| CheckpointError::Corrupted {
        path: path.to_path_buf(),
        reason,
    };
    let state: T = binary::from_bytes(&payload)
        .map_err(|e| corrupted(format!("payload does not decode: {e}")))?;
    if steps_of(&state) != step {
        return Err(corrupted(format!(
            "header says step {step}, payload step {}",
            steps_of(&state)
        )));
    }
    Ok(state)
}

/// `timeseries.csv` must hold at least the checkpoint's rows, ending on a whole line.
fn check_series(path: &Path, length: u64) -> Result<(), RunError> {
    let refuse = |reason: String| RunError::SeriesMismatch {
        path: path.to_path_buf(),
        reason,
    };
    let bytes = std::fs::read(path).map_err(|e| refuse(e.to_string()))?;
    let needed = usize::try_from(length).unwrap_or(usize::MAX);
    if bytes.len() < needed {
        return Err(refuse(format!(
            "it holds {} bytes, the checkpoint's rows take {length}",
            bytes.len()
        )));
    }
    if needed == 0 || bytes[needed - 1] != b'\n' {
        return Err(refuse(format!("byte {length} is not the end of a row")));
    }
    Ok(())
}

/// Half-written files of a killed run (`.name.tmpPID`, see `write_atomic`).
pub(super) fn remove_stale_temporaries(dir: &Path) {
    let folders: [PathBuf; 3] = [dir.to_path_buf(), checkpoint::folder(dir), dir.join("vtk")];
    for folder in folders {
        let Ok(entries) = std::fs::read_dir(&folder) else {
            continue;
        };
        for entry in entries.flatten() {
            let name = entry.file_name();
            let name = name.to_string_lossy();
            if name.starts_with('.') && name.contains(".tmp") {
                let _ = std::fs::remove_file(entry.path());
            }
        }
    }
}
