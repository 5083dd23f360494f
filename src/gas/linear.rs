//! Line solvers for the five-point systems of the staggered grid.
//!
//! Every system has the Patankar form (Patankar 1980, §4.2)
//!
//! ```text
//!   a_P x_P = a_E x_E + a_W x_W + a_N x_N + a_S x_S + b
//! ```
//!
//! on `columns x rows` unknowns, bounded across x (`a_W = 0` in the first column,
//! `a_E = 0` in the last: the walls) and periodic along y (row `rows - 1` is the south
//! neighbour of row `0`). Index `row * columns + column`, as in [`crate::grid`].
//!
//! One iteration = an additive block correction of the row sums (Patankar 1980,
//! §7.2-1: it removes the long axial waves that line sweeps damp slowly), a sweep of
//! x-lines (TDMA) and a sweep of y-lines (cyclic TDMA, Sherman-Morrison as in Numerical
//! Recipes §2.7 `cyclic`), each in zebra order (even lines, then odd) so that the
//! independent recurrences of one colour run interleaved instead of one latency-bound
//! line after another. The factors of every line are computed once per matrix, so
//! one iteration costs about 20 flops per unknown. Strongly diagonally dominant systems
//! (the momentum equations at small dt) are solved by point Jacobi instead.

use crate::grid::{row, row_mut, update_each};

/// Systems with `sum a_nb / a_P` below this everywhere are solved by point
/// Jacobi (each sweep cuts the error by about that ratio) instead of line sweeps.
const POINT_ITERATION_RATIO: f64 = 0.1;

/// An iteration of x-lines and block correction that leaves more than this fraction of
/// the residual brings in the y-line sweep for the rest of the solve.
const SLOW_ITERATION: f64 = 0.1;

/// Folds `f(k)`, `k` in `0..n`, into four lanes by `step`, `k` going to lane `k % 4` (the
/// tail to lane 0): one chain of dependent maxima or additions waits ~4 cycles on each
/// value, four chains overlap (LLVM keeps the order of float operations, so it does not
/// vectorize such chains itself). `f` is called once per `k`, in increasing order.
#[inline(always)]
fn fold_in_lanes<T: Copy>(
    n: usize,
    zero: T,
    mut f: impl FnMut(usize) -> T,
    mut step: impl FnMut(&mut T, T),
) -> [T; 4] {
    let mut lanes = [zero; 4];
    let body = n - n % 4;
    let mut k = 0;
    while k < body {
        // SAFETY: k is a multiple of 4 below body = n - n % 4, so k + 3 < n. Told so,
        // the optimiser drops the bounds checks of f's indexing (callers cut their
        // slices to n): 5 % fewer instructions in a gas step than with none.
        unsafe { std::hint::assert_unchecked(k + 3 < n) };
        step(&mut lanes[0], f(k));
        step(&mut lanes[1], f(k + 1));
        step(&mut lanes[2], f(k + 2));
        step(&mut lanes[3], f(k + 3));
        k += 4;
    }
    for k in body..n {
        step(&mut lanes[0], f(k));
    }
    lanes
}

/// `lane = max(lane, value)` for lanes that start at 0: `if value > lane` is `f64::max`
/// here (a lane never holds NaN, and NaN compares false) in one instruction instead of
/// a NaN-checking sequence.
#[inline(always)]
fn raise(lane: &mut f64, value: f64) {
    if value > *lane {
        *lane = value;
    }
}

/// `max f(k)` over `k` in `0..n` (0 if `n = 0`; NaN skipped, as by `f64::max`), in four
/// running maxima ([`fold_in_lanes`]). The maximum is exact, so the grouping does not
/// change it.
#[inline(always)]
pub(crate) fn largest_by_lanes(n: usize, f: impl FnMut(usize) -> f64) -> f64 {
    let [a, b, c, d] = fold_in_lanes(n, 0.0, f, raise);
    a.max(b).max(c.max(d))
}

/// [`largest_by_lanes`] of the two values `f(k)` returns, in one pass.
#[inline(always)]
pub(crate) fn largest_pair_by_lanes(n: usize, f: impl FnMut(usize) -> (f64, f64)) -> (f64, f64) {
    let step = |lane: &mut (f64, f64), (first, second): (f64, f64)| {
        raise(&mut lane.0, first);
        raise(&mut lane.1, second);
    };
    let [a, b, c, d] = fold_in_lanes(n, (0.0, 0.0), f, step);
    (
        a.0.max(b.0).max(c.0.max(d.0)),
        a.1.max(b.1).max(c.1.max(d.1)),
    )
}

/// `sum f(k)` over `k` in `0..n` in four running sums ([`fold_in_lanes`]), added
/// pairwise at the end. The grouping changes the sum only by round-off, the same on
/// every run.
#[inline(always)]
pub(crate) fn sum_by_lanes(n: usize, f: impl FnMut(usize) -> f64) -> f64 {
    let [a, b, c, d] = fold_in_lanes(n, 0.0, f, |lane, value| *lane += value);
    (a + b) + (c + d)
}

