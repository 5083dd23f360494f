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
    // Measured: 3.79e-2, 9.60e-3, 2.41e-3; orders 1.98, 1.99 (the half-cell wall is
    // second order, as the 2-D channel's 1 + 2/n^2).
    assert!(errors[1] < 0.01 && errors[2] < 0.003, "{errors:?}");
    for p in orders {
        assert!((1.9..2.1).contains(&p), "order {p}");
    }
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
    let orders = order(&errors);
    println!("orders {orders:?}");
    // Measured: 1.275e-1, 6.85e-2, 3.68e-2 (all too fast: the cut cells' wall is too
    // weak); orders 0.90, 0.90: first order.
    assert!(errors[0] > errors[1] && errors[1] > errors[2], "{errors:?}");
    assert!(errors[2] < 0.045, "{errors:?}");
    for p in orders {
        assert!((0.8..1.1).contains(&p), "order {p}");
    }
}

/// A smooth voidage field in (0.6, 0.9), varying across and along the pipe.
fn wavy_voidage(grid: &Grid3) -> Vec<f64> {
    let mut voidage = vec![1.0; grid.cell_count()];
    for j in 0..grid.ny {
        for k in 0..grid.nz {
            for i in 0..grid.nx {
                let [x, y, z] = grid.cell_centre(i, k, j);
                let phase = 2.0 * PI * (x / grid.width + 0.5 * z / grid.width + y / grid.height);
                voidage[grid.cell(i, k, j)] = 0.75 + 0.15 * phase.sin();
            }
        }
    }
    voidage
}

/// Conservative momentum form: over one step in which the superficial drive's target
/// rises from 0.5 to 0.6 m/s, through a non-uniform voidage, with gravity and drag,
/// `(sum rho eps_f v V_f - old) / dt = G sum eps_f V_f - rho g sum eps_f V_f + wall
/// shear + sum (M_f - K_f v_f) + sum eps_f A_f (p'_S - p'_N)`, and continuity holds.
#[test]
fn a_step_conserves_mass_and_axial_momentum() {
    for shape in [Shape::Square, Shape::Round] {
        let grid = Grid3::new(8, 8, 5, WIDTH, 0.05, shape).unwrap();
        let settings = SolverSettings {
            tolerance: 1e-12,
            ..tight()
        };
        let mut solver = GasSolver3::new(
            grid.clone(),
            GasProperties::paper_air(),
            Drive::SuperficialVelocity(0.5),
            settings,
        );
        let voidage = wavy_voidage(&grid);
        let mut state = solver.initial_state(&voidage, 0.3).unwrap();
        let mut source = ParticleSource3::none(&grid);
        for (n, eps) in voidage.iter().enumerate() {
            let k = 1e-4 * (1.0 - eps);
            source.y_face_coefficient[n] = k;
            source.y_face_momentum[n] = k * 0.2;
        }
        let dt = 1e-3;
        solver.step(&mut state, &voidage, &source, dt).unwrap();
        let before = solver.axial_momentum(&state.v);
        // A new target, so that the momentum changes over the step.
        solver.set_drive(Drive::SuperficialVelocity(0.6));
        let report = solver.step(&mut state, &voidage, &source, dt).unwrap();
        let rate = (solver.axial_momentum(&state.v) - before) / dt;
        let forces = solver.axial_forces(&state, &source);
        let budget = (rate - forces.total()).abs() / forces.driving.abs();
        println!(
            "{shape:?}: {report:?}\n  rate {rate:.6e} N, forces {forces:?}, budget {budget:.2e}"
        );
        assert!(report.mass_residual < 1e-10, "{report:?}");
        assert!((report.superficial_velocity - 0.6).abs() < 1e-12);
        assert!(budget < 1e-10, "{shape:?}: budget {budget:e}");
        assert_eq!(report.deferred_faces, 0);
    }
}

const DIAMETER: f64 = 0.003;

fn ergun(eps: f64, superficial: f64, gas: &GasProperties) -> f64 {
    let s = 1.0 - eps;
    150.0 * s * s * gas.viscosity * superficial / (eps.powi(3) * DIAMETER * DIAMETER)
        + 1.75 * s * gas.density * superficial * superficial / (eps.powi(3) * DIAMETER)
}

/// `K_f = V_f beta(eps_f, |u_f|)` on every face, the solid at rest (`M_f = 0`).
fn bed_source(
    solver: &GasSolver3,
    eps: f64,
    state: &GasState3,
    gas: &GasProperties,
) -> ParticleSource3 {
    let grid = solver.grid();
    let mut source = ParticleSource3::none(grid);
    let volume = grid.cell_volume();
    let k = |speed: f64| volume * beta(eps, speed.abs(), DIAMETER, gas.density, gas.viscosity);
    for (c, u) in source.x_face_coefficient.iter_mut().zip(&state.u) {
        *c = k(*u);
    }
    for (c, w) in source.z_face_coefficient.iter_mut().zip(&state.w) {
        *c = k(*w);
    }
    for (c, v) in source.y_face_coefficient.iter_mut().zip(&state.v) {
        *c = k(*v);
    }
    source
}

