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

/// Diffusive part `D A(|F / D|)` of a neighbour coefficient for a face of conductance
/// `conductance` carrying the mass flux `flux`: the same number for the two control
/// volumes that share the face (the sign of F does not enter), so it is computed once.
#[inline]
fn diffusion_part(conductance: f64, flux: f64) -> f64 {
    // |P| = |F / D| > 10.5 leaves A(|P|) = 0 whatever the rounding of the division: skip
    // it (the usual case at the paper's cell Peclet numbers, ~2000).
    if flux.abs() > 10.5 * conductance {
        0.0
    } else {
        conductance * power_law(flux / conductance)
    }
}

/// Neighbour coefficient for a face with conductance `conductance` and mass flux `flux`
/// leaving the control volume through it (`a_E` with `F_e`; pass `-F_w` for `a_W`).
#[inline]
fn neighbour(conductance: f64, outflow: f64) -> f64 {
    diffusion_part(conductance, outflow) + (-outflow).max(0.0)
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
#[derive(Debug, Clone, Copy)]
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
    let (nx, ny) = (grid.nx, grid.ny);
    for j in 0..ny {
        let u_row = &u[j * (nx + 1)..(j + 1) * (nx + 1)];
        let (v_row, v_north) = (row(v, nx, j), row(v, nx, grid.north(j)));
        let out = &mut out[j * nx..(j + 1) * nx];
        for i in 0..nx {
            out[i] = (u_row[i + 1] - u_row[i]) / grid.dx + (v_north[i] - v_row[i]) / grid.dy;
        }
    }
}

/// Row `j` of a field with `width` entries per row.
#[inline]
fn row(field: &[f64], width: usize, j: usize) -> &[f64] {
    &field[j * width..(j + 1) * width]
}

/// Per-step inputs of [`MomentumAssembly::begin_step`]: everything the momentum
/// coefficients read that stays fixed over the SIMPLER iterations of one step.
pub struct StepFields<'a> {
    pub grid: &'a Grid,
    /// Cell voidage, new level.
    pub voidage: &'a [f64],
    pub x_voidage: &'a [f64],
    pub x_voidage_old: &'a [f64],
    pub y_voidage: &'a [f64],
    pub y_voidage_old: &'a [f64],
    pub u_old: &'a [f64],
    pub v_old: &'a [f64],
    /// Particle momentum source `K_f w_f` \[N\] on the x- and y-faces.
    pub x_momentum: &'a [f64],
    pub y_momentum: &'a [f64],
}

/// The momentum assembly split by what changes when: the terms fixed over a step
/// (conductances, corner voidages, wall and transient terms, the old-time part of `b`),
/// set by [`Self::begin_step`], and the flux-dependent terms of each iteration, set by
/// [`Self::update_fluxes`]. Each face flux, its power-law weight and each cell's lagged
/// stress is computed once and read by the two control volumes that share it.
///
/// Cell-centred values serve the faces of the staggered volumes that pass through cell
/// centres (the north/south faces of a v volume, the east/west faces of a u volume);
/// corner values (at x-face `(i, j)`, between rows `j - 1` and `j`) serve the others.
/// The arithmetic is the same, operation for operation, as the one-pass form of the
/// equations in the module doc, so the coefficients are the same to the last bit.
#[derive(Debug, Clone)]
pub struct MomentumAssembly {
    grid: Grid,
    constants: Option<Constants>,
    // Per cell, fixed over a step.
    x_conductance: Vec<f64>,
    y_conductance: Vec<f64>,
    // Per y-face, fixed over a step.
    v_transient: Vec<f64>,
    v_fixed_source: Vec<f64>,
    v_volume: Vec<f64>,
    v_wall: Vec<f64>,
    v_east_shear: Vec<f64>,
    v_west_shear: Vec<f64>,
    v_east_conductance: Vec<f64>,
    v_west_conductance: Vec<f64>,
    // Per x-face, fixed over a step.
    u_transient: Vec<f64>,
    u_fixed_source: Vec<f64>,
    u_north_shear: Vec<f64>,
    u_south_shear: Vec<f64>,
    u_north_conductance: Vec<f64>,
    u_south_conductance: Vec<f64>,
    // Copies of the step's voidages.
    voidage: Vec<f64>,
    x_voidage: Vec<f64>,
    y_voidage: Vec<f64>,
    x_flux_density: Vec<f64>,
    y_flux_density: Vec<f64>,
    cell_x_flux: Vec<f64>,
    cell_x_diffusion: Vec<f64>,
    cell_y_flux: Vec<f64>,
    cell_y_diffusion: Vec<f64>,
    x_stress: Vec<f64>,
    y_stress: Vec<f64>,
    corner_x_flux: Vec<f64>,
    corner_y_flux: Vec<f64>,
}

