//! Plug detection and tracking on synthetic configurations of known geometry: dense
//! square-lattice bands (2-D solids fraction pi/4) in a periodic pipe of the paper's
//! size, W = 0.06 m, H = 0.9 m, d_p = 3 mm (300 bins of one diameter).

use plugflow::analysis::plugs::{PlugDetector, PlugSettings};
use plugflow::analysis::statistics::{linear_fit, mser_truncation, periodic_mean};
use plugflow::analysis::tracking::{PlugTracker, TrackerSettings, WindowStart};
use plugflow::analysis::AnalysisError;

const W: f64 = 0.06;
const H: f64 = 0.9;
const D: f64 = 0.003;

/// A band of `rows` lattice rows, 20 particles across, lowest disk edge at `y0`:
/// disks cover `[y0, y0 + rows d]`, centred at `y0 + rows d / 2`.
fn band(y: &mut Vec<f64>, y0: f64, rows: usize) {
    for k in 0..rows {
        for _ in 0..20 {
            y.push((y0 + 0.5 * D + k as f64 * D).rem_euclid(H));
        }
    }
}

fn detector(settings: PlugSettings) -> PlugDetector {
    PlugDetector::new(W, H, D, settings).unwrap()
}

/// Periodic distance between two axial positions.
fn periodic_distance(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(H);
    d.min(H - d)
}

#[test]
fn two_bands_one_across_the_seam_give_two_plugs() {
    let mut y = Vec::new();
    band(&mut y, 0.2012, 50); // 0.2012 .. 0.3512, centre 0.2762
    band(&mut y, 0.8011, 60); // 0.8011 .. 0.9811 = 0.0811 (across the seam), centre 0.8911
    let loose = y.len();
    for k in 0..10 {
        y.push(0.45 + 0.03 * k as f64); // isolated particles between the plugs
    }
    let vy = vec![0.0; y.len()];
    let mut det = detector(PlugSettings::for_particle_diameter(D));
    assert_eq!(det.bin_count(), 300);
    // Inside a band every bin holds one disk per column: phi = 20 pi r^2/(W d) = pi/4.
    let b = (0.3 / det.bin_height()) as usize;
    let snap = det.detect(0.0, &y, &vy);
    assert!((det.profile()[b] - std::f64::consts::FRAC_PI_4).abs() < 1e-12);
    // Profile conserves the solids area: sum phi W h = N pi r^2.
    let area: f64 = det.profile().iter().sum::<f64>() * W * det.bin_height();
    let expected = y.len() as f64 * std::f64::consts::PI * 0.25 * D * D;
    assert!((area - expected).abs() < 1e-12 * expected);

    assert_eq!(snap.plugs.len(), 2);
    let (a, b) = (&snap.plugs[0], &snap.plugs[1]);
    let (a, b) = if a.length < b.length { (a, b) } else { (b, a) };
    assert!(
        (a.length - 0.15).abs() <= det.bin_height(),
        "length {}",
        a.length
    );
    assert!(
        (b.length - 0.18).abs() <= det.bin_height(),
        "length {}",
        b.length
    );
    assert!(
        periodic_distance(a.centre, 0.2762) < 1e-12,
        "centre {}",
        a.centre
    );
    assert!(
        periodic_distance(b.centre, 0.8911) < 1e-12,
        "centre {}",
        b.centre
    );
    assert_eq!((a.particle_count, b.particle_count), (1000, 1200));
    assert!((a.solids_fraction - std::f64::consts::FRAC_PI_4).abs() < 0.05);
    // 10 of 2210 particles lie between the plugs.
    assert_eq!(snap.particle_count, loose + 10);
    assert!((snap.between_fraction - 10.0 / 2210.0).abs() < 1e-15);
}

