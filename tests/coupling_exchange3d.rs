//! The 3-D interpolation weights and momentum exchange (issue 16, "drag laws,
//! interpolation weights (trilinear) and the equal-and-opposite exchange as in 2-D").

use plugflow::coupling::exchange3d::{GasFields3, MomentumExchange3};
use plugflow::coupling::interpolation3d::{stencils, InterpolationWeights3};
use plugflow::grid3d::{Grid3, Shape};
use plugflow::particles::Random;
use plugflow::pipe3d::Pipe3;

fn spheres_in(pipe: &Pipe3, count: usize, seed: u64) -> [Vec<f64>; 3] {
    let r = 0.0015;
    let mut random = Random::new(seed);
    let [mut x, mut y, mut z] = [Vec::new(), Vec::new(), Vec::new()];
    while x.len() < count {
        let (a, b) = (
            random.uniform(r, pipe.width - r),
            random.uniform(r, pipe.width - r),
        );
        if pipe.holds(r, a, b, 0.0) {
            x.push(a);
            z.push(b);
            y.push(random.uniform(0.0, pipe.height));
        }
    }
    [x, y, z]
}

fn pipe(shape: Shape) -> Pipe3 {
    Pipe3 {
        shape,
        width: 0.06,
        height: 0.9,
        axial: plugflow::particles::Axial::Periodic,
    }
}

#[test]
fn every_stencil_sums_to_one_anywhere_in_either_pipe() {
    for shape in [Shape::Square, Shape::Round] {
        let grid = Grid3::new(6, 6, 45, 0.06, 0.9, shape).unwrap();
        let [x, y, z] = spheres_in(&pipe(shape), 5000, 3);
        for k in 0..x.len() {
            let s = stencils(&grid, x[k], y[k], z[k]);
            for stencil in [s.x_face, s.z_face, s.y_face, s.cell] {
                let sum: f64 = stencil.weight.iter().sum();
                assert!((sum - 1.0).abs() < 1e-14, "{shape:?}: {sum}");
                assert!(stencil.weight.iter().all(|&w| w >= 0.0));
            }
        }
    }
}

#[test]
fn a_linear_field_is_interpolated_exactly_away_from_the_walls() {
    // f = 2 + 3 x - 5 y + 7 z at each node; spheres at least half a cell from the walls
    // and one cell from the seam (where a linear field in y is not periodic).
    let grid = Grid3::new(6, 6, 45, 0.06, 0.9, Shape::Square).unwrap();
    let f = |p: [f64; 3]| 2.0 + 3.0 * p[0] - 5.0 * p[1] + 7.0 * p[2];
    let (dx, dy, dz) = (grid.dx, grid.dy, grid.dz);
    let mut cell = vec![0.0; grid.cell_count()];
    let mut xf = vec![0.0; grid.x_face_count()];
    let mut zf = vec![0.0; grid.z_face_count()];
    let mut yf = vec![0.0; grid.y_face_count()];
    for j in 0..grid.ny {
        for k in 0..=grid.nz {
            for i in 0..=grid.nx {
                let (xi, zk, yj) = (i as f64 * dx, k as f64 * dz, j as f64 * dy);
                let (xc, zc, yc) = (xi + 0.5 * dx, zk + 0.5 * dz, yj + 0.5 * dy);
                if i < grid.nx && k < grid.nz {
                    cell[grid.cell(i, k, j)] = f([xc, yc, zc]);
                    yf[grid.y_face(i, k, j)] = f([xc, yj, zc]);
                }
                if k < grid.nz {
                    xf[grid.x_face(i, k, j)] = f([xi, yc, zc]);
                }
                if i < grid.nx {
                    zf[grid.z_face(i, k, j)] = f([xc, yc, zk]);
                }
            }
        }
    }
    let mut random = Random::new(8);
    for _ in 0..2000 {
        let p = [
            random.uniform(0.5 * dx, 0.06 - 0.5 * dx),
            random.uniform(dy, 0.9 - dy),
            random.uniform(0.5 * dz, 0.06 - 0.5 * dz),
        ];
        let s = stencils(&grid, p[0], p[1], p[2]);
        for (stencil, field) in [
            (s.cell, &cell),
            (s.x_face, &xf),
            (s.z_face, &zf),
            (s.y_face, &yf),
        ] {
            assert!((stencil.apply(field) - f(p)).abs() < 1e-12, "{p:?}");
        }
    }
}

#[test]
fn the_gas_loses_exactly_the_momentum_the_spheres_gain() {
    // Random gas velocities and voidage, 4000 spheres with random velocities, a drag
    // coefficient depending on voidage and slip: sum_k F_k = sum_f -(force on gas).
    for shape in [Shape::Square, Shape::Round] {
        let grid = Grid3::new(6, 6, 45, 0.06, 0.9, shape).unwrap();
        let [x, y, z] = spheres_in(&pipe(shape), 4000, 4);
        let n = x.len();
        let mut random = Random::new(5);
        let mut field = |count: usize, low: f64, high: f64| -> Vec<f64> {
            (0..count).map(|_| random.uniform(low, high)).collect()
        };
        let (u, w, v) = (
            field(grid.x_face_count(), -0.5, 0.5),
            field(grid.z_face_count(), -0.5, 0.5),
            field(grid.y_face_count(), 1.0, 4.0),
        );
        let voidage = field(grid.cell_count(), 0.4, 1.0);
        let (vx, vy, vz) = (
            field(n, -1.0, 1.0),
            field(n, -1.0, 3.0),
            field(n, -1.0, 1.0),
        );
        let mut weights = InterpolationWeights3::default();
        weights.update(&grid, &x, &y, &z);
        let mut exchange = MomentumExchange3::new(&grid);
        let gas = GasFields3 {
            u: &u,
            w: &w,
            v: &v,
            voidage: &voidage,
        };
        let law = |eps: f64, slip: f64| 1e-4 * (1.0 + slip) / eps.powf(2.65);
        exchange.accumulate_at_slip(&weights, gas, (&vx, &vy, &vz), law);
        let mut drag = vec![[0.0; 3]; n];
        exchange.drag(&weights, gas, (&vx, &vy, &vz), &mut drag);
        let on_spheres: [f64; 3] = std::array::from_fn(|i| drag.iter().map(|f| f[i]).sum());
        let on_gas = [
            exchange.x_faces.force_on_gas(&u),
            exchange.y_faces.force_on_gas(&v),
            exchange.z_faces.force_on_gas(&w),
        ];
        let scale: f64 = drag.iter().map(|f| f[1].abs()).sum();
        for i in 0..3 {
            assert!(
                (on_spheres[i] + on_gas[i]).abs() < 1e-12 * scale,
                "{shape:?} component {i}: {} against {}",
                on_spheres[i],
                on_gas[i]
            );
        }
        assert!(
            on_spheres[1].abs() > 1e-3 * scale,
            "a net axial drag to balance"
        );
    }
}
