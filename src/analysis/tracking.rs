//! Plug tracking from one snapshot to the next, and the run's plug statistics.
//!
//! **Matching.** Each plug of a new snapshot is matched to an active track by the
//! smallest periodic displacement of its centre, `d = c_new - c_last` wrapped into
//! `[-H/2, H/2)`, greedily from the smallest `|d|` up, one plug per track, and only if
//! `|d| <= maximum_displacement`. A matched track's unwrapped centre grows by `d`, so a
//! plug crossing `y = H` keeps a continuous position. Unmatched plugs open new tracks;
//! unmatched tracks end (a plug that merges or breaks up ends its track).
//!
//! **Plug velocity.** For every track with at least `minimum_track_points` snapshots in
//! the analysis window, the slope of a least-squares line through (time, unwrapped
//! centre); the plug velocity `U_p` is the mean of the slopes over those tracks. As a
//! cross-check, the mean axial velocity of the particles inside plugs over the window
//! (weighted by particle count).
//!
//! **Window.** From a given start time, or from the end of the start-up transient found
//! by MSER ([`super::statistics::mser_truncation`]) on the series of the mean axial
//! velocity of the particles in plugs (0 in snapshots without plugs).

use serde::{Deserialize, Serialize};

use super::plugs::PlugSnapshot;
use super::statistics::{linear_fit, mean, mser_truncation, standard_deviation};
use super::{check_range, AnalysisError};

/// Settings of the tracker.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TrackerSettings {
    /// Largest centre displacement between two snapshots for a match \[m\]: above
    /// `U_p` times the output interval, below half the spacing of neighbouring plugs.
    pub maximum_displacement: f64,
    /// Fewest snapshots of a track in the window for its velocity to count.
    pub minimum_track_points: usize,
}

impl TrackerSettings {
    /// Defaults: a plug may move up to a tenth of the pipe between outputs; a track
    /// needs 3 points in the window.
    pub fn for_pipe_length(height: f64) -> Self {
        TrackerSettings {
            maximum_displacement: 0.1 * height,
            minimum_track_points: 3,
        }
    }
}

/// One plug followed over several snapshots.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlugTrack {
    /// Identifier, unique within the tracker.
    pub id: usize,
    /// Snapshot times t \[s\].
    pub times: Vec<f64>,
    /// Centre, unwrapped across the periodic seam \[m\].
    pub centres: Vec<f64>,
    /// Plug length L_p at each time \[m\].
    pub lengths: Vec<f64>,
    /// Member particles at each time.
    pub particle_counts: Vec<usize>,
    /// Still matched at the last snapshot.
    pub active: bool,
}

impl PlugTrack {
    /// Velocity from the least-squares slope of centre vs time over `[start, end]`
    /// [m/s]; `None` with fewer than `minimum_points` points there.
    pub fn velocity_in(&self, start: f64, end: f64, minimum_points: usize) -> Option<f64> {
        let first = self.times.partition_point(|&t| t < start);
        let last = self.times.partition_point(|&t| t <= end);
        if last < first + minimum_points.max(2) {
            return None;
        }
        linear_fit(&self.times[first..last], &self.centres[first..last]).map(|(s, _)| s)
    }
}

/// What the tracker keeps of each snapshot.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SnapshotSummary {
    /// Time t \[s\].
    pub time: f64,
    /// Number of plugs.
    pub plug_count: usize,
    /// Sum of the plug lengths \[m\].
    pub total_plug_length: f64,
    /// Particles inside plugs.
    pub particles_in_plugs: usize,
    /// Mean axial velocity of the particles inside plugs [m/s] (0 without plugs).
    pub particle_velocity_in_plugs: f64,
    /// Fraction of particles between plugs \[-\].
    pub between_fraction: f64,
}

/// Where the analysis window starts.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum WindowStart {
    /// At this time \[s\].
    Given(f64),
    /// At the end of the start-up transient (MSER).
    Automatic,
}

