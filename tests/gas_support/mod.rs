//! Shared set-up of the gas tests: a packed band of particles moving up the paper's pipe.
#![allow(dead_code)]

use plugflow::coupling::drag::beta;
use plugflow::gas::{GasProperties, GasState, ParticleSource};
use plugflow::grid::Grid;

pub const DIAMETER: f64 = 0.003;

/// Voidage of a smooth periodic band centred at `centre` [m]: 0.4 in its core, 1 far away.
pub fn band_voidage(grid: &Grid, centre: f64, out: &mut [f64]) {
    for j in 0..grid.ny {
        let y = (j as f64 + 0.5) * grid.dy;
        let mut distance = (y - centre).rem_euclid(grid.height);
        if distance > 0.5 * grid.height {
            distance -= grid.height;
        }
        let solids = 0.6 * (-(distance / 0.12).powi(4)).exp();
        for i in 0..grid.nx {
            // A slight radial variation so that u is not trivially zero.
            let x = (i as f64 + 0.5) * grid.dx / grid.width;
            out[grid.cell(i, j)] = 1.0 - solids * (0.95 + 0.1 * x * (1.0 - x));
        }
    }
}

/// Particles moving with axial velocity `particle_velocity`: K_f = V beta(eps_f, |v_f - w|),
/// K_f w_f on the y-faces; K_f = V beta(eps_f, |u_f|) on the x-faces (w_x = 0).
pub fn moving_bed_source(
    grid: &Grid,
    voidage: &[f64],
    state: &GasState,
    gas: &GasProperties,
    particle_velocity: f64,
    source: &mut ParticleSource,
) {
    let volume = grid.cell_volume();
    let coefficient = |eps: f64, slip: f64| {
        if eps < 0.999 {
            volume * beta(eps, slip.abs(), DIAMETER, gas.density, gas.viscosity)
        } else {
            0.0
        }
    };
    for j in 0..grid.ny {
        let js = grid.south(j);
        for i in 0..grid.nx {
            let eps = 0.5 * (voidage[grid.cell(i, js)] + voidage[grid.cell(i, j)]);
            let k = grid.y_face(i, j);
            let kf = coefficient(eps, state.v[k] - particle_velocity);
            source.y_face_coefficient[k] = kf;
            source.y_face_momentum[k] = kf * particle_velocity;
        }
        for i in 1..grid.nx {
            let eps = 0.5 * (voidage[grid.cell(i - 1, j)] + voidage[grid.cell(i, j)]);
            let k = grid.x_face(i, j);
            source.x_face_coefficient[k] = coefficient(eps, state.u[k]);
        }
    }
    let mean_solids = voidage.iter().map(|e| 1.0 - e).sum::<f64>() / voidage.len() as f64;
    source.solids_superficial_velocity = mean_solids * particle_velocity;
}