/// [`sum_by_lanes`] of the two values `f(k)` returns, in one pass.
#[inline(always)]
pub(crate) fn sum_pair_by_lanes(n: usize, f: impl FnMut(usize) -> (f64, f64)) -> (f64, f64) {
    let step = |lane: &mut (f64, f64), (first, second): (f64, f64)| {
        lane.0 += first;
        lane.1 += second;
    };
    let [a, b, c, d] = fold_in_lanes(n, (0.0, 0.0), f, step);
    ((a.0 + b.0) + (c.0 + d.0), (a.1 + b.1) + (c.1 + d.1))
}

/// `out = base + a_N x_N + a_S x_S + a_E x_E + a_W x_W`, added in that order, over the
/// whole system (rows of `columns` unknowns, periodic; `a_E`, `a_W` zero at the walls),
/// in one pass; `base` is `b`, or `None` for the neighbour sum alone.
pub fn five_point_sum(
    out: &mut [f64],
    base: Option<&[f64]>,
    (a_n, a_s, a_e, a_w): (&[f64], &[f64], &[f64], &[f64]),
    x: &[f64],
    columns: usize,
) {
    let (nc, n) = (columns, out.len());
    let start = |k: usize| base.map_or(0.0, |b| b[k]);
    // First and last rows: periodic north/south neighbours, and the ends of the array.
    let last = n - nc;
    for k in (0..nc).chain(last..n) {
        let north = if k >= last { k - last } else { k + nc };
        let south = if k < nc { k + last } else { k - nc };
        let mut value = start(k) + a_n[k] * x[north] + a_s[k] * x[south];
        if k + 1 < n {
            value += a_e[k] * x[k + 1];
        }
        if k > 0 {
            value += a_w[k] * x[k - 1];
        }
        out[k] = value;
    }
    let middle = nc..last;
    let coefficients = a_n[middle.clone()]
        .iter()
        .zip(&a_s[middle.clone()])
        .zip(a_e[middle.clone()].iter().zip(&a_w[middle.clone()]));
    let neighbours = x[2 * nc..]
        .iter()
        .zip(&x[..last - nc])
        .zip(x[nc + 1..].iter().zip(&x[nc - 1..]));
    let terms = coefficients.zip(neighbours);
    let sum = |start: f64, (((a_n, a_s), (a_e, a_w)), ((x_n, x_s), (x_e, x_w))): Terms| {
        let mut value = start + a_n * x_n + a_s * x_s;
        value += a_e * x_e;
        value += a_w * x_w;
        value
    };
    // (Two loops, so that neither tests `base` per unknown.)
    match base {
        Some(b) => {
            for ((out, b), terms) in out[middle.clone()].iter_mut().zip(&b[middle]).zip(terms) {
                *out = sum(*b, terms);
            }
        }
        None => {
            for (out, terms) in out[middle].iter_mut().zip(terms) {
                *out = sum(0.0, terms);
            }
        }
    }
}

/// The coefficients and neighbour values of one unknown in [`five_point_sum`].
type Terms<'a> = (
    ((&'a f64, &'a f64), (&'a f64, &'a f64)),
    ((&'a f64, &'a f64), (&'a f64, &'a f64)),
);

/// `x = (sum a_nb x_nb + b) / a_P` in place from the neighbour sums of `x` (each unknown
/// reads only its own entries, so no copy is needed); returns the largest `|dx|`.
fn jacobi_update(x: &mut [f64], neighbour_sum: &[f64], b: &[f64], inverse_a_p: &[f64]) -> f64 {
    let n = x.len();
    let (sum, b, inverse) = (&neighbour_sum[..n], &b[..n], &inverse_a_p[..n]);
    largest_by_lanes(n, |k| {
        let swept = (sum[k] + b[k]) * inverse[k];
        let change = (swept - x[k]).abs();
        x[k] = swept;
        change
    })
}

/// Thomas (LU) factors of a tridiagonal matrix
/// `lower[i] x[i-1] + diagonal[i] x[i] + upper[i] x[i+1]` (`lower[0]`, `upper[n-1]` unused).
#[derive(Debug, Clone)]
pub struct Tridiagonal {
    lower: Vec<f64>,
    ratio: Vec<f64>,
    inverse_pivot: Vec<f64>,
}

impl Tridiagonal {
    /// Workspace for systems of size `n`.
    pub fn new(n: usize) -> Self {
        Tridiagonal {
            lower: vec![0.0; n],
            ratio: vec![0.0; n],
            inverse_pivot: vec![0.0; n],
        }
    }

    /// Factors the matrix (needs non-zero pivots, e.g. diagonal dominance).
    pub fn factor(&mut self, lower: &[f64], diagonal: &[f64], upper: &[f64]) {
        let n = diagonal.len();
        self.lower[..n].copy_from_slice(lower);
        let mut previous_ratio = 0.0;
        for i in 0..n {
            let l = if i == 0 { 0.0 } else { lower[i] };
            let inverse = 1.0 / (diagonal[i] - l * previous_ratio);
            self.inverse_pivot[i] = inverse;
            previous_ratio = upper[i] * inverse;
            self.ratio[i] = previous_ratio;
        }
    }

