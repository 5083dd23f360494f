//! Interpolation weights between particles and the staggered grid: bilinear stencils
//! that reproduce linear fields exactly, sum to one, and wrap across the periodic seam.

use plugflow::coupling::interpolation::{
    cell_stencil, pressure_gradient_at_cells, x_face_stencil, y_face_stencil, InterpolationWeights,
    Stencil, WallTreatment,
};
use plugflow::grid::Grid;

fn paper_grid() -> Grid {
    Grid::new(6, 45, 0.06, 0.9, 0.003)
}

/// Small deterministic generator (xorshift64*), uniform in [0, 1).
struct Random(u64);
impl Random {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// The linear test field `f(x, y) = a + b x + c y`.
fn f(x: f64, y: f64) -> f64 {
    1.7 - 23.0 * x + 4.5 * y
}

/// `f` sampled on the x-faces, y-faces and cell centres.
fn linear_fields(grid: &Grid) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let mut u = vec![0.0; grid.x_face_count()];
    let mut v = vec![0.0; grid.y_face_count()];
    let mut c = vec![0.0; grid.cell_count()];
    for j in 0..grid.ny {
        for i in 0..=grid.nx {
            u[grid.x_face(i, j)] = f(i as f64 * grid.dx, (j as f64 + 0.5) * grid.dy);
        }
        for i in 0..grid.nx {
            v[grid.y_face(i, j)] = f((i as f64 + 0.5) * grid.dx, j as f64 * grid.dy);
            c[grid.cell(i, j)] = f((i as f64 + 0.5) * grid.dx, (j as f64 + 0.5) * grid.dy);
        }
    }
    (u, v, c)
}

#[test]
fn linear_fields_are_reproduced_exactly_away_from_walls_and_seam() {
    let grid = paper_grid();
    let (u, v, c) = linear_fields(&grid);
    let mut rng = Random(0x1234_5678);
    let mut worst: f64 = 0.0;
    for _ in 0..2000 {
        // x in [dx/2, W - dx/2] (cell-centred nodes on both sides), y in [dy/2, H - dy].
        let x = grid.dx * (0.5 + (grid.nx - 1) as f64 * rng.next());
        let y = grid.dy * (0.5 + (grid.ny as f64 - 1.5) * rng.next());
        let exact = f(x, y);
        for value in [
            x_face_stencil(&grid, x, y, WallTreatment::NoSlip).apply(&u),
            y_face_stencil(&grid, x, y).apply(&v),
            cell_stencil(&grid, x, y).apply(&c),
        ] {
            worst = worst.max((value - exact).abs());
        }
    }
    assert!(worst < 1e-13, "largest error {worst}");
}

#[test]
fn u_stencil_is_linear_up_to_the_walls() {
    // x-faces include the walls, so a linear u is exact for any x in [0, W].
    let grid = paper_grid();
    let (u, _, _) = linear_fields(&grid);
    for x in [0.0, 0.0015, 0.004, 0.0585, 0.06] {
        let value = x_face_stencil(&grid, x, 0.33, WallTreatment::NoSlip).apply(&u);
        assert!((value - f(x, 0.33)).abs() < 1e-13, "x = {x}");
    }
}

fn check_sum(stencil: &Stencil) {
    let sum: f64 = stencil.weight.iter().sum();
    assert!((sum - 1.0).abs() <= 4.0 * f64::EPSILON, "sum {sum}");
    assert!(stencil.weight.iter().all(|&w| (0.0..=1.0).contains(&w)));
}

#[test]
fn weights_sum_to_one_everywhere() {
    let grid = paper_grid();
    let mut rng = Random(42);
    let n = 5000;
    let x: Vec<f64> = (0..n).map(|_| 0.0015 + 0.057 * rng.next()).collect();
    let y: Vec<f64> = (0..n).map(|_| 0.9 * rng.next()).collect();
    for wall in [WallTreatment::NoSlip, WallTreatment::Extrapolate] {
        let mut weights = InterpolationWeights::new(n, wall);
        weights.update(&grid, &x, &y);
        assert_eq!(weights.len(), n);
        for k in 0..n {
            check_sum(&weights.x_face()[k]);
            check_sum(&weights.y_face()[k]);
            check_sum(&weights.cell()[k]);
        }
    }
}

