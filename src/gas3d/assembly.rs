//! Finite-volume coefficients of the 3-D gas (docs/model.md §10.4): the momentum
//! systems of u, w and v and the pressure systems.
//!
//! A link between two momentum nodes through a control-volume face of diffusion
//! conductance `D = mu eps A / d` carrying the outward mass flux `F` has Patankar's
//! power-law coefficient `a_nb = D A(|F / D|) + max(-F, 0)`; a link to a node held at
//! zero (a wall, a closed face) keeps its coefficient in `a_P` only. Then
//!
//! ```text
//!   a_P = sum a_nb + sum F_out + rho eps V / dt + K_f,
//!   b   = rho eps_old V v_old / dt + M_f + (G - rho g) eps V   (v; -rho g_x eps V for u)
//! ```
//!
//! (net outflow kept in `a_P`: the conservative form, the face fluxes telescope). The
//! pressure force `eps_f A_f (p_minus - p_plus)` is added by the caller.

use super::solver::GasSolver3;

/// Patankar's power law `A(P) = max(0, (1 - 0.1 |P|)^5)`.
#[inline]
pub fn power_law(peclet: f64) -> f64 {
    let t = (1.0 - 0.1 * peclet.abs()).max(0.0);
    let t2 = t * t;
    t2 * t2 * t
}

/// Neighbour coefficient `D A(|F/D|) + max(-F, 0)` of a link of conductance `D`
/// \[kg/s\] and outward mass flux `F` \[kg/s\].
#[inline]
pub fn link_coefficient(conductance: f64, outflow: f64) -> f64 {
    let diffusive = if conductance > 0.0 {
        conductance * power_law(outflow / conductance)
    } else {
        0.0
    };
    diffusive + (-outflow).max(0.0)
}

/// Slots of the seven-point system's neighbours.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum Slot {
    West,
    East,
    Low,
    High,
    South,
    North,
}

/// One momentum row being built.
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct Row {
    pub centre: f64,
    pub links: [f64; 6],
    pub outflow: f64,
    /// Conductance of the links to nodes held at zero \[kg/s\].
    pub wall: f64,
}

impl Row {
    /// Adds the link of `conductance` and outward flux `outflow` to the neighbour in
    /// `slot`, which is an unknown when `open` and held at zero otherwise.
    pub fn link(&mut self, slot: Slot, conductance: f64, outflow: f64, open: bool) {
        let a = link_coefficient(conductance, outflow);
        self.centre += a;
        self.outflow += outflow;
        if open {
            self.links[slot as usize] = a;
        } else {
            self.wall += a;
        }
    }
    /// A purely diffusive wall of `conductance` (no flux through it).
    pub fn wall(&mut self, conductance: f64) {
        self.centre += conductance;
        self.wall += conductance;
    }
}

/// The axis a cross-section velocity (u or w) points along.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum Across {
    /// u on the x-faces.
    X,
    /// w on the z-faces.
    Z,
}