    /// Overwrites `x` (the right-hand side on entry) with the solution.
    pub fn solve_in_place(&self, x: &mut [f64]) {
        let n = x.len();
        x[0] *= self.inverse_pivot[0];
        for i in 1..n {
            x[i] = (x[i] - self.lower[i] * x[i - 1]) * self.inverse_pivot[i];
        }
        for i in (0..n - 1).rev() {
            x[i] -= self.ratio[i] * x[i + 1];
        }
    }
}

/// Factors of a cyclic tridiagonal matrix, `n >= 3`: indices modulo `n`, so `lower[0]`
/// multiplies `x[n-1]` and `upper[n-1]` multiplies `x[0]`. Sherman-Morrison
/// (Numerical Recipes §2.7): with `gamma = -b_0`, solve the tridiagonal `T` whose corner
/// diagonals are `b_0 - gamma` and `b_{n-1} - alpha beta / gamma`, and correct with
/// `z = T^-1 (gamma, 0, .., 0, alpha)`.
#[derive(Debug, Clone)]
pub struct CyclicTridiagonal {
    inner: Tridiagonal,
    modified_diagonal: Vec<f64>,
    z: Vec<f64>,
    beta_over_gamma: f64,
    inverse_denominator: f64,
}

impl CyclicTridiagonal {
    /// Workspace for systems of size `n >= 3`.
    pub fn new(n: usize) -> Self {
        CyclicTridiagonal {
            inner: Tridiagonal::new(n),
            modified_diagonal: vec![0.0; n],
            z: vec![0.0; n],
            beta_over_gamma: 0.0,
            inverse_denominator: 0.0,
        }
    }

    /// Factors the matrix.
    pub fn factor(&mut self, lower: &[f64], diagonal: &[f64], upper: &[f64]) {
        let n = diagonal.len();
        let alpha = upper[n - 1];
        let beta = lower[0];
        let gamma = -diagonal[0];
        let modified = &mut self.modified_diagonal[..n];
        modified.copy_from_slice(diagonal);
        modified[0] -= gamma;
        modified[n - 1] -= alpha * beta / gamma;
        self.inner.factor(lower, modified, upper);
        let z = &mut self.z[..n];
        z.fill(0.0);
        z[0] = gamma;
        z[n - 1] = alpha;
        self.inner.solve_in_place(z);
        self.beta_over_gamma = beta / gamma;
        self.inverse_denominator = 1.0 / (1.0 + z[0] + self.beta_over_gamma * z[n - 1]);
    }

    /// Overwrites `x` (the right-hand side on entry) with the solution.
    pub fn solve_in_place(&self, x: &mut [f64]) {
        let n = x.len();
        self.inner.solve_in_place(x);
        let fact = (x[0] + self.beta_over_gamma * x[n - 1]) * self.inverse_denominator;
        for (xi, zi) in x.iter_mut().zip(&self.z[..n]) {
            *xi -= fact * zi;
        }
    }
}

/// How a [`FivePointSystem::solve`] ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinearSolveOutcome {
    /// Iterations (block correction + two line sweeps) taken.
    pub iterations: usize,
    /// Final max-norm residual `max |b + sum a_nb x_nb - a_P x|` (point Jacobi: a bound
    /// on it, see [`FivePointSystem::solve`]).
    pub residual: f64,
    /// Whether `residual <= tolerance` was reached.
    pub converged: bool,
}

/// A five-point system on `columns x rows` unknowns with its solver workspace.
#[derive(Debug, Clone)]
pub struct FivePointSystem {
    /// Unknowns across x.
    pub columns: usize,
    /// Unknowns along y (periodic).
    pub rows: usize,
    /// Whether the system is singular up to a constant (periodic-Neumann pressure):
    /// the block correction then pins the first row.
    pub singular: bool,
    pub a_p: Vec<f64>,
    pub a_e: Vec<f64>,
    pub a_w: Vec<f64>,
    pub a_n: Vec<f64>,
    pub a_s: Vec<f64>,
    pub b: Vec<f64>,
    /// Coefficient `d` of a deferred term `d x*` (x* the latest iterate) that the caller
    /// adds to `b` before solving; the momentum assembly puts there the part of the net
    /// mass outflow it keeps out of `a_P` (see [`crate::gas::assembly`]). Zero otherwise.
    pub deferred: Vec<f64>,
    /// `1 / a_P` of a non-singular system, set by [`Self::factor`].
    pub inverse_a_p: Vec<f64>,
    residual: Vec<f64>,
    lines: LineFactors,
    block_line: Tridiagonal,
    block_cyclic: CyclicTridiagonal,
    point_iteration: bool,
    /// `max sum a_nb` of a point-iteration system (set by [`Self::factor`]).
    largest_neighbour_sum: f64,
    /// Whether the y-lines are factored for the current coefficients.
    columns_factored: bool,
    /// Whether a solve of the current coefficients has needed the y-lines (the later
    /// solves of the same matrix then use them from the start).
    needs_columns: bool,
    line_lower: Vec<f64>,
    line_diagonal: Vec<f64>,
    line_upper: Vec<f64>,
    line_values: Vec<f64>,
}