#[test]
fn short_gaps_merge_and_short_runs_drop() {
    let settings = PlugSettings {
        minimum_gap: 4.0 * D,
        ..PlugSettings::for_particle_diameter(D)
    };
    // Gap of 1.5 d between two 20-row bands: one plug of about 41.5 d.
    let mut y = Vec::new();
    band(&mut y, 0.1004, 20);
    band(&mut y, 0.1004 + 21.5 * D, 20);
    let vy = vec![0.0; y.len()];
    let snap = detector(settings).detect(0.0, &y, &vy);
    assert_eq!(snap.plugs.len(), 1);
    assert!((snap.plugs[0].length - 41.5 * D).abs() <= D);
    assert_eq!(snap.plugs[0].particle_count, 800);
    assert_eq!(snap.between_fraction, 0.0);

    // Gap of 8 d: two plugs.
    let mut y = Vec::new();
    band(&mut y, 0.1004, 20);
    band(&mut y, 0.1004 + 28.0 * D, 20);
    let snap = detector(settings).detect(0.0, &y, &vy);
    assert_eq!(snap.plugs.len(), 2);

    // A 3-row band (shorter than the 5 d minimum) is not a plug: its 60 particles are
    // between plugs, 60 / 1060 of all.
    let mut y = Vec::new();
    band(&mut y, 0.2012, 50);
    band(&mut y, 0.6007, 3);
    let vy = vec![0.0; y.len()];
    let snap = detector(settings).detect(0.0, &y, &vy);
    assert_eq!(snap.plugs.len(), 1);
    assert!((snap.between_fraction - 60.0 / 1060.0).abs() < 1e-15);
}

#[test]
fn pipe_full_of_solids_is_one_plug_of_length_h() {
    let mut y = Vec::new();
    band(&mut y, 0.0, 300);
    let vy = vec![1.5; y.len()];
    let snap = detector(PlugSettings::for_particle_diameter(D)).detect(0.0, &y, &vy);
    assert_eq!(snap.plugs.len(), 1);
    assert!((snap.plugs[0].length - H).abs() < 1e-12);
    assert_eq!(snap.plugs[0].particle_count, 6000);
    assert!((snap.plugs[0].mean_velocity - 1.5).abs() < 1e-12);
    assert_eq!(snap.between_fraction, 0.0);
}

/// Two 50-row bands 0.45 m apart moving rigidly with `position(t)` and `velocity(t)`,
/// recorded every 0.01 s for `outputs` snapshots.
fn run_bands(
    tracker: &mut PlugTracker,
    outputs: std::ops::Range<usize>,
    position: impl Fn(f64) -> f64,
    velocity: impl Fn(f64) -> f64,
) {
    let mut det = detector(PlugSettings::for_particle_diameter(D));
    for i in outputs {
        let t = 0.01 * i as f64;
        let mut y = Vec::new();
        band(&mut y, position(t), 50);
        band(&mut y, position(t) + 0.45, 50);
        let vy = vec![velocity(t); y.len()];
        tracker.record(&det.detect(t, &y, &vy)).unwrap();
    }
}

#[test]
fn translated_bands_give_their_speed_across_the_seam() {
    // U = 2.8 m/s for 0.39 s: 1.09 m, more than H, so both bands cross y = H.
    let speed = 2.8;
    let mut tracker = PlugTracker::new(H, TrackerSettings::for_pipe_length(H)).unwrap();
    run_bands(&mut tracker, 0..40, |t| 0.6013 + speed * t, |_| speed);
    assert_eq!(tracker.tracks().len(), 2);
    assert!(tracker
        .tracks()
        .iter()
        .all(|t| t.times.len() == 40 && t.active));
    let stats = tracker.statistics(WindowStart::Given(0.0)).unwrap();
    assert_eq!(stats.track_count, 2);
    assert!(
        (stats.plug_velocity - speed).abs() < 1e-9 * speed,
        "{}",
        stats.plug_velocity
    );
    assert!((stats.particle_velocity_in_plugs - speed).abs() < 1e-12);
    assert!(stats.plug_velocity_spread < 1e-9);
    assert!((stats.mean_plug_count - 2.0).abs() < 1e-15);
    assert!((stats.mean_plug_length - 0.15).abs() <= D);
    // The unwrapped centre went past H.
    let last = *tracker.tracks()[0].centres.last().unwrap();
    let first = tracker.tracks()[0].centres[0];
    assert!((last - first - speed * 0.39).abs() < 1e-9);
}

