//! The cyclic tridiagonal solver (Sherman-Morrison) against a dense Gaussian elimination
//! on a random diagonally dominant periodic system of the paper's axial size, 45.

// Dense Gaussian elimination reads best with index loops.
#![allow(clippy::needless_range_loop)]

use plugflow::gas::linear::{CyclicTridiagonal, FivePointSystem};

fn next(state: &mut u64) -> f64 {
    *state ^= *state << 13;
    *state ^= *state >> 7;
    *state ^= *state << 17;
    (*state >> 11) as f64 / (1u64 << 53) as f64
}

/// Dense solve with partial pivoting.
fn dense_solve(mut a: Vec<Vec<f64>>, mut b: Vec<f64>) -> Vec<f64> {
    let n = b.len();
    for col in 0..n {
        let pivot = (col..n)
            .max_by(|&i, &j| a[i][col].abs().total_cmp(&a[j][col].abs()))
            .unwrap();
        a.swap(col, pivot);
        b.swap(col, pivot);
        for row in col + 1..n {
            let f = a[row][col] / a[col][col];
            for k in col..n {
                a[row][k] -= f * a[col][k];
            }
            b[row] -= f * b[col];
        }
    }
    let mut x = vec![0.0; n];
    for row in (0..n).rev() {
        let s: f64 = (row + 1..n).map(|k| a[row][k] * x[k]).sum();
        x[row] = (b[row] - s) / a[row][row];
    }
    x
}

#[test]
fn cyclic_tdma_matches_a_dense_solve_to_1e_12() {
    let n = 45;
    let mut seed = 0x2545F4914F6CDD1D_u64;
    for _trial in 0..5 {
        let lower: Vec<f64> = (0..n).map(|_| -next(&mut seed)).collect();
        let upper: Vec<f64> = (0..n).map(|_| -next(&mut seed)).collect();
        let diagonal: Vec<f64> = (0..n)
            .map(|i| lower[i].abs() + upper[i].abs() + 0.01 + next(&mut seed))
            .collect();
        let rhs: Vec<f64> = (0..n).map(|_| next(&mut seed) - 0.5).collect();
        let mut dense = vec![vec![0.0; n]; n];
        for i in 0..n {
            dense[i][i] = diagonal[i];
            dense[i][(i + n - 1) % n] = lower[i];
            dense[i][(i + 1) % n] = upper[i];
        }
        let expected = dense_solve(dense, rhs.clone());
        let mut solver = CyclicTridiagonal::new(n);
        solver.factor(&lower, &diagonal, &upper);
        let mut x = rhs.clone();
        solver.solve_in_place(&mut x);
        let scale = expected.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
        let error = x
            .iter()
            .zip(&expected)
            .fold(0.0_f64, |m, (a, b)| m.max((a - b).abs()))
            / scale;
        assert!(error < 1e-12, "relative error {error:e}");
    }
}

#[test]
fn singular_periodic_neumann_system_converges_to_a_compatible_solution() {
    // The pressure system: a_P = sum a_nb (singular up to a constant), compatible source.
    let (nc, nr) = (6, 45);
    let mut system = FivePointSystem::new(nc, nr, true);
    let mut seed = 99_u64;
    for k in 0..nc * nr {
        let i = k % nc;
        system.a_e[k] = if i + 1 < nc {
            1.0 + next(&mut seed)
        } else {
            0.0
        };
        system.a_n[k] = 0.25 * (1.0 + next(&mut seed));
    }
    // Symmetric couplings: a_W(k) = a_E(k - 1), a_S(k) = a_N(row below).
    for k in 0..nc * nr {
        let (i, j) = (k % nc, k / nc);
        system.a_w[k] = if i > 0 { system.a_e[k - 1] } else { 0.0 };
        system.a_s[k] = system.a_n[((j + nr - 1) % nr) * nc + i];
        system.a_p[k] = system.a_e[k] + system.a_w[k] + system.a_n[k] + system.a_s[k];
    }
    let mut sum = 0.0;
    for k in 0..nc * nr {
        system.b[k] = next(&mut seed) - 0.5;
        sum += system.b[k];
    }
    let mean = sum / (nc * nr) as f64;
    for b in &mut system.b {
        *b -= mean;
    }
    let mut x = vec![0.0; nc * nr];
    let outcome = system.solve(&mut x, 1e-12, 200, true);
    println!("singular 6 x 45 system: {outcome:?}");
    assert!(outcome.converged && outcome.residual <= 1e-12);
}