impl FivePointSystem {
    /// Allocates a system and its workspace (`rows >= 3`).
    pub fn new(columns: usize, rows: usize, singular: bool) -> Self {
        let n = columns * rows;
        let longest = columns.max(rows);
        FivePointSystem {
            columns,
            rows,
            singular,
            a_p: vec![1.0; n],
            a_e: vec![0.0; n],
            a_w: vec![0.0; n],
            a_n: vec![0.0; n],
            a_s: vec![0.0; n],
            b: vec![0.0; n],
            deferred: vec![0.0; n],
            inverse_a_p: vec![1.0; n],
            residual: vec![0.0; n],
            lines: LineFactors::new(columns, rows),
            block_line: Tridiagonal::new(rows),
            block_cyclic: CyclicTridiagonal::new(rows),
            point_iteration: false,
            largest_neighbour_sum: 0.0,
            columns_factored: false,
            needs_columns: false,
            line_lower: vec![0.0; longest],
            line_diagonal: vec![0.0; longest],
            line_upper: vec![0.0; longest],
            line_values: vec![0.0; longest],
        }
    }

    /// Solves to `max |residual| <= tolerance` or `max_iterations`, starting from `x`.
    /// `refactor = false` reuses the line factors of the previous solve (same matrix).
    /// Point Jacobi stops on a bound of the residual of its last iterate (the exact
    /// residual would cost one more neighbour pass): after a sweep `x' = D^-1 (b + N x)`
    /// the residual is `b + N x' - D x' = N (x' - x)`, so at most `max(sum a_nb) max |dx|`.
    pub fn solve(
        &mut self,
        x: &mut [f64],
        tolerance: f64,
        max_iterations: usize,
        refactor: bool,
    ) -> LinearSolveOutcome {
        if refactor {
            self.factor();
        }
        let mut iterations = 0;
        let mut residual;
        if self.point_iteration {
            residual = f64::INFINITY;
            while residual > tolerance && iterations < max_iterations {
                let change = self.jacobi_sweep(x);
                iterations += 1;
                residual = self.largest_neighbour_sum * change;
            }
        } else {
            residual = self.update_residual(x);
            let mut with_columns = self.needs_columns;
            while residual > tolerance && iterations < max_iterations {
                self.block_correct(x);
                self.sweep_rows(x);
                if with_columns {
                    self.sweep_columns_factored(x);
                }
                iterations += 1;
                let next = self.update_residual(x);
                // x-lines and the block correction alone when they converge fast (the
                // paper's cells are wider than tall, so x couples strongest); the y-lines
                // join after an iteration that does not, for the rest of this solve and
                // the later solves of the same coefficients.
                with_columns |= next > SLOW_ITERATION * residual;
                self.needs_columns = with_columns;
                residual = next;
            }
        }
        LinearSolveOutcome {
            iterations,
            residual,
            converged: residual <= tolerance,
        }
    }

    /// Whether [`Self::factor`] chose point Jacobi for the current coefficients.
    pub fn is_point_iteration(&self) -> bool {
        self.point_iteration
    }

    /// [`Self::solve`] without refactoring, given the neighbour sums `sum a_nb x_nb` of the
    /// starting `x` (the caller has them from forming the pseudo-velocities): a point-Jacobi
    /// system takes its first sweep `x = (sum a_nb x_nb + b) / a_P` from them, one pass
    /// instead of a pass over every neighbour. Line-solved systems ignore them.
    pub fn solve_with_neighbour_sum(
        &mut self,
        x: &mut [f64],
        neighbour_sum: &[f64],
        tolerance: f64,
        max_iterations: usize,
    ) -> LinearSolveOutcome {
        if !self.point_iteration || max_iterations == 0 {
            return self.solve(x, tolerance, max_iterations, false);
        }
        let change = jacobi_update(x, neighbour_sum, &self.b, &self.inverse_a_p);
        let residual = self.largest_neighbour_sum * change;
        if residual <= tolerance {
            return LinearSolveOutcome {
                iterations: 1,
                residual,
                converged: true,
            };
        }
        let rest = self.solve(x, tolerance, max_iterations - 1, false);
        LinearSolveOutcome {
            iterations: rest.iterations + 1,
            ..rest
        }
    }