/// Gas through a frozen bed (docs/model.md §3.5): in model A the steady balance is
/// `eps G V = beta U / eps V + eps rho g V - wall`, so `G - rho g + wall / (eps V)` is
/// Ergun's `-dp/dy` at the superficial velocity U (the 2-D test's reference values).
#[test]
fn uniform_bed_pressure_gradient_is_ergun() {
    let gas = GasProperties::paper_air();
    let grid = Grid3::new(8, 8, 3, WIDTH, 0.03, Shape::Square).unwrap();
    for (eps, superficial, notes) in [(0.4, 0.5, 2491.2), (0.4, 1.0, 8277.3), (0.5, 0.5, 1002.9)] {
        assert!((ergun(eps, superficial, &gas) - notes).abs() < 0.05);
        let mut solver = GasSolver3::new(
            grid.clone(),
            gas,
            Drive::SuperficialVelocity(superficial),
            tight(),
        );
        let voidage = vec![eps; grid.cell_count()];
        let mut state = solver.initial_state(&voidage, superficial).unwrap();
        let mut previous = f64::NAN;
        for _ in 0..200 {
            let source = bed_source(&solver, eps, &state, &gas);
            let report = solver.step(&mut state, &voidage, &source, 1.0).unwrap();
            assert!((report.superficial_velocity - superficial).abs() < 1e-10 * superficial);
            if (report.driving_gradient - previous).abs() < 1e-12 * report.driving_gradient {
                break;
            }
            previous = report.driving_gradient;
        }
        let gas_volume = eps * grid.total_open_volume();
        let wall = solver.wall_shear_force(&state);
        let frictional = state.driving_gradient - gas.density * gas.gravity + wall / gas_volume;
        let exact = ergun(eps, superficial, &gas);
        let error = (frictional - exact).abs() / exact;
        println!(
            "eps {eps} U {superficial}: G = {:.4} Pa/m, G - rho g + wall/V = {frictional:.4} (Ergun {exact:.4}), error {error:.2e}, wall part {:.3e} Pa/m",
            state.driving_gradient,
            -wall / gas_volume
        );
        // Measured 9.3e-9, 3.5e-9, 3.7e-8: the rest is the slower gas at the walls,
        // through the inertial (Burke-Plummer) part of beta, which is not linear in |v|.
        assert!(error < 1e-6, "{error:e}");
    }
}

/// Gas in an inclined pipe holds its weight across by its pressure: `dp/dx = -rho_g
/// g_x`, no flow across (the sign of the u pressure coupling). A small axial flow sets
/// the velocity scale of the convergence test (gas exactly at rest has none).
#[test]
fn inclined_pipe_gas_holds_its_weight_across_by_its_pressure() {
    for shape in [Shape::Square, Shape::Round] {
        let grid = Grid3::new(6, 6, 3, WIDTH, 0.03, shape).unwrap();
        let gas = GasProperties {
            cross_gravity: 5.0,
            ..weightless_air()
        };
        let drive = Drive::SuperficialVelocity(0.01);
        let mut solver = GasSolver3::new(grid.clone(), gas, drive, SolverSettings::default());
        let voidage = vec![1.0; grid.cell_count()];
        let mut state = solver.initial_state(&voidage, 0.01).unwrap();
        let source = ParticleSource3::none(&grid);
        for _ in 0..3 {
            solver.step(&mut state, &voidage, &source, 10.0).unwrap();
        }
        let across = state
            .u
            .iter()
            .chain(&state.w)
            .fold(0.0f64, |m, x| m.max(x.abs()));
        // The default tolerance 1e-8 (the body force, not the flow, sets the linear
        // solves' scale here: 1e-11 stalls at about 2e-10).
        assert!(across < 1e-9, "{shape:?}: {across:e} m/s");
        let (i, k, j) = (2, 3, 1);
        let gradient =
            (state.pressure[grid.cell(i + 1, k, j)] - state.pressure[grid.cell(i, k, j)]) / grid.dx;
        let error = (gradient + gas.density * 5.0).abs() / (gas.density * 5.0);
        println!("{shape:?}: across {across:e} m/s, dp/dx error {error:e}");
        assert!(error < 1e-8, "{shape:?}: dp/dx = {gradient}");
    }
}
