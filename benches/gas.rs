//! One gas step (SIMPLER to tolerance 1e-8) on the paper's grid (6 x 45) and a 10x finer one
//! (60 x 450), dt = 1e-5 s, with a packed band (eps ~ 0.4) in dilute gas moving up at
//! 2 m/s and its implicit drag source. Run: `cargo bench --bench gas`.

use criterion::{criterion_group, criterion_main, Criterion};
use plugflow::coupling::drag::beta;
use plugflow::gas::{Drive, GasProperties, GasSolver, GasState, ParticleSource, SolverSettings};
use plugflow::grid::Grid;

const DIAMETER: f64 = 0.003;
const DT: f64 = 1e-5;
const BAND_SPEED: f64 = 2.0;

fn band(grid: &Grid, centre: f64) -> Vec<f64> {
    (0..grid.cell_count())
        .map(|c| {
            let y = (c / grid.nx) as f64 * grid.dy + 0.5 * grid.dy;
            let mut d = (y - centre).rem_euclid(grid.height);
            if d > 0.5 * grid.height {
                d -= grid.height;
            }
            1.0 - 0.6 * (-(d / 0.12).powi(4)).exp()
        })
        .collect()
}

fn source(grid: &Grid, voidage: &[f64], state: &GasState, gas: &GasProperties) -> ParticleSource {
    let mut s = ParticleSource::none(grid);
    let volume = grid.cell_volume();
    for j in 0..grid.ny {
        for i in 0..grid.nx {
            let k = grid.y_face(i, j);
            let eps = 0.5 * (voidage[grid.cell(i, grid.south(j))] + voidage[grid.cell(i, j)]);
            if eps < 0.999 {
                let kf = volume
                    * beta(
                        eps,
                        (state.v[k] - BAND_SPEED).abs(),
                        DIAMETER,
                        gas.density,
                        gas.viscosity,
                    );
                s.y_face_coefficient[k] = kf;
                s.y_face_momentum[k] = kf * BAND_SPEED;
            }
        }
    }
    s
}

fn bench_grid(c: &mut Criterion, name: &str, nx: usize, ny: usize, positions: usize) {
    let grid = Grid::new(nx, ny, 0.06, 0.9, DIAMETER);
    let gas = GasProperties::paper_air();
    let settings = SolverSettings {
        tolerance: 1e-8,
        max_outer_iterations: 50,
        max_linear_iterations: 500,
    };
    let mut solver = GasSolver::new(grid.clone(), gas, Drive::SuperficialVelocity(2.9), settings);
    // Band positions one step apart, visited back and forth so every step is a small move.
    let fields: Vec<Vec<f64>> = (0..positions)
        .map(|k| band(&grid, 0.3 + BAND_SPEED * DT * k as f64))
        .collect();
    let mut state = solver
        .initial_state(&fields[0], 2.9)
        .expect("initial state");
    for field in &fields[1..] {
        let s = source(&grid, field, &state, &gas);
        solver.step(&mut state, field, &s, DT).unwrap();
    }
    let sources: Vec<ParticleSource> = fields
        .iter()
        .map(|f| source(&grid, f, &state, &gas))
        .collect();
    let order: Vec<usize> = (0..positions).rev().chain(1..positions - 1).collect();
    let mut cursor = 0;
    let mut outer = 0usize;
    let mut linear = 0usize;
    let mut steps = 0usize;
    c.bench_function(name, |b| {
        b.iter(|| {
            let k = order[cursor];
            cursor = (cursor + 1) % order.len();
            let report = solver
                .step(&mut state, &fields[k], &sources[k], DT)
                .unwrap();
            outer += report.outer_iterations;
            linear += report.linear_iterations;
            steps += 1;
        })
    });
    println!(
        "{name}: mean {:.2} outer and {:.1} linear iterations per step",
        outer as f64 / steps as f64,
        linear as f64 / steps as f64
    );
}

fn gas_step(c: &mut Criterion) {
    bench_grid(c, "gas step 6x45", 6, 45, 100);
    bench_grid(c, "gas step 60x450", 60, 450, 10);
}

criterion_group!(benches, gas_step);
criterion_main!(benches);
