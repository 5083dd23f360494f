//! Finite-volume coefficients of the gas momentum and pressure equations.
//!
//! Momentum in the conservative form (Patankar 1980, eq. 5.52-5.56 before continuity is
//! used to drop the net outflow), power-law convection `A(P) = max(0, (1 - 0.1 |P|)^5)`,
//! backward Euler:
//!
//! ```text
//!   a_P v_P = sum a_nb v_nb + b + eps_f A_f (p_S - p_N)
//!   a_nb = D_nb A(|F_nb / D_nb|) + max(-+F_nb, 0)
//!   a_P  = sum a_nb + rho eps_f V / dt + dF + K_f (+ wall conductance)
//!   b    = rho eps_f^old V v^old / dt + K_f w_f + eps_f V (G - rho g) + (transposed + bulk stress, lagged)
//! ```
//!
//! with `dF = F_n - F_s + F_e - F_w` the net mass outflow of the control volume. Every
//! face flux `F v_face - D (v_nb - v_P)` is then the same number seen from both sides, so
//! the sum of the equations over the pipe telescopes: `d/dt sum rho eps_f v_f V` equals
//! the sum of the forces to round-off whatever the control volumes' continuity residual
//! (it is not zero: the mapped voidage does not conserve its sum, and the pressure
//! equations remove the mean imbalance).
//!
//! Stability: `a_P - sum a_nb = rho eps_f V / dt + dF + K_f + wall`. At dt = 1e-5 s the
//! transient part is ~1e3 times any `|dF|`, so the equations stay strongly diagonally
//! dominant. At long steps (steady tests, dt up to 1e6 s) a net inflow `-dF` of an
//! unconverged iterate can exceed the transient part; the implicit part of
//! `rho eps_f V / dt + dF` is then held at half the transient term and the rest,
//! `-(dF + rho eps_f V / (2 dt))`, multiplies the latest iterate on the right-hand side
//! (deferred correction; kept apart from `b` in [`FivePointSystem::deferred`], the
//! solver adds it). So `a_P - sum a_nb` is at least `rho eps_f V / (2 dt)` always, and a
//! converged solution is the conservative one. Only steps in which some control
//! volume's net inflow exceeds half its transient term are conservative merely to the
//! outer tolerance instead of to round-off ([`crate::gas::GasStepReport::deferred_faces`]).

//! Control volumes of a face span the two cells beside it; their mass fluxes are the
//! averages of the two cells' face fluxes, so a staggered volume's continuity is the mean
//! of its two cells' continuity. Voidage at a face is the mean of the two cells beside it,
//! at a corner the mean of the four cells around it. No-slip walls sit half a cell from the
//! nearest v node: wall conductance `mu eps_f A / (dx / 2)` (gives PHYSICS-NOTES §1d).

use super::linear::FivePointSystem;
use crate::grid::Grid;

/// Patankar's power-law weight `A(|P|)`.
#[inline]
pub fn power_law(peclet: f64) -> f64 {
    let t = 1.0 - 0.1 * peclet.abs();
    if t <= 0.0 {
        0.0
    } else {
        let t2 = t * t;
        t2 * t2 * t
    }
}

/// Neighbour coefficient for a face with conductance `conductance` and mass flux `flux`
/// leaving the control volume through it (`a_E` with `F_e`; pass `-F_w` for `a_W`).
#[inline]
fn neighbour(conductance: f64, outflow: f64) -> f64 {
    // |P| = |F / D| > 10.5 leaves A(|P|) = 0 whatever the rounding of the division: skip
    // it (the usual case at the paper's cell Peclet numbers, ~2000).
    let diffusion = if outflow.abs() > 10.5 * conductance {
        0.0
    } else {
        conductance * power_law(outflow / conductance)
    };
    diffusion + (-outflow).max(0.0)
}

/// Implicit part of the transient plus net-outflow term `rho eps V / dt + dF` and the
/// deferred remainder (coefficient of the latest iterate in `b`): implicit as long as
/// `dF >= -rho eps V / (2 dt)`, else held at `rho eps V / (2 dt)` (see the module doc).
#[inline]
fn transient_outflow(transient: f64, net_outflow: f64) -> (f64, f64) {
    let conservative = transient + net_outflow;
    let floor = 0.5 * transient;
    if conservative >= floor {
        (conservative, 0.0)
    } else {
        (floor, floor - conservative)
    }
}