impl MomentumAssembly {
    /// Allocates every workspace for `grid` (needs `nx >= 1`).
    pub fn new(grid: &Grid) -> Self {
        let cells = vec![0.0; grid.cell_count()];
        let x_faces = vec![0.0; grid.x_face_count()];
        let y_faces = vec![0.0; grid.y_face_count()];
        MomentumAssembly {
            grid: grid.clone(),
            constants: None,
            x_conductance: cells.clone(),
            y_conductance: cells.clone(),
            v_transient: y_faces.clone(),
            v_fixed_source: y_faces.clone(),
            v_volume: y_faces.clone(),
            v_wall: y_faces.clone(),
            v_east_shear: y_faces.clone(),
            v_west_shear: y_faces.clone(),
            v_east_conductance: y_faces.clone(),
            v_west_conductance: y_faces.clone(),
            u_transient: x_faces.clone(),
            u_fixed_source: x_faces.clone(),
            u_north_shear: x_faces.clone(),
            u_south_shear: x_faces.clone(),
            u_north_conductance: x_faces.clone(),
            u_south_conductance: x_faces.clone(),
            voidage: cells.clone(),
            x_voidage: x_faces.clone(),
            y_voidage: y_faces.clone(),
            x_flux_density: x_faces.clone(),
            y_flux_density: y_faces,
            cell_x_flux: cells.clone(),
            cell_x_diffusion: cells.clone(),
            cell_y_flux: cells.clone(),
            cell_y_diffusion: cells.clone(),
            x_stress: cells.clone(),
            y_stress: cells,
            corner_x_flux: x_faces.clone(),
            corner_y_flux: x_faces,
        }
    }

    /// `eps_f V` of each y-face [m^3] (set by [`Self::begin_step`]).
    pub fn v_volume(&self) -> &[f64] {
        &self.v_volume
    }

    /// Sets the terms fixed over a step: `mu eps A / dx` at the cells, the corner
    /// voidages (mean of the four cells) as `mu eps_c` and `mu eps_c A / dx`, the
    /// transient term `rho eps_f V / dt`, the fixed source
    /// `rho eps_f^old V v^old / dt + K_f w_f`, `eps_f V` and the wall conductance
    /// `mu eps_f A / (dx / 2)`.
    pub fn begin_step(&mut self, f: &StepFields, c: &Constants) {
        self.constants = Some(*c);
        self.voidage.copy_from_slice(f.voidage);
        self.x_voidage.copy_from_slice(f.x_voidage);
        self.y_voidage.copy_from_slice(f.y_voidage);
        let g = &self.grid;
        let (nx, dx, dy) = (g.nx, g.dx, g.dy);
        let ax = dy * g.depth;
        let ay = dx * g.depth;
        let volume = g.cell_volume();
        let (rho, mu) = (c.density, c.viscosity);
        for (cell, eps) in f.voidage.iter().enumerate() {
            self.x_conductance[cell] = mu * eps * ax / dx;
            self.y_conductance[cell] = mu * eps * ay / dy;
        }
        for k in 0..g.y_face_count() {
            self.v_transient[k] = rho * f.y_voidage[k] * volume / c.dt;
            self.v_fixed_source[k] =
                rho * f.y_voidage_old[k] * volume / c.dt * f.v_old[k] + f.y_momentum[k];
            self.v_volume[k] = f.y_voidage[k] * volume;
            self.v_wall[k] = mu * f.y_voidage[k] * ax / (0.5 * dx);
        }
        for k in 0..g.x_face_count() {
            self.u_transient[k] = rho * f.x_voidage[k] * volume / c.dt;
            self.u_fixed_source[k] =
                rho * f.x_voidage_old[k] * volume / c.dt * f.u_old[k] + f.x_momentum[k];
        }
        let eps = f.voidage;
        for j in 0..g.ny {
            let (js, jn) = (g.south(j), g.north(j));
            for i in 0..nx {
                let k = g.y_face(i, j);
                let (here, below) = (g.cell(i, j), g.cell(i, js));
                if i + 1 < nx {
                    let corner = 0.25
                        * (eps[below] + eps[here] + eps[g.cell(i + 1, js)] + eps[g.cell(i + 1, j)]);
                    self.v_east_shear[k] = corner * mu;
                    self.v_east_conductance[k] = mu * corner * ax / dx;
                }
                if i > 0 {
                    let corner = 0.25
                        * (eps[below] + eps[here] + eps[g.cell(i - 1, js)] + eps[g.cell(i - 1, j)]);
                    self.v_west_shear[k] = corner * mu;
                    self.v_west_conductance[k] = mu * corner * ax / dx;
                }
            }
            for i in 1..nx {
                let k = g.x_face(i, j);
                let (west, east) = (g.cell(i - 1, j), g.cell(i, j));
                let north =
                    0.25 * (eps[west] + eps[east] + eps[g.cell(i - 1, jn)] + eps[g.cell(i, jn)]);
                let south =
                    0.25 * (eps[west] + eps[east] + eps[g.cell(i - 1, js)] + eps[g.cell(i, js)]);
                self.u_north_shear[k] = north * mu;
                self.u_south_shear[k] = south * mu;
                self.u_north_conductance[k] = mu * north * ay / dy;
                self.u_south_conductance[k] = mu * south * ay / dy;
            }
        }
    }