/// Plug statistics over an analysis window.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PlugStatistics {
    /// Window start \[s\].
    pub window_start: f64,
    /// Window end \[s\].
    pub window_end: f64,
    /// Snapshots in the window.
    pub snapshot_count: usize,
    /// Plug velocity U_p, mean over tracks of the fitted slopes [m/s].
    pub plug_velocity: f64,
    /// Standard deviation of the track slopes [m/s].
    pub plug_velocity_spread: f64,
    /// Tracks that gave a slope.
    pub track_count: usize,
    /// Mean axial velocity of the particles in plugs [m/s] (cross-check of U_p).
    pub particle_velocity_in_plugs: f64,
    /// Mean plug length over all plugs in the window \[m\].
    pub mean_plug_length: f64,
    /// Mean number of plugs per snapshot.
    pub mean_plug_count: f64,
    /// Mean fraction of particles between plugs \[-\].
    pub between_fraction: f64,
}

/// Follows plugs across snapshots; serializable, so it can be checkpointed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlugTracker {
    /// Periodic pipe length H \[m\].
    height: f64,
    settings: TrackerSettings,
    tracks: Vec<PlugTrack>,
    history: Vec<SnapshotSummary>,
    next_id: usize,
}

impl PlugTracker {
    /// Tracker for a pipe of periodic length H \[m\].
    pub fn new(height: f64, settings: TrackerSettings) -> Result<Self, AnalysisError> {
        check_range("height", height, height > 0.0, "> 0 m")?;
        let d = settings.maximum_displacement;
        check_range(
            "maximum_displacement",
            d,
            d > 0.0 && d <= 0.5 * height,
            "0 < d <= H/2",
        )?;
        Ok(PlugTracker {
            height,
            settings,
            tracks: Vec::new(),
            history: Vec::new(),
            next_id: 0,
        })
    }

    /// All tracks, ended and active.
    pub fn tracks(&self) -> &[PlugTrack] {
        &self.tracks
    }
    /// One summary per recorded snapshot.
    pub fn history(&self) -> &[SnapshotSummary] {
        &self.history
    }

    /// Adds a snapshot: matches its plugs to the active tracks.
    pub fn record(&mut self, snapshot: &PlugSnapshot) -> Result<(), AnalysisError> {
        if let Some(last) = self.history.last() {
            if snapshot.time <= last.time {
                return Err(AnalysisError::TimeNotIncreasing {
                    time: snapshot.time,
                    previous: last.time,
                });
            }
        }
        self.history.push(summarise(snapshot));
        self.match_plugs(snapshot);
        Ok(())
    }

    /// Periodic displacement from `from` to `to`, in `[-H/2, H/2)`.
    fn displacement(&self, from: f64, to: f64) -> f64 {
        let h = self.height;
        (to - from + 0.5 * h).rem_euclid(h) - 0.5 * h
    }

    fn match_plugs(&mut self, snapshot: &PlugSnapshot) {
        let mut candidates: Vec<(f64, usize, usize)> = Vec::new();
        for (t, track) in self.tracks.iter().enumerate().filter(|(_, t)| t.active) {
            let last = *track.centres.last().expect("tracks are never empty");
            for (p, plug) in snapshot.plugs.iter().enumerate() {
                let d = self.displacement(last, plug.centre);
                if d.abs() <= self.settings.maximum_displacement {
                    candidates.push((d, t, p));
                }
            }
        }
        candidates.sort_by(|a, b| a.0.abs().total_cmp(&b.0.abs()));
        let mut track_taken = vec![false; self.tracks.len()];
        let mut plug_taken = vec![false; snapshot.plugs.len()];
        for (d, t, p) in candidates {
            if track_taken[t] || plug_taken[p] {
                continue;
            }
            track_taken[t] = true;
            plug_taken[p] = true;
            let plug = &snapshot.plugs[p];
            let track = &mut self.tracks[t];
            let last = *track.centres.last().expect("tracks are never empty");
            track.times.push(snapshot.time);
            track.centres.push(last + d);
            track.lengths.push(plug.length);
            track.particle_counts.push(plug.particle_count);
        }
        for (track, taken) in self.tracks.iter_mut().zip(&track_taken) {
            track.active &= *taken;
        }
        for (plug, _) in snapshot.plugs.iter().zip(&plug_taken).filter(|(_, &t)| !t) {
            self.tracks.push(PlugTrack {
                id: self.next_id,
                times: vec![snapshot.time],
                centres: vec![plug.centre],
                lengths: vec![plug.length],
                particle_counts: vec![plug.particle_count],
                active: true,
            });
            self.next_id += 1;
        }
    }