/// Fields an assembly reads.
pub struct Fields<'a> {
    pub grid: &'a Grid,
    /// Cell voidage, new level.
    pub voidage: &'a [f64],
    pub x_voidage: &'a [f64],
    pub x_voidage_old: &'a [f64],
    pub y_voidage: &'a [f64],
    pub y_voidage_old: &'a [f64],
    /// Current iterate.
    pub u: &'a [f64],
    pub v: &'a [f64],
    pub u_old: &'a [f64],
    pub v_old: &'a [f64],
    /// Cell divergence of the current iterate, div u [1/s].
    pub divergence: &'a [f64],
}

/// Gas constants an assembly needs.
#[derive(Clone, Copy)]
pub struct Constants {
    pub density: f64,
    pub viscosity: f64,
    /// lambda_g - 2/3 mu_g [kg/(m s)].
    pub dilatational_viscosity: f64,
    pub gravity: f64,
    pub dt: f64,
}

/// Cell divergence `div u = (u_e - u_w)/dx + (v_n - v_s)/dy`.
pub fn divergence(grid: &Grid, u: &[f64], v: &[f64], out: &mut [f64]) {
    for j in 0..grid.ny {
        let jn = grid.north(j);
        for i in 0..grid.nx {
            out[grid.cell(i, j)] = (u[grid.x_face(i + 1, j)] - u[grid.x_face(i, j)]) / grid.dx
                + (v[grid.y_face(i, jn)] - v[grid.y_face(i, j)]) / grid.dy;
        }
    }
}

/// Assembles the v equations (y-faces) into `system` (same indexing as the y-faces);
/// `system.b` excludes the pressure term and the deferred outflow term
/// `system.deferred * v` (see [`FivePointSystem::deferred`]). One pass per face computes its four neighbour
/// coefficients, wall conductances and lagged stress together, which is why this hot
/// loop is long: splitting it would re-read every neighbour field once per part.
/// Returns the number of faces whose net outflow was partly deferred (0 at small dt).
pub fn assemble_v(
    f: &Fields,
    c: &Constants,
    driving_gradient: f64,
    coefficient: &[f64],
    momentum: &[f64],
    system: &mut FivePointSystem,
) -> usize {
    let g = f.grid;
    let (nx, dx, dy) = (g.nx, g.dx, g.dy);
    let ax = dy * g.depth;
    let ay = dx * g.depth;
    let volume = g.cell_volume();
    let (rho, mu, lam) = (c.density, c.viscosity, c.dilatational_viscosity);
    let eps = f.voidage;
    let mut deferred_faces = 0;
    for j in 0..g.ny {
        let (js, jn) = (g.south(j), g.north(j));
        for i in 0..nx {
            let k = g.y_face(i, j);
            let (here, below) = (g.cell(i, j), g.cell(i, js));
            let epsv = |face: usize| f.y_voidage[face] * f.v[face];
            let epsu = |face: usize| f.x_voidage[face] * f.u[face];
            let flux_n = rho * ay * 0.5 * (epsv(k) + epsv(g.y_face(i, jn)));
            let flux_s = rho * ay * 0.5 * (epsv(g.y_face(i, js)) + epsv(k));
            let a_n = neighbour(mu * eps[here] * ay / dy, flux_n);
            let a_s = neighbour(mu * eps[below] * ay / dy, -flux_s);
            let mut a_p = a_n + a_s;
            let mut extra = (eps[here]
                * (mu * (f.v[g.y_face(i, jn)] - f.v[k]) / dy + lam * f.divergence[here])
                - eps[below]
                    * (mu * (f.v[k] - f.v[g.y_face(i, js)]) / dy + lam * f.divergence[below]))
                * ay;
            let wall = mu * f.y_voidage[k] * ax / (0.5 * dx);
            let (mut a_e, mut a_w) = (0.0, 0.0);
            let mut net_outflow = flux_n - flux_s;
            if i + 1 < nx {
                let corner = 0.25
                    * (eps[below] + eps[here] + eps[g.cell(i + 1, js)] + eps[g.cell(i + 1, j)]);
                let (east_below, east) = (g.x_face(i + 1, js), g.x_face(i + 1, j));
                let flux_e = rho * ax * 0.5 * (epsu(east_below) + epsu(east));
                a_e = neighbour(mu * corner * ax / dx, flux_e);
                net_outflow += flux_e;
                extra += corner * mu * (f.u[east] - f.u[east_below]) / dy * ax;
            } else {
                a_p += wall;
            }
            if i > 0 {
                let corner = 0.25
                    * (eps[below] + eps[here] + eps[g.cell(i - 1, js)] + eps[g.cell(i - 1, j)]);
                let (west_below, west) = (g.x_face(i, js), g.x_face(i, j));
                let flux_w = rho * ax * 0.5 * (epsu(west_below) + epsu(west));
                a_w = neighbour(mu * corner * ax / dx, -flux_w);
                net_outflow -= flux_w;
                extra -= corner * mu * (f.u[west] - f.u[west_below]) / dy * ax;
            } else {
                a_p += wall;
            }
            let (implicit, deferred) =
                transient_outflow(rho * f.y_voidage[k] * volume / c.dt, net_outflow);
            system.a_e[k] = a_e;
            system.a_w[k] = a_w;
            system.a_n[k] = a_n;
            system.a_s[k] = a_s;
            system.a_p[k] = a_p + a_e + a_w + implicit + coefficient[k];
            system.deferred[k] = deferred;
            deferred_faces += usize::from(deferred > 0.0);
            system.b[k] = rho * f.y_voidage_old[k] * volume / c.dt * f.v_old[k]
                + momentum[k]
                + f.y_voidage[k] * volume * (driving_gradient - rho * c.gravity)
                + extra;
        }
    }
    deferred_faces
}