    /// Prepares the solver for the current coefficients (the right-hand side may change
    /// afterwards): sets `a_W = 0` in the first column and `a_E = 0` in the last (the walls,
    /// which the solver never couples across; its flat loops rely on the zeros), forms
    /// `1 / a_P` of a non-singular system, then chooses point Jacobi if the system is
    /// strongly diagonally dominant, else forms the line and block factors.
    /// [`Self::solve`] with `refactor = true` calls it.
    pub fn factor(&mut self) {
        // The walls: no east neighbour in the last column, no west one in the first.
        for j in 0..self.rows {
            self.a_w[j * self.columns] = 0.0;
            self.a_e[(j + 1) * self.columns - 1] = 0.0;
        }
        if !self.singular {
            for (inverse, a_p) in self.inverse_a_p.iter_mut().zip(&self.a_p) {
                *inverse = 1.0 / a_p;
            }
        }
        self.point_iteration = !self.singular && {
            let (ratio, largest_sum) = self.neighbour_bounds();
            self.largest_neighbour_sum = largest_sum;
            ratio < POINT_ITERATION_RATIO
        };
        if !self.point_iteration {
            self.factor_lines();
            self.factor_block();
        }
    }

    /// Largest `sum a_nb / a_P` (below 1 for a diagonally dominant system; needs
    /// `inverse_a_p`) and largest `sum a_nb`, in one pass.
    fn neighbour_bounds(&self) -> (f64, f64) {
        let n = self.a_p.len();
        let (a_e, a_w, a_n, a_s) = (
            &self.a_e[..n],
            &self.a_w[..n],
            &self.a_n[..n],
            &self.a_s[..n],
        );
        let inverse = &self.inverse_a_p[..n];
        largest_pair_by_lanes(n, |k| {
            let sum = a_e[k] + a_w[k] + a_n[k] + a_s[k];
            (sum * inverse[k], sum)
        })
    }

    /// One Jacobi sweep `x_P = (b + sum a_nb x_nb) / a_P` (no chain from point to point,
    /// so it pipelines; at `sum a_nb / a_P < 0.1` it converges about as fast as
    /// Gauss-Seidel), the neighbour sums formed in the residual workspace; returns the
    /// largest `|dx|`.
    fn jacobi_sweep(&mut self, x: &mut [f64]) -> f64 {
        let coefficients = (&self.a_n[..], &self.a_s[..], &self.a_e[..], &self.a_w[..]);
        five_point_sum(&mut self.residual, None, coefficients, x, self.columns);
        jacobi_update(x, &self.residual, &self.b, &self.inverse_a_p)
    }

    /// Max-norm residual of `x`, also kept in the residual workspace.
    ///
    /// `r = (b + sum a_nb x_nb) - a_P x` ([`five_point_sum`]; the walls' `a_E`, `a_W` are
    /// zero, see [`Self::factor`]), the subtraction in the pass that finds the largest.
    pub fn update_residual(&mut self, x: &[f64]) -> f64 {
        let n = x.len();
        let coefficients = (&self.a_n[..], &self.a_s[..], &self.a_e[..], &self.a_w[..]);
        five_point_sum(
            &mut self.residual,
            Some(&self.b),
            coefficients,
            x,
            self.columns,
        );
        let (r, a_p) = (&mut self.residual[..n], &self.a_p[..n]);
        largest_by_lanes(n, |k| {
            r[k] -= a_p[k] * x[k];
            r[k].abs()
        })
    }

    fn factor_lines(&mut self) {
        self.lines.factor_rows(&self.a_p, &self.a_e, &self.a_w);
        self.columns_factored = false;
        self.needs_columns = false;
    }

    /// Factors the y-lines on their first use for the current coefficients.
    fn sweep_columns_factored(&mut self, x: &mut [f64]) {
        if !self.columns_factored {
            self.lines.factor_columns(&self.a_p, &self.a_n, &self.a_s);
            self.columns_factored = true;
        }
        self.sweep_columns(x);
    }

    /// Factors the row-sum system of the block correction:
    /// `(sum a_P - a_E - a_W) c_j - (sum a_N) c_{j+1} - (sum a_S) c_{j-1} = sum r`.
    fn factor_block(&mut self) {
        let (nc, nr) = (self.columns, self.rows);
        for j in 0..nr {
            let mut diagonal = 0.0;
            let mut north = 0.0;
            let mut south = 0.0;
            for k in j * nc..(j + 1) * nc {
                diagonal += self.a_p[k] - self.a_e[k] - self.a_w[k];
                north += self.a_n[k];
                south += self.a_s[k];
            }
            self.line_lower[j] = -south;
            self.line_diagonal[j] = diagonal;
            self.line_upper[j] = -north;
        }
        if self.singular {
            // Pin c_0 = 0; rows 1..nr form an ordinary tridiagonal system.
            self.block_line.factor(
                &self.line_lower[1..nr],
                &self.line_diagonal[1..nr],
                &self.line_upper[1..nr],
            );
        } else {
            self.block_cyclic.factor(
                &self.line_lower[..nr],
                &self.line_diagonal[..nr],
                &self.line_upper[..nr],
            );
        }
    }