#[test]
fn start_up_transient_is_detected_and_excluded() {
    // The plugs accelerate from rest for 0.2 s (a = U / 0.2 s), then move at U.
    let speed = 2.8;
    let t1 = 0.2;
    let a = speed / t1;
    let position = move |t: f64| {
        let ramp = 0.5 * a * t.min(t1).powi(2);
        0.1013 + ramp + speed * (t - t1).max(0.0)
    };
    let velocity = move |t: f64| a * t.min(t1);
    let mut tracker = PlugTracker::new(H, TrackerSettings::for_pipe_length(H)).unwrap();
    run_bands(&mut tracker, 0..60, position, velocity);
    let start = tracker.window_start(WindowStart::Automatic);
    assert!((start - t1).abs() < 1e-12, "start {start}");
    let stats = tracker.statistics(WindowStart::Automatic).unwrap();
    assert!((stats.plug_velocity - speed).abs() < 1e-9 * speed);
    // Including the transient biases the fitted velocity low.
    let all = tracker.statistics(WindowStart::Given(0.0)).unwrap();
    assert!(all.plug_velocity < 0.95 * speed);
}

#[test]
fn tracker_checkpoint_resumes_identically() {
    let speed = 1.9;
    let settings = TrackerSettings::for_pipe_length(H);
    let mut tracker = PlugTracker::new(H, settings).unwrap();
    run_bands(&mut tracker, 0..15, |t| 0.3 + speed * t, |_| speed);
    let json = serde_json::to_string(&tracker).unwrap();
    let mut resumed: PlugTracker = serde_json::from_str(&json).unwrap();
    assert_eq!(resumed, tracker);
    run_bands(&mut tracker, 15..30, |t| 0.3 + speed * t, |_| speed);
    run_bands(&mut resumed, 15..30, |t| 0.3 + speed * t, |_| speed);
    assert_eq!(resumed, tracker);
    let stats = resumed.statistics(WindowStart::Given(0.0)).unwrap();
    assert!((stats.plug_velocity - speed).abs() < 1e-9 * speed);
    // Recording an older snapshot is refused.
    let snap = detector(PlugSettings::for_particle_diameter(D)).detect(0.1, &[], &[]);
    assert!(matches!(
        resumed.record(&snap),
        Err(AnalysisError::TimeNotIncreasing { .. })
    ));
}

#[test]
fn statistics_helpers() {
    // Exact line.
    let t: Vec<f64> = (0..10).map(|i| 100.0 + 0.01 * i as f64).collect();
    let z: Vec<f64> = t.iter().map(|t| 3.0 - 2.5 * t).collect();
    let (slope, intercept) = linear_fit(&t, &z).unwrap();
    assert!((slope + 2.5).abs() < 1e-9 && (intercept - 3.0).abs() < 1e-7);
    // Periodic mean of points around the seam.
    let m = periodic_mean(&[0.88, 0.89, 0.01, 0.02], H).unwrap();
    assert!(periodic_distance(m, 0.0) < 1e-12, "{m}");
    // MSER finds the end of a 20-point ramp in a noisy series of 100.
    let series: Vec<f64> = (0..100)
        .map(|i| {
            if i < 20 {
                2.8 * i as f64 / 20.0
            } else {
                2.8 + 0.05 * if i % 2 == 0 { 1.0 } else { -1.0 }
            }
        })
        .collect();
    assert_eq!(mser_truncation(&series), 20);
    // Bad settings are typed errors.
    let bad = PlugSettings {
        threshold: 1.5,
        ..PlugSettings::for_particle_diameter(D)
    };
    assert!(matches!(
        PlugDetector::new(W, H, D, bad),
        Err(AnalysisError::OutOfRange {
            name: "threshold",
            ..
        })
    ));
}