/// Assembles the u equations of the interior x-faces `i = 1..nx` into `system`
/// (index `j (nx - 1) + i - 1`); `system.b` excludes the pressure term and the deferred
/// outflow term, as in [`assemble_v`]. One pass per face, as [`assemble_v`]. Returns the
/// number of deferred faces.
pub fn assemble_u(
    f: &Fields,
    c: &Constants,
    coefficient: &[f64],
    momentum: &[f64],
    system: &mut FivePointSystem,
) -> usize {
    let g = f.grid;
    let (nx, dx, dy) = (g.nx, g.dx, g.dy);
    let ax = dy * g.depth;
    let ay = dx * g.depth;
    let volume = g.cell_volume();
    let (rho, mu, lam) = (c.density, c.viscosity, c.dilatational_viscosity);
    let eps = f.voidage;
    let columns = nx - 1;
    let mut deferred_faces = 0;
    for j in 0..g.ny {
        let (js, jn) = (g.south(j), g.north(j));
        for i in 1..nx {
            let k = g.x_face(i, j);
            let row = j * columns + i - 1;
            let (west_cell, east_cell) = (g.cell(i - 1, j), g.cell(i, j));
            let epsv = |face: usize| f.y_voidage[face] * f.v[face];
            let epsu = |face: usize| f.x_voidage[face] * f.u[face];
            let flux_e = rho * ax * 0.5 * (epsu(k) + epsu(g.x_face(i + 1, j)));
            let flux_w = rho * ax * 0.5 * (epsu(g.x_face(i - 1, j)) + epsu(k));
            let flux_n = rho * ay * 0.5 * (epsv(g.y_face(i - 1, jn)) + epsv(g.y_face(i, jn)));
            let flux_s = rho * ay * 0.5 * (epsv(g.y_face(i - 1, j)) + epsv(g.y_face(i, j)));
            let corner_n = 0.25
                * (eps[west_cell] + eps[east_cell] + eps[g.cell(i - 1, jn)] + eps[g.cell(i, jn)]);
            let corner_s = 0.25
                * (eps[west_cell] + eps[east_cell] + eps[g.cell(i - 1, js)] + eps[g.cell(i, js)]);
            let a_e = neighbour(mu * eps[east_cell] * ax / dx, flux_e);
            let a_w = neighbour(mu * eps[west_cell] * ax / dx, -flux_w);
            let a_n = neighbour(mu * corner_n * ay / dy, flux_n);
            let a_s = neighbour(mu * corner_s * ay / dy, -flux_s);
            let u_e = f.u[g.x_face(i + 1, j)];
            let u_w = f.u[g.x_face(i - 1, j)];
            let extra = (eps[east_cell]
                * (mu * (u_e - f.u[k]) / dx + lam * f.divergence[east_cell])
                - eps[west_cell] * (mu * (f.u[k] - u_w) / dx + lam * f.divergence[west_cell]))
                * ax
                + (corner_n * mu * (f.v[g.y_face(i, jn)] - f.v[g.y_face(i - 1, jn)])
                    - corner_s * mu * (f.v[g.y_face(i, j)] - f.v[g.y_face(i - 1, j)]))
                    / dx
                    * ay;
            let (implicit, deferred) = transient_outflow(
                rho * f.x_voidage[k] * volume / c.dt,
                flux_e - flux_w + flux_n - flux_s,
            );
            // Wall neighbours (u = 0) stay in a_P but leave the system.
            system.a_e[row] = if i + 1 < nx { a_e } else { 0.0 };
            system.a_w[row] = if i > 1 { a_w } else { 0.0 };
            system.a_n[row] = a_n;
            system.a_s[row] = a_s;
            system.a_p[row] = a_e + a_w + a_n + a_s + implicit + coefficient[k];
            system.deferred[row] = deferred;
            deferred_faces += usize::from(deferred > 0.0);
            system.b[row] =
                rho * f.x_voidage_old[k] * volume / c.dt * f.u_old[k] + momentum[k] + extra;
        }
    }
    deferred_faces
}

