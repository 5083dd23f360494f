//! Granular-only particle steps, one core, dt = 1e-5 s (task item 7).
//!
//! - `free_fall/*`: the peer load (docs/performance.md, "Peer codes"): lattice start,
//!   18 columns, velocity components uniform in +-0.5 m/s, free fall with collisions,
//!   periodic pipe W = 0.06 m, H = 0.9 m (N = 2700, 4500), H = 9 m (N = 45 000) or
//!   H = 200 m (N = 10^6, the particles per metre of N = 4500: the scale of issue 18).
//! - `dense_bed/*`: 4500 particles packed at rest on the floor of a closed box.
//! - `*/frictional_4500`: the same with friction mu = mu_w = 0.3 (beta0 = 0.33).
//! - `at_rest/*`: the box of 1000 particles (e = 0.9, W = 0.06 m, closed, 0.4 m
//!   high) settled from random positions at 1 m/s for 1 s under the contact solve
//!   (`contact_solve_1000`, with friction mu = mu_w = 0.5 `frictional_1000`, with the
//!   event-driven scheme `event_driven_1000`; islands sleep), then stepped at rest;
//!   `free_fall/*_1000` is the same 1000 particles' free fall (the peer load at N = 1000)
//!   in the same scheme, the yardstick of a step at rest.
//! - `free_fall/round_45240`, `round_452400`: the LIGGGHTS 3-D pipe load and ten times
//!   it; `free_fall/round_scale` (CPU-time mode only) times the two in alternation for
//!   the cost a sphere at ten times the load; `free_fall/round_threads` (timed mode
//!   only) steps the 45 240 on one thread and on `PLUGFLOW_BENCH_THREADS` (default 2)
//!   in alternation for the speed-up.
//!
//! Throughput is in particle-steps (elements) per second. Run with
//! `cargo bench --bench particles`.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use plugflow::collisions::{
    CollisionScheme, CollisionSettings, Forcing, ParticleStepper, RestingContacts,
};
use plugflow::parallel::Threads;
use plugflow::particles::{
    initial_particles, lattice_particles, Axial, Container, InitialLayout, ParticleProperties,
    Particles, Random,
};
use plugflow::pipe3d::{lattice, Forcing3, Pipe3, Settings3, Shape, Spheres, Stepper3};

const DT: f64 = 1e-5;
const GRAVITY: Forcing<'static> = Forcing::Uniform { ax: 0.0, ay: -9.81 };
const GRAVITY_3D: Forcing3<'static> = Forcing3::Uniform([0.0, -9.81, 0.0]);

fn settings(scheme: CollisionScheme) -> CollisionSettings {
    CollisionSettings {
        scheme,
        ..CollisionSettings::default()
    }
}

/// The paper's particles, with friction `mu` between them and at the walls.
fn rough(mu: f64) -> ParticleProperties {
    ParticleProperties {
        friction: mu,
        wall_friction: mu,
        ..ParticleProperties::paper()
    }
}

fn free_fall(count: usize, height: f64, scheme: CollisionScheme) -> (Particles, ParticleStepper) {
    free_fall_with(count, height, scheme, ParticleProperties::paper())
}

fn free_fall_with(
    count: usize,
    height: f64,
    scheme: CollisionScheme,
    properties: ParticleProperties,
) -> (Particles, ParticleStepper) {
    let container = Container {
        width: 0.06,
        height,
        axial: Axial::Periodic,
    };
    let particles = lattice_particles(count, &properties, &container, 18, 0.5, 2026).unwrap();
    let stepper = ParticleStepper::new(properties, container, settings(scheme), count);
    (particles, stepper)
}

fn dense_bed(count: usize, scheme: CollisionScheme) -> (Particles, ParticleStepper) {
    dense_bed_with(count, scheme, ParticleProperties::paper())
}