#[test]
fn periodic_seam_wraps_to_top_row() {
    let grid = paper_grid();
    // u nodes sit at y = (j + 1/2) dy: a particle at y = dy/4 lies between row ny-1
    // (at -dy/2) and row 0 (at dy/2), weights 1/4 and 3/4 (times the x weights).
    let s = x_face_stencil(&grid, 0.02, 0.25 * grid.dy, WallTreatment::NoSlip);
    assert_eq!(
        s.index,
        [
            grid.x_face(2, 44),
            grid.x_face(3, 44),
            grid.x_face(2, 0),
            grid.x_face(3, 0)
        ]
    );
    assert!((s.weight[0] - 0.25).abs() < 1e-15 && (s.weight[2] - 0.75).abs() < 1e-15);
    // v node row 0 sits on the seam: a particle at y = H - dy/4 gets 3/4 of it.
    let s = y_face_stencil(&grid, 0.035, grid.height - 0.25 * grid.dy);
    assert_eq!(s.index[2], grid.y_face(3, 0));
    assert!((s.weight[2] - 0.75).abs() < 1e-12);

    // Translation invariance across the seam: a field shifted by m rows, seen by a
    // particle shifted by m dy, gives the same value (to round-off).
    let mut rng = Random(7);
    let cells: Vec<f64> = (0..grid.cell_count()).map(|_| rng.next()).collect();
    let faces: Vec<f64> = (0..grid.y_face_count()).map(|_| rng.next()).collect();
    let m = 20;
    let shift = |field: &[f64]| -> Vec<f64> {
        let mut out = vec![0.0; field.len()];
        for j in 0..grid.ny {
            for i in 0..grid.nx {
                out[grid.cell(i, j)] = field[grid.cell(i, (j + m) % grid.ny)];
            }
        }
        out
    };
    let (shifted_cells, shifted_faces) = (shift(&cells), shift(&faces));
    for y in [0.0, 0.003, 0.0101, 0.8999, 0.895, 0.885] {
        let x = 0.0213;
        let moved = y + m as f64 * grid.dy;
        let a = cell_stencil(&grid, x, y).apply(&shifted_cells);
        let b = cell_stencil(&grid, x, moved).apply(&cells);
        assert!((a - b).abs() < 1e-12, "cells at y = {y}");
        let a = y_face_stencil(&grid, x, y).apply(&shifted_faces);
        let b = y_face_stencil(&grid, x, moved).apply(&faces);
        assert!((a - b).abs() < 1e-12, "v at y = {y}");
    }
}

#[test]
fn wall_treatment_next_to_the_walls() {
    let grid = paper_grid();
    // v and cell values: constant extrapolation in the half cell by the wall.
    let s = y_face_stencil(&grid, 0.002, 0.3);
    assert!(s.index.iter().all(|&f| f % grid.nx == 0), "column 0 only");
    let s = cell_stencil(&grid, 0.0585, 0.3);
    assert!(s.index.iter().all(|&c| c % grid.nx == grid.nx - 1));
    // u, no-slip: the wall face takes weight (1 - x/dx), u = 0 there.
    let s = x_face_stencil(&grid, 0.0025, 0.31, WallTreatment::NoSlip);
    let on_wall: f64 = (0..4)
        .filter(|&q| s.index[q].is_multiple_of(grid.nx + 1))
        .map(|q| s.weight[q])
        .sum();
    assert!((on_wall - 0.75).abs() < 1e-14);
    // u, extrapolated: no weight on either wall face.
    for x in [0.0025, 0.0575] {
        let s = x_face_stencil(&grid, x, 0.31, WallTreatment::Extrapolate);
        let row = grid.nx + 1;
        assert!(s.index.iter().all(|&f| f % row != 0 && f % row != grid.nx));
        check_sum(&s);
    }
}

#[test]
fn workspace_interpolates_all_particles() {
    let grid = paper_grid();
    let (u, v, c) = linear_fields(&grid);
    let x = [0.013, 0.027, 0.041];
    let y = [0.2, 0.55, 0.71];
    let mut weights = InterpolationWeights::new(3, WallTreatment::NoSlip);
    weights.update(&grid, &x, &y);
    let mut out = [0.0; 3];
    for (field, apply) in [
        (
            &u,
            InterpolationWeights::interpolate_x_face as fn(&_, &[f64], &mut [f64]),
        ),
        (&v, InterpolationWeights::interpolate_y_face),
        (&c, InterpolationWeights::interpolate_cell),
    ] {
        apply(&weights, field, &mut out);
        for k in 0..3 {
            assert!((out[k] - f(x[k], y[k])).abs() < 1e-13);
        }
    }
}

#[test]
fn pressure_gradient_is_exact_for_linear_and_periodic_for_seam() {
    let grid = paper_grid();
    // p = 3 + 120 x (linear across, uniform along): exact gradient in every column.
    let mut p = vec![0.0; grid.cell_count()];
    for j in 0..grid.ny {
        for i in 0..grid.nx {
            p[grid.cell(i, j)] = 3.0 + 120.0 * (i as f64 + 0.5) * grid.dx;
        }
    }
    let (mut gx, mut gy) = (vec![0.0; p.len()], vec![0.0; p.len()]);
    pressure_gradient_at_cells(&grid, &p, &mut gx, &mut gy);
    assert!(gx.iter().all(|g| (g - 120.0).abs() < 1e-9));
    assert!(gy.iter().all(|g| g.abs() < 1e-12));
    // p' = cos(2 pi y / H): central difference across the seam equals the formula
    // -sin(2 pi y/H) sin(2 pi dy/H) / dy at every row, the seam rows included.
    let k = 2.0 * std::f64::consts::PI / grid.height;
    for j in 0..grid.ny {
        for i in 0..grid.nx {
            p[grid.cell(i, j)] = (k * (j as f64 + 0.5) * grid.dy).cos();
        }
    }
    pressure_gradient_at_cells(&grid, &p, &mut gx, &mut gy);
    for j in [0, 1, 22, 44] {
        let y = (j as f64 + 0.5) * grid.dy;
        let expected = -(k * y).sin() * (k * grid.dy).sin() / grid.dy;
        assert!((gy[grid.cell(3, j)] - expected).abs() < 1e-12, "row {j}");
    }
}