    /// Sets the flux-dependent terms of the iterate `u`, `v` (with its cell divergence):
    /// the mass fluxes through the staggered volumes' faces (means of the cells' face
    /// fluxes), their power-law diffusion parts at the cell centres, and the lagged
    /// stress `eps (mu dv/dy + (lambda - 2/3 mu) div u)` (and its x analogue) of each cell.
    pub fn update_fluxes(&mut self, u: &[f64], v: &[f64], divergence: &[f64]) {
        let c = self.constants.expect("begin_step before update_fluxes");
        let g = &self.grid;
        let (nx, ny, dx, dy) = (g.nx, g.ny, g.dx, g.dy);
        let xw = nx + 1;
        let ax = dy * g.depth;
        let ay = dx * g.depth;
        let (rho, mu, lam) = (c.density, c.viscosity, c.dilatational_viscosity);
        for ((density, e), u) in self.x_flux_density.iter_mut().zip(&self.x_voidage).zip(u) {
            *density = e * u;
        }
        for ((density, e), v) in self.y_flux_density.iter_mut().zip(&self.y_voidage).zip(v) {
            *density = e * v;
        }
        let (x_half, y_half) = (rho * ax * 0.5, rho * ay * 0.5);
        for j in 0..ny {
            let (js, jn) = (g.south(j), g.north(j));
            let (epsu, epsu_south) = (
                row(&self.x_flux_density, xw, j),
                row(&self.x_flux_density, xw, js),
            );
            let (epsv, epsv_north) = (
                row(&self.y_flux_density, nx, j),
                row(&self.y_flux_density, nx, jn),
            );
            let (u_row, v_row, v_north) = (row(u, xw, j), row(v, nx, j), row(v, nx, jn));
            let cells = j * nx..(j + 1) * nx;
            let cell_eps = &self.voidage[cells.clone()];
            let div = &divergence[cells.clone()];
            let (x_cond, y_cond) = (
                &self.x_conductance[cells.clone()],
                &self.y_conductance[cells.clone()],
            );
            let cell_x_flux = &mut self.cell_x_flux[cells.clone()];
            let cell_x_diffusion = &mut self.cell_x_diffusion[cells.clone()];
            let cell_y_flux = &mut self.cell_y_flux[cells.clone()];
            let cell_y_diffusion = &mut self.cell_y_diffusion[cells.clone()];
            let x_stress = &mut self.x_stress[cells.clone()];
            let y_stress = &mut self.y_stress[cells.clone()];
            for i in 0..nx {
                let flux_x = x_half * (epsu[i] + epsu[i + 1]);
                let flux_y = y_half * (epsv[i] + epsv_north[i]);
                cell_x_flux[i] = flux_x;
                cell_y_flux[i] = flux_y;
                cell_x_diffusion[i] = diffusion_part(x_cond[i], flux_x);
                cell_y_diffusion[i] = diffusion_part(y_cond[i], flux_y);
                x_stress[i] = cell_eps[i] * (mu * (u_row[i + 1] - u_row[i]) / dx + lam * div[i]);
                y_stress[i] = cell_eps[i] * (mu * (v_north[i] - v_row[i]) / dy + lam * div[i]);
            }
            let corner_x_flux = &mut self.corner_x_flux[j * xw..(j + 1) * xw];
            let corner_y_flux = &mut self.corner_y_flux[j * xw..(j + 1) * xw];
            for i in 1..nx {
                corner_x_flux[i] = x_half * (epsu_south[i] + epsu[i]);
                corner_y_flux[i] = y_half * (epsv[i - 1] + epsv[i]);
            }
        }
    }