#[test]
fn spheres_in_a_round_pipe_give_their_volume_to_the_profile_and_one_plug() {
    // A close-packed block of 20 000 spheres at the bottom of the paper's round pipe:
    // the profile holds the spheres' whole volume (exact segments), and the block is
    // one plug as long as the packed bed, its members every sphere.
    use plugflow::analysis::plugs::{PlugDetector, PlugSettings};
    use plugflow::particles::Axial;
    use plugflow::pipe3d::{particles::close_packed, Pipe3, Shape};
    let d = 0.003;
    let pipe = Pipe3 {
        shape: Shape::Round,
        width: 0.06,
        height: 0.9,
        axial: Axial::Periodic,
    };
    let s = close_packed(&pipe, d, 20_000).unwrap();
    let mut settings = PlugSettings::for_particle_diameter(d);
    settings.threshold = 0.5 * 2.0 / 3.0;
    let mut detector = PlugDetector::for_spheres(pipe.cross_section(), 0.9, d, settings).unwrap();
    let snapshot = detector.detect(0.0, &s.y, &s.vy);
    let volume: f64 =
        detector.profile().iter().sum::<f64>() * pipe.cross_section() * detector.bin_height();
    let expected = 20_000.0 * std::f64::consts::PI * d.powi(3) / 6.0;
    assert!(
        (volume / expected - 1.0).abs() < 1e-12,
        "{volume} against {expected}"
    );
    assert_eq!(snapshot.plugs.len(), 1);
    let top = s.y.iter().cloned().fold(0.0, f64::max) + 0.5 * d;
    let length = snapshot.plugs[0].length;
    assert!(
        (length - top).abs() < 2.0 * d,
        "plug {length} m, bed {top} m"
    );
    assert!(
        snapshot.between_fraction < 0.01,
        "{}",
        snapshot.between_fraction
    );
}

#[test]
fn a_round_plugs_voidage_is_its_solids_over_the_open_volume_of_its_cells() {
    use plugflow::analysis::conveying::open_volume_voidages;
    use plugflow::analysis::plugs::{Plug, PlugSnapshot};
    use plugflow::coupling::voidage3d::Voidage3dCalculator;
    use plugflow::grid3d::{Grid3, Shape};
    use plugflow::particles::Axial;
    use plugflow::pipe3d::{lattice, Pipe3};
    // The paper's round pipe on 8 x 8 x 30 cells (cut cells at the wall): spheres on a
    // lattice in the lower half, each wholly inside the cells below y = H/2, and a
    // plug over that half. The gas sees the solids spread over the open volume, so
    // the plug's voidage is 1 - N V_p / V_open(lower half) and the mean 1 - N V_p /
    // V_open, both exactly; a mean that did not weight the cut cells by their open
    // volume would miss both.
    let grid = Grid3::new(8, 8, 30, W, H, Shape::Round).unwrap();
    let pipe = Pipe3 {
        shape: Shape::Round,
        width: W,
        height: H,
        axial: Axial::Periodic,
    };
    let spheres = lattice(&pipe, 0.0033, 0.0285, 0.5 * H - D, usize::MAX);
    let n = spheres.len() as f64;
    let mut voidage = vec![1.0; grid.cell_count()];
    let mut calculator = Voidage3dCalculator::new(&grid, D, 1e-6).unwrap();
    calculator.update(&grid, &spheres.x, &spheres.y, &spheres.z, &mut voidage);
    let plug = Plug {
        start: 0.0,
        length: 0.5 * H,
        centre: 0.25 * H,
        particle_count: spheres.len(),
        mean_velocity: 0.0,
        solids_fraction: 0.5,
    };
    let snapshot = PlugSnapshot {
        time: 0.0,
        plugs: vec![plug],
        particle_count: spheres.len(),
        between_fraction: 0.0,
    };
    let (in_plug, mean) = open_volume_voidages(&grid, &voidage, &snapshot);
    let solids = n * std::f64::consts::PI * D.powi(3) / 6.0;
    let open = grid.total_open_volume();
    assert!(n > 10_000.0, "{n} spheres");
    assert!((mean - (1.0 - solids / open)).abs() < 1e-12, "{mean}");
    assert!(
        (in_plug - (1.0 - solids / (0.5 * open))).abs() < 1e-12,
        "{in_plug}"
    );
    // Without a plug there is no plug voidage.
    let none = PlugSnapshot {
        plugs: Vec::new(),
        ..snapshot
    };
    assert!(open_volume_voidages(&grid, &voidage, &none).0.is_nan());
}