    /// Adds to each row the uniform correction `c_j` that zeroes the row sums of the
    /// residual (Patankar 1980, §7.2-1).
    fn block_correct(&mut self, x: &mut [f64]) {
        let (nc, nr) = (self.columns, self.rows);
        for j in 0..nr {
            self.line_values[j] = self.residual[j * nc..(j + 1) * nc].iter().sum();
        }
        if self.singular {
            self.block_line.solve_in_place(&mut self.line_values[1..nr]);
            self.line_values[0] = 0.0;
        } else {
            self.block_cyclic
                .solve_in_place(&mut self.line_values[..nr]);
        }
        for j in 0..nr {
            let c = self.line_values[j];
            for value in &mut x[j * nc..(j + 1) * nc] {
                *value += c;
            }
        }
    }

    /// x-line sweep in zebra order (even rows, odd rows, then the last row alone if `rows`
    /// is odd, as it neighbours row 0): the lines of one colour are independent, so the
    /// out-of-order core overlaps them. The right-hand sides `b + a_N x_N + a_S x_S` of a
    /// colour's lines (which read only the other colour's rows) are formed first, in the
    /// residual workspace (free between the block correction and the next residual), in
    /// loops with nothing but arithmetic.
    fn sweep_rows(&mut self, x: &mut [f64]) {
        let (nc, nr) = (self.columns, self.rows);
        let paired = nr - nr % 2;
        for (first, end) in [(0, paired), (1, paired), (paired, nr)] {
            for j in (first..end).step_by(2) {
                let north = if j + 1 == nr { 0 } else { j + 1 };
                let south = if j == 0 { nr - 1 } else { j - 1 };
                let (x_n, x_s) = (row(x, nc, north), row(x, nc, south));
                let (b, a_n, a_s) = (
                    row(&self.b, nc, j),
                    row(&self.a_n, nc, j),
                    row(&self.a_s, nc, j),
                );
                update_each(row_mut(&mut self.residual, nc, j), |i, rhs| {
                    *rhs = b[i] + a_n[i] * x_n[i] + a_s[i] * x_s[i];
                });
            }
            for j in (first..end).step_by(2) {
                self.lines
                    .solve_row(row_mut(x, nc, j), j, row(&self.residual, nc, j));
            }
        }
    }

    /// y-line sweep in zebra order (even columns, then odd), interleaved as the rows.
    fn sweep_columns(&mut self, x: &mut [f64]) {
        let (nc, nr) = (self.columns, self.rows);
        if nc % 2 == 0 {
            // With an even row length the columns of one parity are the entries of that
            // parity of the flat array: the same order and arithmetic as below, as flat
            // strided loops (a_E, a_W are zero at the walls, see `factor`).
            // The first entry has no west neighbour and the last (odd, as n is even) no
            // east one; every other entry has both.
            let n = nc * nr;
            let (b, a_e, a_w) = (&self.b[..n], &self.a_e[..n], &self.a_w[..n]);
            x[0] = b[0] + a_e[0] * x[1];
            for k in (2..n).step_by(2) {
                x[k] = b[k] + a_e[k] * x[k + 1] + a_w[k] * x[k - 1];
            }
            self.lines.solve_columns(x, 0);
            for k in (1..n - 1).step_by(2) {
                x[k] = b[k] + a_e[k] * x[k + 1] + a_w[k] * x[k - 1];
            }
            x[n - 1] = b[n - 1] + a_w[n - 1] * x[n - 2];
            self.lines.solve_columns(x, 1);
            return;
        }
        for parity in 0..2 {
            for j in 0..nr {
                let row = j * nc;
                for i in (parity..nc).step_by(2) {
                    let k = row + i;
                    let mut rhs = self.b[k];
                    if i + 1 < nc {
                        rhs += self.a_e[k] * x[k + 1];
                    }
                    if i > 0 {
                        rhs += self.a_w[k] * x[k - 1];
                    }
                    x[k] = rhs;
                }
            }
            self.lines.solve_columns(x, parity);
        }
    }
}

/// Thomas factors of every x-line and cyclic (Sherman-Morrison) factors of every
/// y-line of a five-point system, stored in the grid's layout (`row * columns +
/// column`) so that the lines of one colour can be solved interleaved: the recurrences
/// of different lines are independent and overlap in the pipeline.
#[derive(Debug, Clone)]
struct LineFactors {
    columns: usize,
    rows: usize,
    row_lower: Vec<f64>,
    row_ratio: Vec<f64>,
    row_inverse: Vec<f64>,
    column_lower: Vec<f64>,
    column_ratio: Vec<f64>,
    column_inverse: Vec<f64>,
    /// `z = T^-1 (gamma, 0, .., 0, alpha)` of each y-line (Sherman-Morrison).
    column_z: Vec<f64>,
    beta_over_gamma: Vec<f64>,
    inverse_denominator: Vec<f64>,
    fact: Vec<f64>,
}

impl LineFactors {
    fn new(columns: usize, rows: usize) -> Self {
        let n = columns * rows;
        LineFactors {
            columns,
            rows,
            row_lower: vec![0.0; n],
            row_ratio: vec![0.0; n],
            row_inverse: vec![0.0; n],
            column_lower: vec![0.0; n],
            column_ratio: vec![0.0; n],
            column_inverse: vec![0.0; n],
            column_z: vec![0.0; n],
            beta_over_gamma: vec![0.0; columns],
            inverse_denominator: vec![0.0; columns],
            fact: vec![0.0; columns],
        }
    }

