//! The fused coupling kernels of a time step give the same numbers, bit for bit, as the
//! separate kernels they replace: one pass for the three stencils against the
//! per-stencil functions, and the one-pass exchange (interpolation, drag law, face sums)
//! against `interpolate_*`, the drag law and `accumulate` one after the other.

use plugflow::coupling::drag::DragLaw;
use plugflow::coupling::exchange::{
    drag_force, exchange_coefficient, particle_drag, GasFields, MomentumExchange,
};
use plugflow::coupling::interpolation::{
    cell_stencil, x_face_stencil, y_face_stencil, InterpolationWeights, WallTreatment,
};
use plugflow::grid::Grid;
use plugflow::particles::Random;

const D: f64 = 0.003;

fn paper_grid() -> Grid {
    Grid::new(6, 45, 0.06, 0.9, D)
}

/// Positions over the whole pipe (walls, faces and both sides of the seam included).
fn positions(grid: &Grid, n: usize, rng: &mut Random) -> (Vec<f64>, Vec<f64>) {
    let r = 0.5 * D;
    let mut x: Vec<f64> = (0..n).map(|_| rng.uniform(r, grid.width - r)).collect();
    let mut y: Vec<f64> = (0..n)
        .map(|_| rng.uniform(-0.02, grid.height + 0.02))
        .collect();
    // Some exactly on faces, cell centres and the seam.
    for k in (0..n).step_by(7) {
        x[k] = (k % (grid.nx + 1)) as f64 * grid.dx;
        y[k] = (k % (2 * grid.ny + 1)) as f64 * 0.5 * grid.dy;
    }
    x.iter_mut()
        .for_each(|xk| *xk = xk.clamp(r, grid.width - r));
    (x, y)
}

#[test]
fn one_pass_stencils_equal_the_per_stencil_functions() {
    let grid = paper_grid();
    let mut rng = Random::new(3);
    let (x, y) = positions(&grid, 4000, &mut rng);
    for wall in [WallTreatment::NoSlip, WallTreatment::Extrapolate] {
        let mut weights = InterpolationWeights::new(x.len(), wall);
        weights.update(&grid, &x, &y);
        for k in 0..x.len() {
            assert_eq!(weights.x_face()[k], x_face_stencil(&grid, x[k], y[k], wall));
            assert_eq!(weights.y_face()[k], y_face_stencil(&grid, x[k], y[k]));
            assert_eq!(weights.cell()[k], cell_stencil(&grid, x[k], y[k]));
        }
    }
}

#[test]
fn one_pass_exchange_equals_interpolation_drag_law_and_accumulate() {
    let grid = paper_grid();
    let mut rng = Random::new(11);
    let n = 3000;
    let (x, y) = positions(&grid, n, &mut rng);
    let vx: Vec<f64> = (0..n).map(|_| rng.uniform(-0.5, 0.5)).collect();
    let vy: Vec<f64> = (0..n).map(|_| rng.uniform(-3.0, 4.0)).collect();
    let mut u: Vec<f64> = (0..grid.x_face_count())
        .map(|_| rng.uniform(-0.3, 0.3))
        .collect();
    for j in 0..grid.ny {
        u[grid.x_face(0, j)] = 0.0;
        u[grid.x_face(grid.nx, j)] = 0.0;
    }
    let v: Vec<f64> = (0..grid.y_face_count())
        .map(|_| rng.uniform(0.0, 8.0))
        .collect();
    // Both sides of the Ergun / Wen-Yu switch at 0.8.
    let eps: Vec<f64> = (0..grid.cell_count())
        .map(|_| rng.uniform(0.4, 0.999))
        .collect();
    let (volume, rho, mu) = (std::f64::consts::PI * D.powi(3) / 6.0, 1.205, 1.8e-5);
    let coefficient_at = |e: f64, slip: f64| {
        exchange_coefficient(volume, DragLaw::ErgunWenYu.beta(e, slip, D, rho, mu), e)
    };

    let mut weights = InterpolationWeights::new(n, WallTreatment::NoSlip);
    weights.update(&grid, &x, &y);
    // Separately: gas at the particles, drag law, face sums.
    let (mut gu, mut gv, mut ge) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    weights.interpolate_x_face(&u, &mut gu);
    weights.interpolate_y_face(&v, &mut gv);
    weights.interpolate_cell(&eps, &mut ge);
    let separate: Vec<f64> = (0..n)
        .map(|k| {
            let (du, dv) = (gu[k] - vx[k], gv[k] - vy[k]);
            coefficient_at(ge[k], (du * du + dv * dv).sqrt())
        })
        .collect();
    let mut expected = MomentumExchange::new(&grid);
    expected.accumulate(&weights, &separate, &vx, &vy);

    let mut fused = MomentumExchange::new(&grid);
    let mut coefficient = vec![f64::NAN; n];
    let fields = GasFields {
        u: &u,
        v: &v,
        voidage: &eps,
    };
    fused.accumulate_at_slip(
        &weights,
        fields,
        (&vx, &vy),
        coefficient_at,
        &mut coefficient,
    );

    assert_eq!(coefficient, separate);
    assert_eq!(fused.x_face_coefficient(), expected.x_face_coefficient());
    assert_eq!(fused.x_face_momentum(), expected.x_face_momentum());
    assert_eq!(fused.y_face_coefficient(), expected.y_face_coefficient());
    assert_eq!(fused.y_face_momentum(), expected.y_face_momentum());

    // The per-particle drag of the force stage is `particle_drag`'s, particle by particle.
    let (mut fx, mut fy) = (vec![0.0; n], vec![0.0; n]);
    particle_drag(&weights, &coefficient, &u, &v, &vx, &vy, &mut fx, &mut fy);
    for k in 0..n {
        assert_eq!(
            fx[k],
            drag_force(&weights.x_face()[k], coefficient[k], &u, vx[k])
        );
        assert_eq!(
            fy[k],
            drag_force(&weights.y_face()[k], coefficient[k], &v, vy[k])
        );
    }
}