    /// Start of the analysis window for `start`.
    pub fn window_start(&self, start: WindowStart) -> f64 {
        match start {
            WindowStart::Given(t) => t,
            WindowStart::Automatic => {
                let series: Vec<f64> = self
                    .history
                    .iter()
                    .map(|s| s.particle_velocity_in_plugs)
                    .collect();
                let d = mser_truncation(&series);
                self.history.get(d).map_or(0.0, |s| s.time)
            }
        }
    }

    /// Statistics over the window from `start` to the last snapshot.
    pub fn statistics(&self, start: WindowStart) -> Result<PlugStatistics, AnalysisError> {
        self.statistics_until(start, None)
    }

    /// Statistics over the window from `start` to `end` (the last snapshot if `None`).
    pub fn statistics_until(
        &self,
        start: WindowStart,
        end: Option<f64>,
    ) -> Result<PlugStatistics, AnalysisError> {
        let window_start = self.window_start(start);
        let last = self.history.last().map_or(window_start, |s| s.time);
        let window_end = end.map_or(last, |e| e.min(last));
        let no_data = |reason| AnalysisError::NotEnoughData {
            start: window_start,
            end: window_end,
            reason,
        };
        let in_window: Vec<&SnapshotSummary> = self
            .history
            .iter()
            .filter(|s| s.time >= window_start && s.time <= window_end)
            .collect();
        if in_window.is_empty() {
            return Err(no_data("no snapshot in the window"));
        }
        let minimum = self.settings.minimum_track_points;
        let slopes: Vec<f64> = self
            .tracks
            .iter()
            .filter_map(|t| t.velocity_in(window_start, window_end, minimum))
            .collect();
        let plug_velocity = mean(&slopes).ok_or_else(|| no_data("no track long enough"))?;
        let plugs: usize = in_window.iter().map(|s| s.plug_count).sum();
        let members: usize = in_window.iter().map(|s| s.particles_in_plugs).sum();
        let member_velocity: f64 = in_window
            .iter()
            .map(|s| s.particle_velocity_in_plugs * s.particles_in_plugs as f64)
            .sum();
        let count = in_window.len() as f64;
        Ok(PlugStatistics {
            window_start,
            window_end,
            snapshot_count: in_window.len(),
            plug_velocity,
            plug_velocity_spread: standard_deviation(&slopes),
            track_count: slopes.len(),
            particle_velocity_in_plugs: member_velocity / members.max(1) as f64,
            mean_plug_length: in_window.iter().map(|s| s.total_plug_length).sum::<f64>()
                / plugs.max(1) as f64,
            mean_plug_count: plugs as f64 / count,
            between_fraction: in_window.iter().map(|s| s.between_fraction).sum::<f64>() / count,
        })
    }
}

fn summarise(snapshot: &PlugSnapshot) -> SnapshotSummary {
    let members: usize = snapshot.plugs.iter().map(|p| p.particle_count).sum();
    let momentum: f64 = snapshot
        .plugs
        .iter()
        .map(|p| p.mean_velocity * p.particle_count as f64)
        .sum();
    SnapshotSummary {
        time: snapshot.time,
        plug_count: snapshot.plugs.len(),
        total_plug_length: snapshot.plugs.iter().map(|p| p.length).sum(),
        particles_in_plugs: members,
        particle_velocity_in_plugs: if members > 0 {
            momentum / members as f64
        } else {
            0.0
        },
        between_fraction: snapshot.between_fraction,
    }
}
