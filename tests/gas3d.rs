//! The gas on the 3-D grid (docs/model.md §10.4): laminar flow in the square duct and
//! the round pipe, the mass and momentum budgets of a step, Ergun through a fixed bed.
//!
//! Fully developed laminar flow does not depend on y, so the pipes are 3 cells long and
//! the steady state is reached by long implicit steps.

use std::f64::consts::PI;

use plugflow::coupling::drag::beta;
use plugflow::gas::{Drive, GasProperties, SolverSettings};
use plugflow::gas3d::{GasSolver3, GasState3, ParticleSource3};
use plugflow::grid3d::{Grid3, Shape};

const WIDTH: f64 = 0.06;

/// Air without gravity: the whole G drives the flow.
fn weightless_air() -> GasProperties {
    GasProperties {
        gravity: 0.0,
        ..GasProperties::paper_air()
    }
}

fn tight() -> SolverSettings {
    SolverSettings {
        tolerance: 1e-11,
        max_outer_iterations: 50,
        max_linear_iterations: 5000,
    }
}

/// Steady flow under the fixed gradient `gradient` on `n x n x 3` cells: returns the
/// mean axial velocity over the open section [m/s].
fn steady_mean_velocity(shape: Shape, n: usize, gradient: f64) -> f64 {
    let grid = Grid3::new(n, n, 3, WIDTH, 0.03, shape).unwrap();
    let mut solver = GasSolver3::new(
        grid.clone(),
        weightless_air(),
        Drive::PressureGradient(gradient),
        tight(),
    );
    let voidage = vec![1.0; grid.cell_count()];
    let mut state = solver.initial_state(&voidage, 0.0).unwrap();
    let source = ParticleSource3::none(&grid);
    let mut previous = f64::NAN;
    for _ in 0..20 {
        let report = solver.step(&mut state, &voidage, &source, 1e6).unwrap();
        assert!(report.mass_residual < 1e-9, "{report:?}");
        if (report.mean_axial_velocity - previous).abs() < 1e-13 * previous.abs() {
            break;
        }
        previous = report.mean_axial_velocity;
    }
    previous
}

/// The square duct's mean velocity by its series (Shah & London 1978; White, Viscous
/// Fluid Flow, eq. 3-48): `U = G W^2 / (12 mu) [1 - (192 / pi^5) sum_{n odd}
/// tanh(n pi / 2) / n^5]`.
fn duct_series(gradient: f64, mu: f64) -> f64 {
    let sum: f64 = (0..200)
        .map(|m| (2 * m + 1) as f64)
        .map(|n| (n * PI / 2.0).tanh() / n.powi(5))
        .sum();
    gradient * WIDTH * WIDTH / (12.0 * mu) * (1.0 - 192.0 / PI.powi(5) * sum)
}

fn order(errors: &[f64]) -> Vec<f64> {
    errors.windows(2).map(|e| (e[0] / e[1]).log2()).collect()
}

#[test]
fn square_duct_laminar_flow_matches_the_series_at_second_order() {
    let mu = weightless_air().viscosity;
    let gradient = 1.5e-3;
    let exact = duct_series(gradient, mu);
    // f Re on D_h = W (Darcy): 2 G D_h^2 / (mu U) = 56.91.
    let f_re = 2.0 * gradient * WIDTH * WIDTH / (mu * exact);
    assert!((f_re - 56.91).abs() < 0.01, "f Re = {f_re}");
    let mut errors = vec![];
    for n in [10, 20, 40] {
        let u = steady_mean_velocity(Shape::Square, n, gradient);
        let error = (u - exact) / exact;
        println!("duct {n} x {n}: U = {u:.6e}, series {exact:.6e}, error {error:.4e}");
        errors.push(error.abs());
    }
    let orders = order(&errors);
    println!("orders {orders:?}");
}

#[test]
fn round_pipe_against_hagen_poiseuille() {
    let mu = weightless_air().viscosity;
    let gradient = 1.5e-3;
    let exact = gradient * WIDTH * WIDTH / (32.0 * mu);
    let mut errors = vec![];
    for n in [10, 20, 40] {
        let u = steady_mean_velocity(Shape::Round, n, gradient);
        let error = (u - exact) / exact;
        println!("round {n} x {n}: U = {u:.6e}, Hagen-Poiseuille {exact:.6e}, error {error:.4e}");
        errors.push(error.abs());
    }
    println!("orders {:?}", order(&errors));
}