fn dense_bed_with(
    count: usize,
    scheme: CollisionScheme,
    properties: ParticleProperties,
) -> (Particles, ParticleStepper) {
    let container = Container {
        width: 0.06,
        height: 0.9,
        axial: Axial::Closed,
    };
    let particles = initial_particles(
        count,
        &properties,
        &container,
        InitialLayout::PackedBottom,
        0.0,
        1,
    )
    .unwrap();
    let stepper = ParticleStepper::new(properties, container, settings(scheme), count);
    (particles, stepper)
}

/// The box of 1000 settled from random for 1 s (see the module docs), with the contact
/// solve in `scheme` and friction `mu` between particles and at the walls.
fn at_rest(scheme: CollisionScheme, mu: f64) -> (Particles, ParticleStepper) {
    let properties = ParticleProperties {
        friction: mu,
        wall_friction: mu,
        ..ParticleProperties::paper()
    };
    let container = Container {
        width: 0.06,
        height: 0.4,
        axial: Axial::Closed,
    };
    let count = 1000;
    let mut particles = initial_particles(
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
        resting_contacts: RestingContacts::ContactSolve,
        ..CollisionSettings::default()
    };
    let mut stepper = ParticleStepper::new(properties, container, settings, count);
    let (start, steps) = (std::time::Instant::now(), (1.0 / DT) as u32);
    let mut sleeping = 0;
    for s in 0..steps {
        sleeping = stepper
            .step(&mut particles, GRAVITY, DT, s as f64 * DT)
            .sleeping;
    }
    eprintln!(
        "at_rest {scheme:?} mu {mu}: settled for 1 s in {:.1} s of wall time, {sleeping} of {count} asleep",
        start.elapsed().as_secs_f64()
    );
    (particles, stepper)
}

/// Set `PLUGFLOW_BENCH=<substring>` (or `<group/name>$` for exactly one) to build and
/// warm up only matching benchmarks
/// (criterion's own filter still runs every warm-up below).
fn selected(group: &str, name: &str) -> bool {
    let full = format!("{group}/{name}");
    std::env::var("PLUGFLOW_BENCH").map_or(true, |f| match f.strip_suffix('$') {
        Some(exact) => full == exact,
        None => full.contains(&f),
    })
}

/// A granular load the benches step: the slice's particles or the 3-D spheres.
trait Load {
    /// One step at `time`; returns its (collisions, overlapping pairs pushed).
    fn advance(&mut self, time: f64) -> (u64, u64);
    fn count(&self) -> usize;
    /// (storage, stepper) bytes per particle.
    fn bytes(&self) -> (f64, f64);
    /// Checksum of positions and velocities (in id order for the slice).
    fn checksum(&self) -> u64;
}

impl Load for (Particles, ParticleStepper) {
    fn advance(&mut self, time: f64) -> (u64, u64) {
        let stats = self.1.step(&mut self.0, GRAVITY, DT, time);
        (stats.collisions(), stats.separated_pairs)
    }
    fn count(&self) -> usize {
        self.0.len()
    }
    fn bytes(&self) -> (f64, f64) {
        (
            self.0.bytes_per_particle(),
            self.1.bytes_per_particle(self.0.len()),
        )
    }
    fn checksum(&self) -> u64 {
        // In id order, so that builds which reorder the slots can be compared.
        let p = &self.0;
        let mut by_id: Vec<usize> = (0..p.len()).collect();
        by_id.sort_unstable_by_key(|&k| p.id[k]);
        fold_bits([&p.x, &p.y, &p.vx, &p.vy], &by_id)
    }
}

impl Load for (Spheres, Stepper3) {
    fn advance(&mut self, time: f64) -> (u64, u64) {
        let stats = self.1.step(&mut self.0, GRAVITY_3D, DT, time);
        (
            stats.pair_collisions + stats.wall_collisions,
            stats.separated_pairs,
        )
    }
    fn count(&self) -> usize {
        self.0.len()
    }
    fn bytes(&self) -> (f64, f64) {
        let n = self.0.len();
        let own = 80.0;
        (own, self.1.bytes_per_particle(n) - own)
    }
    fn checksum(&self) -> u64 {
        // In id order: the stepper puts the slots in spatial order.
        let s = &self.0;
        fold_bits([&s.x, &s.y, &s.z, &s.vx, &s.vy, &s.vz], &s.slots_by_id())
    }
}