/// Face voidages: x-faces from the two cells beside them (walls: the adjacent cell),
/// y-faces from the cells below and above (periodic).
pub fn face_voidage(grid: &Grid, voidage: &[f64], x_faces: &mut [f64], y_faces: &mut [f64]) {
    let nx = grid.nx;
    for j in 0..grid.ny {
        let js = grid.south(j);
        for i in 0..=nx {
            let west = voidage[grid.cell(i.saturating_sub(1), j)];
            let east = voidage[grid.cell(i.min(nx - 1), j)];
            x_faces[grid.x_face(i, j)] = 0.5 * (west + east);
        }
        for i in 0..nx {
            y_faces[grid.y_face(i, j)] =
                0.5 * (voidage[grid.cell(i, js)] + voidage[grid.cell(i, j)]);
        }
    }
}

/// Net volumetric outflow plus storage of every cell [m^3/s]:
/// `(eps - eps_old) V / dt + sum_faces eps_f u_f A_f` (discrete continuity, SPEC §3.1).
/// Returns the sum over cells, which is `sum (eps - eps_old) V / dt` up to round-off
/// (the face fluxes telescope: periodic in y, zero at the walls).
#[allow(clippy::too_many_arguments)]
pub fn continuity_imbalance(
    grid: &Grid,
    voidage: &[f64],
    voidage_old: &[f64],
    x_voidage: &[f64],
    y_voidage: &[f64],
    u: &[f64],
    v: &[f64],
    dt: f64,
    out: &mut [f64],
) -> f64 {
    let ax = grid.dy * grid.depth;
    let ay = grid.dx * grid.depth;
    let storage = grid.cell_volume() / dt;
    let mut sum = 0.0;
    for j in 0..grid.ny {
        let jn = grid.north(j);
        for i in 0..grid.nx {
            let (east, west) = (grid.x_face(i + 1, j), grid.x_face(i, j));
            let (north, south) = (grid.y_face(i, jn), grid.y_face(i, j));
            let c = grid.cell(i, j);
            let r = (voidage[c] - voidage_old[c]) * storage
                + ax * (x_voidage[east] * u[east] - x_voidage[west] * u[west])
                + ay * (y_voidage[north] * v[north] - y_voidage[south] * v[south]);
            out[c] = r;
            sum += r;
        }
    }
    sum
}

/// Pressure(-correction) coefficients from the velocity-pressure coefficients `d_f`
/// (`u_f = u_hat_f + d_f (p_P - p_nb)`): `a_nb = eps_f A_f d_f`, `a_P = sum a_nb`.
pub fn assemble_pressure(
    grid: &Grid,
    x_voidage: &[f64],
    y_voidage: &[f64],
    u_d: &[f64],
    v_d: &[f64],
    system: &mut FivePointSystem,
) {
    let ax = grid.dy * grid.depth;
    let ay = grid.dx * grid.depth;
    let nx = grid.nx;
    for j in 0..grid.ny {
        let jn = grid.north(j);
        for i in 0..nx {
            let c = grid.cell(i, j);
            let (east, west) = (grid.x_face(i + 1, j), grid.x_face(i, j));
            let (north, south) = (grid.y_face(i, jn), grid.y_face(i, j));
            let a_e = if i + 1 < nx {
                ax * x_voidage[east] * u_d[east]
            } else {
                0.0
            };
            let a_w = if i > 0 {
                ax * x_voidage[west] * u_d[west]
            } else {
                0.0
            };
            let a_n = ay * y_voidage[north] * v_d[north];
            let a_s = ay * y_voidage[south] * v_d[south];
            system.a_e[c] = a_e;
            system.a_w[c] = a_w;
            system.a_n[c] = a_n;
            system.a_s[c] = a_s;
            system.a_p[c] = a_e + a_w + a_n + a_s;
        }
    }
}