    /// Factors the x-lines `-a_W, a_P, -a_E` (the arithmetic of [`Tridiagonal::factor`]).
    fn factor_rows(&mut self, a_p: &[f64], a_e: &[f64], a_w: &[f64]) {
        let n = self.columns * self.rows;
        for (lower, a_w) in self.row_lower.iter_mut().zip(&a_w[..n]) {
            *lower = -a_w;
        }
        self.factor_row_lines(a_p, a_e);
    }

    /// Factors the cyclic y-lines `-a_S, a_P, -a_N` (the arithmetic of
    /// [`CyclicTridiagonal::factor`]).
    fn factor_columns(&mut self, a_p: &[f64], a_n: &[f64], a_s: &[f64]) {
        let (nc, nr) = (self.columns, self.rows);
        let n = nc * nr;
        for (lower, a_s) in self.column_lower.iter_mut().zip(&a_s[..n]) {
            *lower = -a_s;
        }
        for i in 0..nc {
            let (beta, gamma) = (-a_s[i], -a_p[i]);
            self.beta_over_gamma[i] = beta / gamma;
        }
        self.factor_column_rows(a_p, a_n, a_s);
        let last = (nr - 1) * nc;
        let mut z = std::mem::take(&mut self.column_z);
        self.solve_every_column_line(&mut z);
        for i in 0..nc {
            self.inverse_denominator[i] =
                1.0 / (1.0 + z[i] + self.beta_over_gamma[i] * z[last + i]);
        }
        self.column_z = z;
    }

    /// The x-lines' Thomas factors, row after row (the rows are independent, so the
    /// out-of-order core overlaps their recurrences; the first column has no lower term).
    /// Needs `row_lower`.
    fn factor_row_lines(&mut self, a_p: &[f64], a_e: &[f64]) {
        let nc = self.columns;
        let rows = self
            .row_ratio
            .chunks_exact_mut(nc)
            .zip(self.row_inverse.chunks_exact_mut(nc))
            .zip(self.row_lower.chunks_exact(nc))
            .zip(a_p.chunks_exact(nc).zip(a_e.chunks_exact(nc)));
        for (((ratio, inverse), lower), (a_p, a_e)) in rows {
            let mut previous_ratio = 0.0;
            for i in 0..nc {
                let l = if i == 0 { 0.0 } else { lower[i] };
                let pivot = 1.0 / (a_p[i] - l * previous_ratio);
                inverse[i] = pivot;
                previous_ratio = -a_e[i] * pivot;
                ratio[i] = previous_ratio;
            }
        }
    }

    /// The y-lines' Thomas factors row by row across all columns at once (the columns'
    /// recurrences are independent): Numerical Recipes' corner terms `alpha = -a_N` of
    /// the last row, `beta = -a_S`, `gamma = -a_P` of the first modify the first and last
    /// diagonals, and `z` starts as `(gamma, 0, .., 0, alpha)`. Needs `column_lower`.
    fn factor_column_rows(&mut self, a_p: &[f64], a_n: &[f64], a_s: &[f64]) {
        let (nc, nr) = (self.columns, self.rows);
        let (n, last) = (nc * nr, (nr - 1) * nc);
        let (ratio, inverse, z) = (
            &mut self.column_ratio[..n],
            &mut self.column_inverse[..n],
            &mut self.column_z[..n],
        );
        let lower = &self.column_lower[..n];
        for i in 0..nc {
            let gamma = -a_p[i];
            let pivot = 1.0 / (a_p[i] - gamma);
            inverse[i] = pivot;
            ratio[i] = -a_n[i] * pivot;
            z[i] = gamma;
        }
        for k in nc..last {
            let pivot = 1.0 / (a_p[k] - lower[k] * ratio[k - nc]);
            inverse[k] = pivot;
            ratio[k] = -a_n[k] * pivot;
            z[k] = 0.0;
        }
        for i in 0..nc {
            let k = last + i;
            let (alpha, beta, gamma) = (-a_n[k], -a_s[i], -a_p[i]);
            let diagonal = a_p[k] - alpha * beta / gamma;
            let pivot = 1.0 / (diagonal - lower[k] * ratio[k - nc]);
            inverse[k] = pivot;
            ratio[k] = -a_n[k] * pivot;
            z[k] = alpha;
        }
    }

    /// Solves the x-line of row `j` into `x` (that row) for the right-hand side `rhs` (the
    /// arithmetic of [`Tridiagonal::solve_in_place`]).
    fn solve_row(&self, x: &mut [f64], j: usize, rhs: &[f64]) {
        let nc = self.columns;
        let line = j * nc..(j + 1) * nc;
        let (lower, inverse, ratio) = (
            &self.row_lower[line.clone()],
            &self.row_inverse[line.clone()],
            &self.row_ratio[line],
        );
        let (x, rhs) = (&mut x[..nc], &rhs[..nc]);
        let mut previous = rhs[0] * inverse[0];
        x[0] = previous;
        for i in 1..nc {
            previous = (rhs[i] - lower[i] * previous) * inverse[i];
            x[i] = previous;
        }
        for i in (0..nc - 1).rev() {
            x[i] -= ratio[i] * x[i + 1];
        }
    }