fn fold_bits<const N: usize>(fields: [&Vec<f64>; N], order: &[usize]) -> u64 {
    let mut checksum = 0u64;
    for v in fields {
        for &k in order {
            checksum = checksum.rotate_left(5) ^ v[k].to_bits();
        }
    }
    checksum
}

fn run<L: Load>(c: &mut Criterion, group: &str, name: &str, setup: impl FnOnce() -> L) {
    if !selected(group, name) {
        return;
    }
    let mut load = setup();
    let n = load.count();
    let mut time = 0.0;
    let (mut collisions, mut separated) = (0u64, 0u64);
    for _ in 0..1000 {
        let (c, s) = load.advance(time);
        collisions += c;
        separated += s;
        time += DT;
    }
    let (storage, stepper) = load.bytes();
    eprintln!(
        "{group}/{name}: {:.0} B/particle (storage {storage:.0} + stepper {stepper:.0}), {:.3} collisions and {:.3} overlapping pairs per particle-step in warm-up",
        storage + stepper,
        collisions as f64 / (1000 * n) as f64,
        separated as f64 / (1000 * n) as f64
    );
    if let Some(steps) = std::env::var("PLUGFLOW_BENCH_STEPS")
        .ok()
        .and_then(|s| s.parse::<u32>().ok())
    {
        cpu_timed(group, name, steps, &mut load, time);
        return;
    }
    let mut g = c.benchmark_group(group);
    g.throughput(Throughput::Elements(n as u64));
    g.sample_size(20);
    g.bench_function(name, |b| {
        b.iter(|| {
            let stats = load.advance(time);
            time += DT;
            stats
        })
    });
    g.finish();
}

/// `PLUGFLOW_BENCH_STEPS=<steps>`: instead of criterion, times `steps` steps in thread
/// CPU time (robust on a loaded machine) and prints a checksum of the final state, so
/// two builds can be checked bit-identical.
fn cpu_timed(group: &str, name: &str, steps: u32, load: &mut impl Load, mut time: f64) {
    let n = load.count();
    let start = thread_cpu_seconds();
    for _ in 0..steps {
        load.advance(time);
        time += DT;
    }
    let cpu = thread_cpu_seconds() - start;
    eprintln!(
        "{group}/{name}: {:.1} us CPU/step, {:.3e} particle-steps per CPU second, checksum {:016x}",
        1e6 * cpu / steps as f64,
        (n as f64 * steps as f64) / cpu,
        load.checksum()
    );
}

/// The LIGGGHTS pipe benchmark's load (`../shared/peers/in.liggghts_pipe3d`): a round
/// pipe W = 0.06 m, `height` long and periodic; spheres of 3 mm on a simple cubic lattice
/// of spacing W/18 within 0.0285 m of the axis from the bottom up to `top`, velocity
/// components uniform in +-0.5 m/s; e = 0.9 and mu = 0.3 for pairs and the wall.
fn round_free_fall(height: f64, top: f64) -> (Spheres, Stepper3) {
    let pipe = Pipe3 {
        shape: Shape::Round,
        width: 0.06,
        height,
        axial: Axial::Periodic,
    };
    let mut spheres = lattice(&pipe, 0.06 / 18.0, 0.0285, top, usize::MAX);
    spheres.give_uniform_velocities(0.5, &mut Random::new(1));
    let stepper = Stepper3::new(pipe, rough(0.3), Settings3::default());
    (spheres, stepper)
}

