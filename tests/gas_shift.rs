//! Translation invariance along the periodic pipe: a voidage field (and particle source)
//! shifted by whole cells in y must give the same gas solution, shifted. Breaks if any
//! index wraps wrongly across y = 0 = H or the block correction favours a row.

mod gas_support;

use gas_support::{band_voidage, moving_bed_source, DIAMETER};
use plugflow::gas::{Drive, GasProperties, GasSolver, GasState, ParticleSource, SolverSettings};
use plugflow::grid::Grid;

fn run(grid: &Grid, centre: f64, steps: usize) -> (GasState, GasSolver) {
    let gas = GasProperties::paper_air();
    let settings = SolverSettings {
        tolerance: 1e-10,
        max_outer_iterations: 50,
        max_linear_iterations: 300,
    };
    let mut solver = GasSolver::new(grid.clone(), gas, Drive::SuperficialVelocity(2.9), settings);
    let mut voidage = vec![0.0; grid.cell_count()];
    band_voidage(grid, centre, &mut voidage);
    let mut state = solver.initial_state(&voidage, 2.9).expect("initial state");
    let mut source = ParticleSource::none(grid);
    let dt = 1e-4;
    for step in 1..=steps {
        band_voidage(grid, centre + 2.0 * dt * step as f64, &mut voidage);
        moving_bed_source(grid, &voidage, &state, &gas, 2.0, &mut source);
        solver
            .step(&mut state, &voidage, &source, dt)
            .expect("gas step");
    }
    (state, solver)
}

#[test]
fn whole_cell_shift_of_the_voidage_shifts_the_solution() {
    let grid = Grid::new(6, 45, 0.06, 0.9, DIAMETER);
    let shift = 17; // rows
    let (a, _) = run(&grid, 0.25, 20);
    let (b, _) = run(&grid, 0.25 + shift as f64 * grid.dy, 20);
    let speed = a.v.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
    let pressure_scale = a.pressure.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
    let (mut dv, mut du, mut dp) = (0.0_f64, 0.0_f64, 0.0_f64);
    for j in 0..grid.ny {
        let js = (j + shift) % grid.ny;
        for i in 0..grid.nx {
            dv = dv.max((a.v[grid.y_face(i, j)] - b.v[grid.y_face(i, js)]).abs());
            dp = dp.max((a.pressure[grid.cell(i, j)] - b.pressure[grid.cell(i, js)]).abs());
        }
        for i in 0..=grid.nx {
            du = du.max((a.u[grid.x_face(i, j)] - b.u[grid.x_face(i, js)]).abs());
        }
    }
    println!("max differences: v {:.2e}, u {:.2e} (of max |v| {speed:.3}), p' {:.2e} (of {pressure_scale:.2} Pa); G {} vs {}", dv, du, dp, a.driving_gradient, b.driving_gradient);
    // Same equations, different sweep order relative to the field: agreement to the
    // solver tolerance (1e-10 of the velocity scale), not to round-off.
    assert!(dv <= 1e-8 * speed && du <= 1e-8 * speed);
    assert!(dp <= 1e-8 * pressure_scale);
    assert!((a.driving_gradient - b.driving_gradient).abs() <= 1e-8 * a.driving_gradient.abs());
}