    /// Assembles the v equations (y-faces) of the iterate last given to
    /// [`Self::update_fluxes`] into `system` (same indexing as the y-faces); `system.b`
    /// excludes the pressure term and the deferred outflow term `system.deferred * v`
    /// (see [`FivePointSystem::deferred`]). Returns the number of faces whose net outflow
    /// was partly deferred (0 at small dt).
    pub fn assemble_v(
        &self,
        u: &[f64],
        driving_gradient: f64,
        coefficient: &[f64],
        system: &mut FivePointSystem,
    ) -> usize {
        let c = self.constants.expect("begin_step before assemble_v");
        let g = &self.grid;
        let (nx, dy) = (g.nx, g.dy);
        let xw = nx + 1;
        let ax = dy * g.depth;
        let ay = g.dx * g.depth;
        let body_force = driving_gradient - c.density * c.gravity;
        let mut deferred_faces = 0;
        for j in 0..g.ny {
            let js = g.south(j);
            let (u_row, u_south) = (row(u, xw, j), row(u, xw, js));
            let corner_flux = row(&self.corner_x_flux, xw, j);
            for i in 0..nx {
                let k = g.y_face(i, j);
                let (here, below) = (k, g.cell(i, js));
                // North and south faces pass through the cell centres above and below.
                let (flux_n, flux_s) = (self.cell_y_flux[here], self.cell_y_flux[below]);
                let a_n = self.cell_y_diffusion[here] + (-flux_n).max(0.0);
                let a_s = self.cell_y_diffusion[below] + flux_s.max(0.0);
                let mut a_p = a_n + a_s;
                let mut extra = (self.y_stress[here] - self.y_stress[below]) * ay;
                let (mut a_e, mut a_w) = (0.0, 0.0);
                let mut net_outflow = flux_n - flux_s;
                if i + 1 < nx {
                    let flux_e = corner_flux[i + 1];
                    a_e = neighbour(self.v_east_conductance[k], flux_e);
                    net_outflow += flux_e;
                    extra += self.v_east_shear[k] * (u_row[i + 1] - u_south[i + 1]) / dy * ax;
                } else {
                    a_p += self.v_wall[k];
                }
                if i > 0 {
                    let flux_w = corner_flux[i];
                    a_w = neighbour(self.v_west_conductance[k], -flux_w);
                    net_outflow -= flux_w;
                    extra -= self.v_west_shear[k] * (u_row[i] - u_south[i]) / dy * ax;
                } else {
                    a_p += self.v_wall[k];
                }
                let (implicit, deferred) = transient_outflow(self.v_transient[k], net_outflow);
                system.a_e[k] = a_e;
                system.a_w[k] = a_w;
                system.a_n[k] = a_n;
                system.a_s[k] = a_s;
                system.a_p[k] = a_p + a_e + a_w + implicit + coefficient[k];
                system.deferred[k] = deferred;
                deferred_faces += usize::from(deferred > 0.0);
                system.b[k] = self.v_fixed_source[k] + self.v_volume[k] * body_force + extra;
            }
        }
        deferred_faces
    }