    /// Solves the inner (non-cyclic) tridiagonal systems of all y-lines in place at once
    /// (the same arithmetic as [`Self::solve_column_lines`] for each column): flat loops,
    /// row after row.
    fn solve_every_column_line(&self, x: &mut [f64]) {
        let (nc, n) = (self.columns, self.columns * self.rows);
        for (x, inverse) in x[..nc].iter_mut().zip(&self.column_inverse[..nc]) {
            *x *= inverse;
        }
        for k in nc..n {
            x[k] = (x[k] - self.column_lower[k] * x[k - nc]) * self.column_inverse[k];
        }
        for k in (0..n - nc).rev() {
            x[k] -= self.column_ratio[k] * x[k + nc];
        }
    }

    /// Solves the inner (non-cyclic) tridiagonal systems of the y-lines of columns
    /// `parity, parity + 2, ..` in place.
    fn solve_column_lines(&self, x: &mut [f64], parity: usize) {
        let (nc, nr) = (self.columns, self.rows);
        if nc % 2 == 0 {
            // Even row length: the columns of one parity are the flat entries of that
            // parity (same order per column as below).
            let n = nc * nr;
            for k in (parity..nc).step_by(2) {
                x[k] *= self.column_inverse[k];
            }
            for k in (nc + parity..n).step_by(2) {
                x[k] = (x[k] - self.column_lower[k] * x[k - nc]) * self.column_inverse[k];
            }
            for k in (parity..n - nc).step_by(2).rev() {
                x[k] -= self.column_ratio[k] * x[k + nc];
            }
            return;
        }
        for k in (parity..nc).step_by(2) {
            x[k] *= self.column_inverse[k];
        }
        for j in 1..nr {
            for k in (j * nc + parity..(j + 1) * nc).step_by(2) {
                x[k] = (x[k] - self.column_lower[k] * x[k - nc]) * self.column_inverse[k];
            }
        }
        for j in (0..nr - 1).rev() {
            for k in (j * nc + parity..(j + 1) * nc).step_by(2) {
                x[k] -= self.column_ratio[k] * x[k + nc];
            }
        }
    }

    /// Solves the cyclic y-lines of columns `parity, parity + 2, ..` in place.
    fn solve_columns(&mut self, x: &mut [f64], parity: usize) {
        let (nc, nr) = (self.columns, self.rows);
        self.solve_column_lines(x, parity);
        let last = (nr - 1) * nc;
        for i in (parity..nc).step_by(2) {
            self.fact[i] =
                (x[i] + self.beta_over_gamma[i] * x[last + i]) * self.inverse_denominator[i];
        }
        for row in (0..nr).map(|j| j * nc) {
            for i in (parity..nc).step_by(2) {
                x[row + i] -= self.fact[i] * self.column_z[row + i];
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tridiagonal_solves_a_known_system() {
        // [2 -1 0; -1 2 -1; 0 -1 2] x = [1 0 1] has x = [1 1 1].
        let mut t = Tridiagonal::new(3);
        t.factor(&[0.0, -1.0, -1.0], &[2.0, 2.0, 2.0], &[-1.0, -1.0, 0.0]);
        let mut x = [1.0, 0.0, 1.0];
        t.solve_in_place(&mut x);
        for v in x {
            assert!((v - 1.0).abs() < 1e-15);
        }
    }

    /// Small deterministic generator (xorshift) for test matrices.
    fn next(state: &mut u64) -> f64 {
        *state ^= *state << 13;
        *state ^= *state >> 7;
        *state ^= *state << 17;
        (*state >> 11) as f64 / (1u64 << 53) as f64
    }

    #[test]
    fn five_point_solver_matches_the_residual_definition() {
        // A non-singular periodic system: the converged x must satisfy it to the tolerance.
        let (nc, nr) = (5, 7);
        let mut s = FivePointSystem::new(nc, nr, false);
        let mut seed = 7u64;
        for k in 0..nc * nr {
            s.a_e[k] = if k % nc + 1 < nc {
                next(&mut seed)
            } else {
                0.0
            };
            s.a_w[k] = if k % nc > 0 { next(&mut seed) } else { 0.0 };
            s.a_n[k] = next(&mut seed);
            s.a_s[k] = next(&mut seed);
            s.a_p[k] = s.a_e[k] + s.a_w[k] + s.a_n[k] + s.a_s[k] + 1e-3;
            s.b[k] = next(&mut seed) - 0.5;
        }
        let mut x = vec![0.0; nc * nr];
        let outcome = s.solve(&mut x, 1e-12, 500, true);
        assert!(outcome.converged, "{outcome:?}");
    }
}
