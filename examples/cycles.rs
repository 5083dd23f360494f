//! One gas step (SIMPLER to tolerance 1e-8) on the paper's grid (6 x 45) and a 10x finer one
//! (60 x 450), dt = 1e-5 s, with a packed band (eps ~ 0.4) in dilute gas moving up at
//! 2 m/s and its implicit drag source. Run: `cargo bench --bench gas`.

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

fn run(nx: usize, ny: usize, positions: usize, steps: usize) {
    let grid = Grid::new(nx, ny, 0.06, 0.9, DIAMETER);
    let gas = GasProperties::paper_air();
    let settings = SolverSettings {
        tolerance: 1e-8,
        max_outer_iterations: 50,
        max_linear_iterations: 500,
    };
    let mut solver = GasSolver::new(grid.clone(), gas, Drive::SuperficialVelocity(2.9), settings);
    let fields: Vec<Vec<f64>> = (0..positions)
        .map(|k| band(&grid, 0.3 + BAND_SPEED * DT * k as f64))
        .collect();
    let mut state = solver.initial_state(&fields[0], 2.9).unwrap();
    let sources: Vec<ParticleSource> = fields
        .iter()
        .map(|f| source(&grid, f, &state, &gas))
        .collect();
    let order: Vec<usize> = (0..positions).chain((1..positions - 1).rev()).collect();
    let mut hist = [0usize; 8];
    for s in 0..steps {
        let k = order[s % order.len()];
        let r = solver
            .step(&mut state, &fields[k], &sources[k], DT)
            .unwrap();
        hist[r.outer_iterations.min(7)] += 1;
    }
    eprintln!("outer iteration histogram {hist:?}");
}
fn main() {
    let which: usize = std::env::args().nth(1).unwrap().parse().unwrap();
    if which == 0 {
        run(6, 45, 100, 20000)
    } else {
        run(60, 450, 10, 20)
    }
}