    /// Assembles the u equations of the interior x-faces `i = 1..nx` into `system`
    /// (index `j (nx - 1) + i - 1`); `system.b` excludes the pressure term and the
    /// deferred outflow term, as in [`Self::assemble_v`]. Returns the number of deferred
    /// faces.
    pub fn assemble_u(
        &self,
        v: &[f64],
        coefficient: &[f64],
        system: &mut FivePointSystem,
    ) -> usize {
        let g = &self.grid;
        let (nx, dx) = (g.nx, g.dx);
        let xw = nx + 1;
        let ax = g.dy * g.depth;
        let ay = dx * g.depth;
        let columns = nx - 1;
        let mut deferred_faces = 0;
        for j in 0..g.ny {
            let jn = g.north(j);
            let (v_row, v_north) = (row(v, nx, j), row(v, nx, jn));
            let (corner_south, corner_north) = (
                row(&self.corner_y_flux, xw, j),
                row(&self.corner_y_flux, xw, jn),
            );
            for i in 1..nx {
                let k = g.x_face(i, j);
                let unknown = j * columns + i - 1;
                let (west, east) = (g.cell(i - 1, j), g.cell(i, j));
                // East and west faces pass through the cell centres beside the face.
                let (flux_e, flux_w) = (self.cell_x_flux[east], self.cell_x_flux[west]);
                let (flux_n, flux_s) = (corner_north[i], corner_south[i]);
                let a_e = self.cell_x_diffusion[east] + (-flux_e).max(0.0);
                let a_w = self.cell_x_diffusion[west] + flux_w.max(0.0);
                let a_n = neighbour(self.u_north_conductance[k], flux_n);
                let a_s = neighbour(self.u_south_conductance[k], -flux_s);
                let extra = (self.x_stress[east] - self.x_stress[west]) * ax
                    + (self.u_north_shear[k] * (v_north[i] - v_north[i - 1])
                        - self.u_south_shear[k] * (v_row[i] - v_row[i - 1]))
                        / dx
                        * ay;
                let (implicit, deferred) =
                    transient_outflow(self.u_transient[k], flux_e - flux_w + flux_n - flux_s);
                // Wall neighbours (u = 0) stay in a_P but leave the system.
                system.a_e[unknown] = if i + 1 < nx { a_e } else { 0.0 };
                system.a_w[unknown] = if i > 1 { a_w } else { 0.0 };
                system.a_n[unknown] = a_n;
                system.a_s[unknown] = a_s;
                system.a_p[unknown] = a_e + a_w + a_n + a_s + implicit + coefficient[k];
                system.deferred[unknown] = deferred;
                deferred_faces += usize::from(deferred > 0.0);
                system.b[unknown] = self.u_fixed_source[k] + extra;
            }
        }
        deferred_faces
    }
}

/// One-off assembly of the v equations from `f` into `system` (allocates its workspace;
/// the solver keeps a [`MomentumAssembly`] instead); see [`MomentumAssembly::assemble_v`].
pub fn assemble_v(
    f: &Fields,
    c: &Constants,
    driving_gradient: f64,
    coefficient: &[f64],
    momentum: &[f64],
    system: &mut FivePointSystem,
) -> usize {
    let zeros = vec![0.0; f.grid.x_face_count()];
    let assembly = one_off_assembly(f, c, &zeros, momentum);
    assembly.assemble_v(f.u, driving_gradient, coefficient, system)
}

/// One-off assembly of the u equations (see [`assemble_v`], [`MomentumAssembly::assemble_u`]).
pub fn assemble_u(
    f: &Fields,
    c: &Constants,
    coefficient: &[f64],
    momentum: &[f64],
    system: &mut FivePointSystem,
) -> usize {
    let zeros = vec![0.0; f.grid.y_face_count()];
    let assembly = one_off_assembly(f, c, momentum, &zeros);
    assembly.assemble_u(f.v, coefficient, system)
}

fn one_off_assembly(
    f: &Fields,
    c: &Constants,
    x_momentum: &[f64],
    y_momentum: &[f64],
) -> MomentumAssembly {
    let mut assembly = MomentumAssembly::new(f.grid);
    let step = StepFields {
        grid: f.grid,
        voidage: f.voidage,
        x_voidage: f.x_voidage,
        x_voidage_old: f.x_voidage_old,
        y_voidage: f.y_voidage,
        y_voidage_old: f.y_voidage_old,
        u_old: f.u_old,
        v_old: f.v_old,
        x_momentum,
        y_momentum,
    };
    assembly.begin_step(&step, c);
    assembly.update_fluxes(f.u, f.v, f.divergence);
    assembly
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
