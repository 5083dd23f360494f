//! One gas step (SIMPLER to tolerance 1e-8) on the paper's grid (6 x 45) and a 10x finer one
//! (60 x 450), dt = 1e-5 s, with a packed band (eps ~ 0.4) in dilute gas moving steadily up
//! at 2 m/s and its implicit drag source. Each step's voidage and source are built in
//! criterion's untimed set-up; only `GasSolver::step` is timed. Run: `cargo bench --bench gas`.

use criterion::{criterion_group, criterion_main, BatchSize, Criterion};
use plugflow::coupling::drag::beta;
use plugflow::gas::{Drive, GasProperties, GasSolver, ParticleSource, SolverSettings};
use plugflow::grid::Grid;

const DIAMETER: f64 = 0.003;
const DT: f64 = 1e-5;
const BAND_SPEED: f64 = 2.0;
const SUPERFICIAL: f64 = 2.9;

/// Band of solids fraction up to 0.6 (eps 0.4) centred at `centre` [m], 1 far from it.
fn band(grid: &Grid, centre: f64, voidage: &mut [f64]) {
    for (c, eps) in voidage.iter_mut().enumerate() {
        let y = (c / grid.nx) as f64 * grid.dy + 0.5 * grid.dy;
        let mut d = (y - centre).rem_euclid(grid.height);
        if d > 0.5 * grid.height {
            d -= grid.height;
        }
        *eps = 1.0 - 0.6 * (-(d / 0.12).powi(4)).exp();
    }
}

/// Drag of particles moving at BAND_SPEED on gas at the interstitial speed U_g / eps.
fn source(grid: &Grid, voidage: &[f64], gas: &GasProperties, s: &mut ParticleSource) {
    s.clear();
    let volume = grid.cell_volume();
    for j in 0..grid.ny {
        for i in 0..grid.nx {
            let k = grid.y_face(i, j);
            let eps = 0.5 * (voidage[grid.cell(i, grid.south(j))] + voidage[grid.cell(i, j)]);
            if eps < 0.999 {
                let slip = (SUPERFICIAL / eps - BAND_SPEED).abs();
                let kf = volume * beta(eps, slip, DIAMETER, gas.density, gas.viscosity);
                s.y_face_coefficient[k] = kf;
                s.y_face_momentum[k] = kf * BAND_SPEED;
            }
        }
    }
}

fn bench_grid(c: &mut Criterion, name: &str, nx: usize, ny: usize) {
    let grid = Grid::new(nx, ny, 0.06, 0.9, DIAMETER);
    let gas = GasProperties::paper_air();
    let settings = SolverSettings {
        tolerance: 1e-8,
        max_outer_iterations: 50,
        max_linear_iterations: 500,
    };
    let mut solver = GasSolver::new(
        grid.clone(),
        gas,
        Drive::SuperficialVelocity(SUPERFICIAL),
        settings,
    );
    let mut voidage = vec![1.0; grid.cell_count()];
    let mut particles = ParticleSource::none(&grid);
    band(&grid, 0.3, &mut voidage);
    let mut state = solver.initial_state(&voidage, SUPERFICIAL).unwrap();
    let mut step = 0usize;
    let advance = |step: usize, voidage: &mut [f64], particles: &mut ParticleSource| {
        band(&grid, 0.3 + BAND_SPEED * DT * step as f64, voidage);
        source(&grid, voidage, &gas, particles);
    };
    // Start-up transient outside the measurement.
    for _ in 0..20 {
        step += 1;
        advance(step, &mut voidage, &mut particles);
        solver.step(&mut state, &voidage, &particles, DT).unwrap();
    }
    let (mut outer, mut linear, mut steps) = (0usize, 0usize, 0usize);
    c.bench_function(name, |b| {
        b.iter_batched_ref(
            || {
                step += 1;
                let mut inputs = (voidage.clone(), particles.clone());
                advance(step, &mut inputs.0, &mut inputs.1);
                inputs
            },
            |(voidage, particles)| {
                let report = solver.step(&mut state, voidage, particles, DT).unwrap();
                outer += report.outer_iterations;
                linear += report.linear_iterations;
                steps += 1;
            },
            BatchSize::SmallInput,
        )
    });
    println!(
        "{name}: mean {:.2} outer and {:.1} linear iterations per step over {steps} steps",
        outer as f64 / steps as f64,
        linear as f64 / steps as f64
    );
    // CPU time of the step alone (the machine may be shared, so wall time overstates it):
    // thread CPU time of `runs` set-ups plus steps, less that of the set-ups alone.
    if let Some(start) = thread_cpu_seconds() {
        let runs = if nx * ny > 1000 { 20 } else { 5000 };
        let mut inputs = (voidage.clone(), particles.clone());
        for _ in 0..runs {
            step += 1;
            advance(step, &mut inputs.0, &mut inputs.1);
            solver.step(&mut state, &inputs.0, &inputs.1, DT).unwrap();
        }
        let with_steps = thread_cpu_seconds().unwrap_or(start) - start;
        let start = thread_cpu_seconds().unwrap_or(0.0);
        for _ in 0..runs {
            step += 1;
            advance(step, &mut inputs.0, &mut inputs.1);
        }
        let set_up = thread_cpu_seconds().unwrap_or(start) - start;
        println!(
            "{name}: {:.1} us CPU per step (thread CPU time over {runs} steps, set-up subtracted)",
            1e6 * (with_steps - set_up) / runs as f64
        );
    }
}

/// CPU time of this thread [s] from /proc/thread-self/schedstat (Linux; None elsewhere).
fn thread_cpu_seconds() -> Option<f64> {
    let text = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    let nanoseconds: f64 = text.split_whitespace().next()?.parse().ok()?;
    Some(1e-9 * nanoseconds)
}

fn gas_step(c: &mut Criterion) {
    bench_grid(c, "gas step 6x45", 6, 45);
    bench_grid(c, "gas step 60x450", 60, 450);
}

criterion_group!(benches, gas_step);
criterion_main!(benches);