/// `PLUGFLOW_BENCH_STEPS=<steps>`, `PLUGFLOW_BENCH='<group>/<name>$'`: the cost a
/// sphere-step of the `large` load against the `small` one (ten times fewer), each
/// warmed up by 1000 steps, then timed in alternation in rounds of about a tenth of a
/// second (40 steps of the small, its first untimed as the large one has just left the
/// cache, then 4 of the large) so that the host's drift, which on a shared VM is
/// twofold within minutes, falls on both alike. `steps` of the small load in all, in
/// groups of ten rounds.
fn scale<L: Load>(group: &str, name: &str, small: impl FnOnce() -> L, large: impl FnOnce() -> L) {
    let Some(steps) = std::env::var("PLUGFLOW_BENCH_STEPS")
        .ok()
        .and_then(|s| s.parse::<u32>().ok())
    else {
        return; // a CPU-time measurement only
    };
    if !selected(group, name) {
        return;
    }
    let (mut small, mut large) = (small(), large());
    let (mut t_small, mut t_large) = (0.0, 0.0);
    for _ in 0..1000 {
        small.advance(t_small);
        large.advance(t_large);
        t_small += DT;
        t_large += DT;
    }
    let timed = |load: &mut L, time: &mut f64, steps: u32| {
        let start = thread_cpu_seconds();
        for _ in 0..steps {
            load.advance(*time);
            *time += DT;
        }
        thread_cpu_seconds() - start
    };
    let (ns, nl) = (small.count() as f64, large.count() as f64);
    // Groups of ten rounds: a group holds several list builds of each load (one every
    // 30-40 steps), a round of the large load's four steps mostly none.
    let mut groups = Vec::new();
    for _ in 0..(steps / 400).max(1) {
        let (mut a, mut b) = (0.0, 0.0);
        for _ in 0..10 {
            timed(&mut small, &mut t_small, 1);
            a += timed(&mut small, &mut t_small, 39) / (39.0 * ns);
            b += timed(&mut large, &mut t_large, 4) / (4.0 * nl);
        }
        groups.push((a / 10.0, b / 10.0));
    }
    let count = groups.len() as f64;
    let cpu_small = groups.iter().map(|g| g.0).sum::<f64>() / count;
    let cpu_large = groups.iter().map(|g| g.1).sum::<f64>() / count;
    let mut ratios: Vec<f64> = groups.iter().map(|g| g.1 / g.0).collect();
    ratios.sort_by(f64::total_cmp);
    eprintln!(
        "{group}/{name}: {:.1} ns a sphere-step at {ns} and {:.1} at {nl}: {:.3} the cost a sphere ({:.3}-{:.3} over {} groups of ten rounds); checksums {:016x} {:016x}",
        1e9 * cpu_small,
        1e9 * cpu_large,
        cpu_large / cpu_small,
        ratios[0],
        ratios[ratios.len() - 1],
        ratios.len(),
        small.checksum(),
        large.checksum()
    );
}

/// `PLUGFLOW_BENCH_STEPS=<steps>`, `PLUGFLOW_BENCH='free_fall/round_threads$'`: the
/// LIGGGHTS load stepped on one thread and, from the same start, on a pool of
/// `PLUGFLOW_BENCH_THREADS` (default 2), each warmed up by 1000 steps, then timed in
/// wall-clock time in alternation, 40 steps of each a round, `steps` of each in all in
/// groups of ten rounds: the speed-up, and both checksums (equal: the same numbers on
/// any thread count).
fn threads_speedup(group: &str, name: &str) {
    let Some(steps) = std::env::var("PLUGFLOW_BENCH_STEPS")
        .ok()
        .and_then(|s| s.parse::<u32>().ok())
    else {
        return; // a timed comparison only
    };
    if !selected(group, name) {
        return;
    }
    let count = std::env::var("PLUGFLOW_BENCH_THREADS")
        .ok()
        .and_then(|s| s.parse::<usize>().ok())
        .unwrap_or(2);
    let (mut one, mut many) = (round_free_fall(9.0, 0.65), round_free_fall(9.0, 0.65));
    many.1.set_threads(Threads::new(count).expect("threads"));
    let timed = |load: &mut (Spheres, Stepper3), time: &mut f64, steps: u32| {
        let start = std::time::Instant::now();
        for _ in 0..steps {
            load.advance(*time);
            *time += DT;
        }
        start.elapsed().as_secs_f64()
    };
    let (mut t_one, mut t_many) = (0.0, 0.0);
    timed(&mut one, &mut t_one, 1000);
    timed(&mut many, &mut t_many, 1000);
    let mut groups = Vec::new();
    for _ in 0..(steps / 400).max(1) {
        let (mut a, mut b) = (0.0, 0.0);
        for _ in 0..10 {
            a += timed(&mut one, &mut t_one, 40);
            b += timed(&mut many, &mut t_many, 40);
        }
        groups.push((a, b));
    }
    let (wall_one, wall_many) = groups
        .iter()
        .fold((0.0, 0.0), |(a, b), g| (a + g.0, b + g.1));
    let mut ratios: Vec<f64> = groups.iter().map(|g| g.0 / g.1).collect();
    ratios.sort_by(f64::total_cmp);
    let per_step = 1e6 / (groups.len() * 400) as f64;
    eprintln!(
        "{group}/{name}: {:.1} us/step on one thread, {:.1} on {count}: {:.3}x ({:.3}-{:.3} over {} groups of ten rounds); checksums {:016x} {:016x}",
        wall_one * per_step,
        wall_many * per_step,
        wall_one / wall_many,
        ratios[0],
        ratios[ratios.len() - 1],
        ratios.len(),
        one.checksum(),
        many.checksum()
    );
}

