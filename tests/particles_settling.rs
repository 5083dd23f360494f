//! A closed box under gravity: particles settle into a bed (test 5) and both schemes
//! agree on its height (test 6).

use plugflow::collisions::{CollisionScheme, CollisionSettings, Flight, Forcing, ParticleStepper};
use plugflow::particles::{
    initial_particles, kinetic_energy, Axial, Container, InitialLayout, ParticleProperties,
    Particles,
};

const D: f64 = 0.003;

struct Settled {
    particles: Particles,
    energy_ratio: f64,
    max_overlap: f64,
    /// Mean collisions per step over the last 10 % of the run.
    late_collisions_per_step: f64,
    most_collisions_in_a_step: u64,
}

fn settle(scheme: CollisionScheme, count: usize, dt: f64, duration: f64) -> Settled {
    let properties = ParticleProperties::paper();
    let container = Container {
        width: 0.06,
        height: 0.25,
        axial: Axial::Closed,
    };
    let mut p = initial_particles(
        count,
        &properties,
        &container,
        InitialLayout::Random,
        1.0,
        7,
    )
    .unwrap();
    let settings = CollisionSettings {
        scheme,
        flight: Flight::KickDrift,
        collision_passes: std::env::var("PASSES")
            .map(|s| s.parse().unwrap())
            .unwrap_or(1),
        ..CollisionSettings::default()
    };
    let mut stepper = ParticleStepper::new(properties, container, settings, count);
    let start_energy = kinetic_energy(&p, &properties);
    let steps = (duration / dt).round() as usize;
    let (mut max_overlap, mut late, mut most) = (0.0f64, 0u64, 0u64);
    for s in 0..steps {
        let stats = stepper.step(
            &mut p,
            Forcing::Uniform { ax: 0.0, ay: -9.81 },
            dt,
            s as f64 * dt,
        );
        max_overlap = max_overlap.max(stats.max_overlap);
        if s >= steps - steps / 10 {
            late += stats.collisions();
            most = most.max(stats.collisions());
        }
        if s % (steps / 20) == 0 {
            eprintln!(
                "{scheme:?} t = {:.3} KE/KE0 = {:.3e} collisions {} overlap {:.2e}",
                s as f64 * dt,
                kinetic_energy(&p, &properties) / start_energy,
                stats.collisions(),
                stats.max_overlap
            );
        }
    }
    Settled {
        energy_ratio: kinetic_energy(&p, &properties) / start_energy,
        particles: p,
        max_overlap,
        late_collisions_per_step: late as f64 / (steps / 10) as f64,
        most_collisions_in_a_step: most,
    }
}

#[test]
fn explore() {
    let scheme = if std::env::var("ED").is_ok() {
        CollisionScheme::EventDriven
    } else {
        CollisionScheme::Simplified
    };
    let dt: f64 = std::env::var("DT").unwrap().parse().unwrap();
    let duration: f64 = std::env::var("DUR").unwrap().parse().unwrap();
    {
        let t0 = std::time::Instant::now();
        let s = settle(scheme, 1000, dt, duration);
        eprintln!("wall {:?}", t0.elapsed());
        let mut y = s.particles.y.clone();
        y.sort_by(f64::total_cmp);
        eprintln!(
            "{scheme:?}: KE ratio {:.3e}, overlap {:.3e}, late {:.1}/step, most {}, median y {:.4}, max y {:.4}, mean y {:.5}",
            s.energy_ratio,
            s.max_overlap,
            s.late_collisions_per_step,
            s.most_collisions_in_a_step,
            y[500],
            y[999],
            y.iter().sum::<f64>() / 1000.0
        );
    }
    let _ = D;
}

#[test]
fn debug_overlaps() {
    let s = settle(CollisionScheme::Simplified, 1000, 2e-5, 0.3);
    let p = &s.particles;
    let r = 0.5 * D;
    let outside = (0..p.len())
        .filter(|&k| p.y[k] < r - 1e-7 || p.x[k] < r - 1e-7 || p.x[k] > 0.06 - r + 1e-7)
        .count();
    let mut worst = (0.0, 0, 0);
    for a in 0..p.len() {
        for b in a + 1..p.len() {
            let dd = ((p.x[a] - p.x[b]).powi(2) + (p.y[a] - p.y[b]).powi(2)).sqrt();
            if D - dd > worst.0 {
                worst = (D - dd, a, b);
            }
        }
    }
    let min_y = p.y.iter().cloned().fold(f64::INFINITY, f64::min);
    eprintln!(
        "outside {outside}, min y {min_y}, worst pair overlap {:?} at {:?} {:?}",
        worst,
        (p.x[worst.1], p.y[worst.1]),
        (p.x[worst.2], p.y[worst.2])
    );
}