impl GasSolver3 {
    /// Writes `row` into `system` row `n` with the transient, drag and deferred terms;
    /// returns whether part of a net inflow was deferred. `rest` is the source without
    /// those terms.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn finish_row(
        system: &mut super::linear::SevenPointSystem,
        n: usize,
        row: Row,
        transient: f64,
        old_momentum: f64,
        latest: f64,
        drag: (f64, f64),
        rest: f64,
    ) -> bool {
        let kept = row.outflow.max(-0.5 * transient);
        let deferred = row.outflow - kept;
        system.centre[n] = row.centre - row.outflow + kept + transient + drag.0;
        let [w, e, l, h, s, no] = row.links;
        system.west[n] = w;
        system.east[n] = e;
        system.low[n] = l;
        system.high[n] = h;
        system.south[n] = s;
        system.north[n] = no;
        system.source[n] = old_momentum - deferred * latest + drag.1 + rest;
        deferred < 0.0
    }

    /// The v momentum system (axial, y-faces); the source includes `G eps V` and the
    /// gas weight but not the pressure. Returns the rows with deferred inflow.
    pub(super) fn assemble_axial(&mut self, dt: f64, v_old: &[f64], v: &[f64]) -> usize {
        let g = &self.grid;
        let (nx, nz) = (g.nx, g.nz);
        let (dx, dz, dy) = (g.dx, g.dz, g.dy);
        let mu = self.properties.viscosity;
        let rho = self.properties.density;
        let body = self.driving_gradient - rho * self.properties.gravity;
        let mut deferred = 0;
        for j in 0..g.ny {
            let (js, jn) = (g.south(j), g.north(j));
            for k in 0..nz {
                for i in 0..nx {
                    let n = g.cell(i, k, j);
                    let s = k * nx + i;
                    let phi = self.y_open[s];
                    if phi == 0.0 {
                        self.v_system.set_fixed_zero(n);
                        self.v_wall[n] = 0.0;
                        continue;
                    }
                    let mut row = Row::default();
                    // Across x: the x-faces i (west) and i + 1 (east) of cells j - 1, j.
                    for (side, slot) in [(i, Slot::West), (i + 1, Slot::East)] {
                        let (f, fs) = (g.x_face(side, k, j), g.x_face(side, k, js));
                        let eps = 0.5 * (self.x_voidage[f] + self.x_voidage[fs]);
                        let flux = 0.5 * (self.x_flux[f] + self.x_flux[fs]);
                        let outflow = if slot == Slot::West { -flux } else { flux };
                        let open_length = g.x_face_open_fraction(side, k) * dz * dy;
                        let neighbour_open = match slot {
                            Slot::West => i > 0 && self.y_open[s - 1] > 0.0,
                            _ => i + 1 < nx && self.y_open[s + 1] > 0.0,
                        };
                        if neighbour_open {
                            row.link(slot, mu * eps * open_length / dx, outflow, true);
                        } else {
                            row.wall(mu * eps * open_length / (0.5 * dx));
                        }
                    }
                    for (side, slot) in [(k, Slot::Low), (k + 1, Slot::High)] {
                        let (f, fs) = (g.z_face(i, side, j), g.z_face(i, side, js));
                        let eps = 0.5 * (self.z_voidage[f] + self.z_voidage[fs]);
                        let flux = 0.5 * (self.z_flux[f] + self.z_flux[fs]);
                        let outflow = if slot == Slot::Low { -flux } else { flux };
                        let open_length = g.z_face_open_fraction(i, side) * dx * dy;
                        let neighbour_open = match slot {
                            Slot::Low => k > 0 && self.y_open[s - nx] > 0.0,
                            _ => k + 1 < nz && self.y_open[s + nx] > 0.0,
                        };
                        if neighbour_open {
                            row.link(slot, mu * eps * open_length / dz, outflow, true);
                        } else {
                            row.wall(mu * eps * open_length / (0.5 * dz));
                        }
                    }
                    // Along y: through the centres of cells j - 1 (south) and j (north).
                    let area = phi * dx * dz;
                    let (ns, nn) = (g.cell(i, k, js), g.cell(i, k, jn));
                    let south_flux = 0.5 * (self.y_flux[ns] + self.y_flux[n]);
                    let north_flux = 0.5 * (self.y_flux[n] + self.y_flux[nn]);
                    let d_south = mu * self.cell_voidage[ns] * area / dy;
                    let d_north = mu * self.cell_voidage[n] * area / dy;
                    row.link(Slot::South, d_south, -south_flux, true);
                    row.link(Slot::North, d_north, north_flux, true);
                    let eps = self.y_voidage[n];
                    if self.wall.arc_length[s] > 0.0 {
                        let distance = self.wall.wall_distance[s].max(1e-6 * dx.min(dz));
                        row.wall(mu * eps * self.wall.arc_length[s] * dy / distance);
                    }
                    self.v_wall[n] = row.wall;
                    let volume = area * dy;
                    let transient = rho * eps * volume / dt;
                    let old = rho * self.y_voidage_old[n] * volume / dt * v_old[n];
                    let drag = (self.drag_y.0[n], self.drag_y.1[n]);
                    let rest = body * eps * volume;
                    if Self::finish_row(
                        &mut self.v_system,
                        n,
                        row,
                        transient,
                        old,
                        v[n],
                        drag,
                        rest,
                    ) {
                        deferred += 1;
                    }
                }
            }
        }
        deferred
    }

    /// The u (`Across::X`) or w (`Across::Z`) momentum system without the pressure.
    /// Writing `a` for the index along the velocity's axis and `b` across it, the
    /// control volume of face `(a, b)` spans the halves of cells `a - 1` and `a`; its
    /// open fraction is the face's `phi`; a side link to face `(a, b +- 1)` carries
    /// `min(phi, phi_nb)` of the side and the rest `phi - min` is wall at half a cell.
    /// Returns the rows with deferred inflow.
    pub(super) fn assemble_across(
        &mut self,
        axis: Across,
        dt: f64,
        old: &[f64],
        latest: &[f64],
    ) -> usize {
        let g = &self.grid;
        let (nx, nz, ny) = (g.nx, g.nz, g.ny);
        let mu = self.properties.viscosity;
        let rho = self.properties.density;
        let (n_along, n_across, d_along, d_across) = match axis {
            Across::X => (nx, nz, g.dx, g.dz),
            Across::Z => (nz, nx, g.dz, g.dx),
        };
        let dy = g.dy;
        let body = match axis {
            Across::X => -rho * self.properties.cross_gravity,
            Across::Z => 0.0,
        };
        // Index maps of this axis: (a, b) -> grid indices.
        let face = |a: usize, b: usize, j: usize| match axis {
            Across::X => g.x_face(a, b, j),
            Across::Z => g.z_face(b, a, j),
        };
        let cell = |a: usize, b: usize, j: usize| match axis {
            Across::X => g.cell(a, b, j),
            Across::Z => g.cell(b, a, j),
        };
        let side_face = |a: usize, b: usize, j: usize| match axis {
            Across::X => g.z_face(a, b, j),
            Across::Z => g.x_face(b, a, j),
        };
        let (minus, plus, side_minus, side_plus) = match axis {
            Across::X => (Slot::West, Slot::East, Slot::Low, Slot::High),
            Across::Z => (Slot::Low, Slot::High, Slot::West, Slot::East),
        };
        let (open, voidage, voidage_old, flux, side_flux) = match axis {
            Across::X => (
                &self.x_open,
                &self.x_voidage,
                &self.x_voidage_old,
                &self.x_flux,
                &self.z_flux,
            ),
            Across::Z => (
                &self.z_open,
                &self.z_voidage,
                &self.z_voidage_old,
                &self.z_flux,
                &self.x_flux,
            ),
        };
        let face_open = |a: usize, b: usize| match axis {
            Across::X => open[b * (nx + 1) + a],
            Across::Z => open[a * nx + b],
        };
        let cell_open = |a: usize, b: usize| match axis {
            Across::X => self.y_open[b * nx + a],
            Across::Z => self.y_open[a * nx + b],
        };
        let (system, drag) = match axis {
            Across::X => (&mut self.u_system, &self.drag_x),
            Across::Z => (&mut self.w_system, &self.drag_z),
        };
        let mut deferred = 0;
        for j in 0..ny {
            let (js, jn) = (g.south(j), g.north(j));
            for b in 0..n_across {
                for a in 0..=n_along {
                    let n = face(a, b, j);
                    let phi = face_open(a, b);
                    if phi == 0.0 {
                        system.set_fixed_zero(n);
                        continue;
                    }
                    let eps_here = voidage[n];
                    let mut row = Row::default();
                    // Along the axis: through the centres of cells a - 1 and a.
                    for (c, other, slot) in [(a - 1, a - 1, minus), (a, a + 1, plus)] {
                        let centre = cell(c, b, j);
                        let through = 0.5 * (flux[face(c, b, j)] + flux[face(c + 1, b, j)]);
                        let outflow = if slot == minus { -through } else { through };
                        let d = mu * self.cell_voidage[centre] * cell_open(c, b) * d_across * dy
                            / d_along;
                        row.link(slot, d, outflow, face_open(other, b) > 0.0);
                    }
                    // Across: the edges between faces (a, b) and (a, b -+ 1).
                    for (side, slot) in [(b, side_minus), (b + 1, side_plus)] {
                        let neighbour = if slot == side_minus {
                            b.checked_sub(1)
                        } else {
                            (b + 1 < n_across).then_some(b + 1)
                        };
                        let phi_nb = neighbour.map_or(0.0, |bn| face_open(a, bn));
                        let eps = neighbour
                            .map_or(eps_here, |bn| 0.5 * (eps_here + voidage[face(a, bn, j)]));
                        let through = 0.5
                            * (side_flux[side_face(a - 1, side, j)]
                                + side_flux[side_face(a, side, j)]);
                        let outflow = if slot == side_minus {
                            -through
                        } else {
                            through
                        };
                        let shared = phi.min(phi_nb);
                        let area = d_along * dy;
                        row.link(
                            slot,
                            mu * eps * shared * area / d_across,
                            outflow,
                            phi_nb > 0.0,
                        );
                        row.wall(mu * eps * (phi - shared) * area / (0.5 * d_across));
                    }
                    // Along y: the planes y_j (south) and y_{j+1} (north).
                    let area = phi * d_along * d_across;
                    let (fs, fn_) = (face(a, b, js), face(a, b, jn));
                    let south_flux =
                        0.5 * (self.y_flux[cell(a - 1, b, j)] + self.y_flux[cell(a, b, j)]);
                    let north_flux =
                        0.5 * (self.y_flux[cell(a - 1, b, jn)] + self.y_flux[cell(a, b, jn)]);
                    let d_south = mu * 0.5 * (voidage[fs] + eps_here) * area / dy;
                    let d_north = mu * 0.5 * (voidage[fn_] + eps_here) * area / dy;
                    row.link(Slot::South, d_south, -south_flux, true);
                    row.link(Slot::North, d_north, north_flux, true);
                    let volume = area * dy;
                    let transient = rho * eps_here * volume / dt;
                    let old_momentum = rho * voidage_old[n] * volume / dt * old[n];
                    let rest = body * eps_here * volume;
                    let kd = (drag.0[n], drag.1[n]);
                    if Self::finish_row(
                        system,
                        n,
                        row,
                        transient,
                        old_momentum,
                        latest[n],
                        kd,
                        rest,
                    ) {
                        deferred += 1;
                    }
                }
            }
        }
        deferred
    }

    /// The pressure system's coefficients `a_nb = eps_f A_f d_f` from the current
    /// `d = eps_f A_f / a_P` of every face; blocked cells held at zero. The source is
    /// left to the caller.
    pub(super) fn assemble_pressure(&mut self) {
        let g = &self.grid;
        let p = &mut self.pressure_system;
        for j in 0..g.ny {
            let jn = g.north(j);
            for k in 0..g.nz {
                for i in 0..g.nx {
                    let n = g.cell(i, k, j);
                    if !self.cell_open[n] {
                        p.set_fixed_zero(n);
                        continue;
                    }
                    let (xw, xe) = (g.x_face(i, k, j), g.x_face(i + 1, k, j));
                    let (zl, zh) = (g.z_face(i, k, j), g.z_face(i, k + 1, j));
                    let nn = g.cell(i, k, jn);
                    p.west[n] = self.x_area[xw] * self.u_d[xw];
                    p.east[n] = self.x_area[xe] * self.u_d[xe];
                    p.low[n] = self.z_area[zl] * self.w_d[zl];
                    p.high[n] = self.z_area[zh] * self.w_d[zh];
                    p.south[n] = self.y_area[n] * self.v_d[n];
                    p.north[n] = self.y_area[nn] * self.v_d[nn];
                    p.centre[n] =
                        p.west[n] + p.east[n] + p.low[n] + p.high[n] + p.south[n] + p.north[n];
                }
            }
        }
    }
}