fn thread_cpu_seconds() -> f64 {
    let mut t = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: clock_gettime writes one timespec into `t`.
    unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut t) };
    t.tv_sec as f64 + 1e-9 * t.tv_nsec as f64
}

fn benches(c: &mut Criterion) {
    use CollisionScheme::{EventDriven, Simplified};
    run(c, "free_fall", "simplified_2700", || {
        free_fall(2700, 0.9, Simplified)
    });
    run(c, "free_fall", "simplified_4500", || {
        free_fall(4500, 0.9, Simplified)
    });
    run(c, "free_fall", "simplified_45000", || {
        free_fall(45_000, 9.0, Simplified)
    });
    // Issue 18, scale: 10^6 at the particles per metre of N = 4500 (5000 /m).
    run(c, "free_fall", "simplified_1000000", || {
        free_fall(1_000_000, 200.0, Simplified)
    });
    // Issue 16: the LIGGGHTS 3-D load (45 240 spheres in 9 m), and ten times as many.
    run(c, "free_fall", "round_45240", || round_free_fall(9.0, 0.65));
    run(c, "free_fall", "round_452400", || {
        round_free_fall(90.0, 6.5)
    });
    scale(
        "free_fall",
        "round_scale",
        || round_free_fall(9.0, 0.65),
        || round_free_fall(90.0, 6.5),
    );
    threads_speedup("free_fall", "round_threads");
    run(c, "dense_bed", "simplified_4500", || {
        dense_bed(4500, Simplified)
    });
    run(c, "free_fall", "event_driven_4500", || {
        free_fall(4500, 0.9, EventDriven)
    });
    run(c, "dense_bed", "event_driven_4500", || {
        dense_bed(4500, EventDriven)
    });
    run(c, "free_fall", "frictional_4500", || {
        free_fall_with(4500, 0.9, Simplified, rough(0.3))
    });
    run(c, "dense_bed", "frictional_4500", || {
        dense_bed_with(4500, Simplified, rough(0.3))
    });
    run(c, "free_fall", "event_driven_frictional_4500", || {
        free_fall_with(4500, 0.9, EventDriven, rough(0.3))
    });
    run(c, "free_fall", "simplified_1000", || {
        free_fall(1000, 0.9, Simplified)
    });
    run(c, "free_fall", "event_driven_1000", || {
        free_fall(1000, 0.9, EventDriven)
    });
    run(c, "at_rest", "contact_solve_1000", || {
        at_rest(Simplified, 0.0)
    });
    run(c, "at_rest", "frictional_1000", || at_rest(Simplified, 0.5));
    run(c, "at_rest", "event_driven_1000", || {
        at_rest(EventDriven, 0.0)
    });
}

criterion_group!(particle_benches, benches);
criterion_main!(particle_benches);
